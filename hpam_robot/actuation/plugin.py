"""The h-PAM actuator inside MuJoCo: loading the engine plugin ``hpam.muscle`` and wiring it.

The plugin (C source ``hpam_muscle.c`` next to this file, built by setuptools when the package
is installed) evaluates each muscle's force along its tendon, and its wall pads' servo forces,
from the same resampled bilinear curves as :class:`~hpam_robot.actuation.bank.MuscleBank`, with
the same arithmetic, inside ``mj_step``. The chamber pressures are actuator activations, so
``mj_getState``/``mj_setState``, ``mj_copyData``, ``mujoco.rollout`` and ``mujoco.batch`` carry
them.

Loading: :func:`load` (run by ``import hpam_robot``) loads exactly one file, the library built
into this package's folder, by its path; nothing is compiled at run time and no cache or search
path is consulted. MuJoCo's plugin registry is process-wide, so the library is loaded once per
process.

Wiring: :func:`use_plugin` turns a spec built for the numpy bank (muscle = motor actuator on its
tendon with ctrl = tendon force; pad = position servo with ctrl = target) into one whose muscles
are plugin actuators: control = commanded pressure (kPa, ``ctrlrange`` [0, p_max]), activation
= chamber pressure (kPa; ``dyntype="filterexact"`` with the valve's time constant, or no
activation for an ideal valve), ``actearly`` so the force uses the pressure at the end of the
step, as the bank does. The curves travel inside the model, as a ``<custom><numeric>`` field
(:func:`curve_field`), so a written MJCF file works on any machine that has the plugin.

Units: lengths in m, forces in N, pressures in kPa, time in s.
"""

from __future__ import annotations

import math
import re
import sysconfig
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from . import layout

PLUGIN_NAME = "hpam.muscle"
"""Name under which the library registers the actuator plugin."""

CURVE_FIELD_VERSION = layout.CURVES.version

_LIBRARY_STEM = "_hpam_muscle"
_loaded: Path | None = None  # MuJoCo's plugin registry is process-wide: load the library once


def library_path() -> Path:
    """The plugin library of this package (inside its folder; not necessarily built)."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    return Path(__file__).resolve().parent / (_LIBRARY_STEM + suffix)


def load() -> Path:
    """Load the package's plugin library (once per process) and return its path.

    Raises RuntimeError when the library was not built (reinstall the package:
    ``pip install -e .`` or ``make venv``)."""
    global _loaded  # process-wide, as MuJoCo's plugin registry
    if _loaded is not None:
        return _loaded
    path = library_path()
    if not path.is_file():
        raise RuntimeError(
            f"the hpam MuJoCo plugin is not built ({path} is missing): reinstall the package "
            "(pip install -e . or make venv), which compiles hpam_robot/actuation/hpam_muscle.c"
        )
    mujoco.mj_loadPluginLibrary(str(path))
    _loaded = path
    return path


# ---- the curves inside the model --------------------------------------------------------------
def curve_field(curves, fields: Sequence[str] = ("tendon_force_n",)) -> NDArray:
    """The plugin's curve data of a :class:`~hpam_robot.actuation.bank.MuscleCurves`: header
    then node values (the header: :data:`.layout.CURVES`; the lookup: ``hpam_muscle.c``).
    ``fields``: the force, then optionally the pad target curve."""
    if not 1 <= len(fields) <= 2 or fields[0] != "tendon_force_n":
        raise ValueError(f"fields must be ('tendon_force_n'[, pad field]), got {tuple(fields)}")
    cols = [curves.field(f) for f in fields]
    nodes = np.ascontiguousarray(curves.nodes[:, :, cols])  # (n_p+1, n_e+1, nf)
    n_p, n_e = nodes.shape[0] - 1, nodes.shape[1] - 1
    header = layout.CURVES.pack(n_p=n_p, n_e=n_e, nf=len(cols), a0=curves.inv_de,
                                a1=-curves.inv_de / curves.h_max_m, x_lo=curves.x_lo,
                                x_hi=curves.x_hi, inv_dp=curves.inv_dp, p_max=curves.p_kpa_max)
    return np.concatenate([header, nodes.ravel()])


def use_plugin(
    spec: mujoco.MjSpec,
    curves,
    muscles: Sequence[str],
    *,
    valve_tau_s: float,
    pads: Mapping[str, Sequence[str]] | None = None,
    pad_gain_n_per_m: float = 0.0,
    pad_field: str = "pad_target_m",
    instance: str = "hpam_muscles",
    field_name: str = "hpam_curves",
    gas=None,
    implicit_stiffness: float = 0.0,
) -> mujoco.MjSpec:
    """Make the named actuators of ``spec`` (in place) plugin actuators of one instance.

    ``muscles``: the tendon actuators; ``pads[muscle]``: that muscle's joint actuators (pad
    servos of stiffness ``pad_gain_n_per_m``, towards curve ``pad_field``). The actuators of one
    muscle must follow each other in the spec, muscle first (MuJoCo keeps the spec's order).
    ``gas``: a :class:`~hpam_robot.actuation.chamber.ChamberModel` on ``curves``: the muscles'
    pressures then follow the gas model (``dyntype="user"``, the plugin's act_dot) instead of
    the first-order valve (``valve_tau_s`` unused). ``implicit_stiffness``: alpha in (0, 4] (0:
    off; needs ``gas``): each muscle's stiffness (curve slope + gas spring) is integrated
    linearly implicitly, as a damping alpha dt K that MuJoCo's ``implicitfast``/``implicit``
    integrators solve at the end-of-step velocity (``hpam_muscle.c``, "implicit stiffness"; the
    muscles get a second activation, the coefficient D, N s/m). Returns ``spec``."""
    load()
    tau = float(valve_tau_s)
    if not (math.isfinite(tau) and 0.0 <= tau <= 10.0):
        raise ValueError(f"valve_tau_s must be in [0, 10] s, got {valve_tau_s!r}")
    pads = dict(pads or {})
    fields = ("tendon_force_n", pad_field) if pads else ("tendon_force_n",)
    if pads and not (math.isfinite(pad_gain_n_per_m) and pad_gain_n_per_m > 0):
        raise ValueError(f"pad_gain_n_per_m must be > 0 N/m, got {pad_gain_n_per_m!r}")
    alpha = float(implicit_stiffness)
    if not (math.isfinite(alpha) and 0.0 <= alpha <= 4.0):
        raise ValueError(f"implicit_stiffness must be in [0, 4], got {implicit_stiffness!r}")
    if alpha > 0 and gas is None:
        raise ValueError("implicit_stiffness > 0 needs the gas model (gas)")
    spec.add_numeric(name=field_name, data=curve_field(curves, fields).tolist())
    if not any(p.plugin_name == PLUGIN_NAME for p in spec.plugins):
        spec.activate_plugin(PLUGIN_NAME)
    config = {"curves": field_name}
    if gas is not None:
        from .chamber import gas_field

        if gas.curves is not curves:
            raise ValueError("gas must be a ChamberModel built on the same curves")
        spec.add_numeric(name=field_name + "_gas", data=gas_field(gas).tolist())
        config["gas"] = field_name + "_gas"
    if pads:
        config["pad_gain"] = repr(float(pad_gain_n_per_m))
    if alpha > 0:
        config["implicit"] = repr(alpha)
    plug = spec.add_plugin(name=instance, plugin_name=PLUGIN_NAME, active=True)
    plug.config = config
    order = [a.name for a in spec.actuators]
    for name in muscles:
        act = spec.actuator(name)
        if act is None:
            raise ValueError(f"muscles: no actuator {name!r} in the spec")
        _plug(act, instance)
        act.ctrllimited = True
        act.ctrlrange = [0.0, float(curves.p_kpa_max)]
        act.actearly = True
        if gas is not None:
            act.dyntype = mujoco.mjtDyn.mjDYN_USER
            act.dynprm = [0.0] * len(act.dynprm)
            act.actdim = 1
            if alpha > 0:  # second activation: the damping coefficient; d force/d v = -act
                act.actdim = 2
                act.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
                act.gainprm = [0.0, 0.0, -1.0] + [0.0] * (len(act.gainprm) - 3)
            if gas.gas.command == "valve":
                act.ctrlrange = [-1.0, 1.0]
        elif tau > 0.0:
            act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
            act.dynprm = [tau] + [0.0] * (len(act.dynprm) - 1)
            act.actdim = 1
        else:
            act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        k = order.index(name)
        for j, pname in enumerate(pads.get(name, ())):
            if order.index(pname) != k + 1 + j:
                raise ValueError(f"pads of {name!r} must follow it in the actuator order")
            pact = spec.actuator(pname)
            _plug(pact, instance)
            pact.ctrllimited = False
    return spec


def _plug(act, instance: str) -> None:
    act.plugin.plugin_name = PLUGIN_NAME
    act.plugin.name = instance
    act.plugin.active = True
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.gainprm = [0.0] * len(act.gainprm)
    act.biastype = mujoco.mjtBias.mjBIAS_NONE
    act.biasprm = [0.0] * len(act.biasprm)


def xml_full_precision(spec: mujoco.MjSpec, xml: str) -> str:
    """``spec.to_xml()`` writes numbers with 6 digits; put the exact (repr) values of the
    plugin's curve fields back, so a model read from the file has the same curves."""
    for num in spec.numerics:
        if not num.name.startswith("hpam_"):
            continue
        data = " ".join(repr(float(v)) for v in num.data)
        pat = re.compile(r'(<numeric\s+name="' + re.escape(num.name) + r'"[^>]*?\sdata=")[^"]*(")')
        xml, n = pat.subn(lambda mo, d=data: mo.group(1) + d + mo.group(2), xml)
        if n != 1:
            raise RuntimeError(f"numeric {num.name!r} not found once in the MJCF text")
    return xml


__all__ = [
    "CURVE_FIELD_VERSION",
    "PLUGIN_NAME",
    "curve_field",
    "library_path",
    "load",
    "use_plugin",
    "xml_full_precision",
]
