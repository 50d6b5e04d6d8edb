"""The muscles of a model wired to the in-engine actuator (:mod:`.plugin`), with the interface of
the numpy :class:`~hpam_robot.actuation.bank.MuscleBank`.

:class:`EngineBank` holds no state of its own: the commanded pressures are the muscle actuators'
controls (``data.ctrl``, kPa), the chamber pressures their activations (``data.act``, kPa; the
controls for an ideal valve), the forces ``data.actuator_force``. Stepping is ``mj_step``, so a
copy of ``data`` (``mj_copyData``, ``mj_getState``/``mj_setState``) is a copy of the muscles too.

Units: lengths in m, forces in N, pressures in kPa, time in s.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from .bank import MuscleCurves, TendonReadouts
from .plugin import PLUGIN_NAME

STEP_CHUNK = 1000
"""Most physics steps of one mj_step call in :meth:`EngineBank.step`: ~0.3 s of the worm on a
loaded core, so Ctrl-C (handled between calls) is answered within a second."""


AIR_VALUES = 3
"""Values of the plugin's air meter per actuator (HPAM_AIR in hpam_muscle.c): gas mass when last
metered, mass drawn, mass vented (kg)."""


def _strided(arr: NDArray, ids: NDArray) -> NDArray:
    """A view of arr[ids] when ids are evenly spaced and increasing (else ValueError)."""
    if ids.size == 1:
        return arr[ids[0] : ids[0] + 1]
    step = int(ids[1] - ids[0])
    if step <= 0 or not np.all(np.diff(ids) == step):
        raise ValueError("the muscle actuators must be evenly spaced in the actuator order")
    return arr[ids[0] : ids[-1] + 1 : step]


class EngineBank(TendonReadouts):
    """Muscles of ``model`` driven by the ``hpam.muscle`` plugin (built by :func:`.use_plugin`).

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    curves : MuscleCurves
        The curves the model's plugin data came from (for readouts such as ``eps_max``).
    muscles : sequence of actuator names or ids, one per muscle (plugin actuators on tendons)

    Live views (valid for the life of ``data``): ``command_kpa`` (n,), ``pressure_kpa`` (n,),
    ``air_state`` (n, 3) with the gas model (the plugin's air meter, else None).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, curves: MuscleCurves,
                 muscles: Sequence, chamber=None) -> None:
        ids = []
        for it in muscles:
            i = int(it) if isinstance(it, (int, np.integer)) else \
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, str(it))
            if not 0 <= i < model.nu:
                raise ValueError(f"muscles: no actuator {it!r} in the model")
            ids.append(i)
        self.actuator_ids = np.asarray(ids, dtype=np.intp)
        self.n = self.actuator_ids.size
        if self.n == 0:
            raise ValueError("muscles must not be empty")
        for a in self.actuator_ids:
            inst = model.actuator_plugin[a]
            if inst < 0 or model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_TENDON:
                raise ValueError(f"actuator {a} is not a {PLUGIN_NAME} actuator on a tendon")
        self.model, self.data, self.curves = model, data, curves
        self.tendon_ids = model.actuator_trnid[self.actuator_ids, 0].astype(np.intp)
        adr = model.actuator_actadr[self.actuator_ids]
        dyn = model.actuator_dyntype[self.actuator_ids]
        if np.all(adr < 0):
            self.valve_tau_s = 0.0
            self.pressure_kpa = _strided(data.ctrl, self.actuator_ids)
        elif np.all(adr >= 0) and np.all(dyn == mujoco.mjtDyn.mjDYN_USER):
            self.valve_tau_s = 0.0  # the gas model (the plugin's act_dot): see ``chamber``
            self.pressure_kpa = _strided(data.act, adr)
        elif np.all(adr >= 0) and np.all(dyn == mujoco.mjtDyn.mjDYN_FILTEREXACT):
            taus = model.actuator_dynprm[self.actuator_ids, 0]
            if not np.all(taus == taus[0]):
                raise ValueError("the muscles' valve time constants (dynprm[0]) must be equal")
            self.valve_tau_s = float(taus[0])
            self.pressure_kpa = _strided(data.act, adr)
        else:
            raise ValueError("the muscles must all be filterexact with actdim 1, or all without "
                             "activation (ideal valve)")
        gas_dyn = np.all(dyn == mujoco.mjtDyn.mjDYN_USER)
        if (chamber is not None) != bool(gas_dyn):
            raise ValueError("chamber is required exactly when the muscles run the gas model "
                             "(dyntype user)")
        self.chamber = chamber
        self.air_state = self._air_state(model, data) if gas_dyn else None
        self.command_kpa = _strided(data.ctrl, self.actuator_ids)
        self._force = _strided(data.actuator_force, model.actuator_outadr[self.actuator_ids])

    def _air_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> NDArray | None:
        """The plugin's air meter of the muscles (a live (n, 3) view of ``data.plugin_state``:
        the chamber's gas mass when last metered, kg (NaN: not yet), the mass drawn from the
        supply and the mass vented, kg; ``hpam_muscle.c``, hpam_nstate), or None when the
        muscles' plugin instance keeps none."""
        inst = model.actuator_plugin[self.actuator_ids]
        if not np.all(inst == inst[0]):
            return None
        i = int(inst[0])
        adr, num = int(model.plugin_stateadr[i]), int(model.plugin_statenum[i])
        if num != AIR_VALUES * model.nu:
            return None
        rows = data.plugin_state[adr:adr + num].reshape(model.nu, AIR_VALUES)
        return _strided(rows, self.actuator_ids)

    # ---- commands and state ------------------------------------------------------------------
    def set_command(self, p_kpa) -> None:
        """Commanded pressures (kPa), shape (n,) or scalar, each in [0, p_kpa_max] (with the gas
        model's valve command: openings in [-1, 1])."""
        if self.chamber is not None and self.chamber.gas.command == "valve":
            u = np.asarray(p_kpa, dtype=float)
            if u.shape not in ((), (self.n,)) or not np.all(np.abs(u) <= 1.0):
                raise ValueError(f"valve openings must be in [-1, 1] with shape ({self.n},) or "
                                 f"a scalar, got {u}")
            self.command_kpa[:] = u
            return
        self.command_kpa[:] = self.checked_command(p_kpa)

    def reset(self, pressure_kpa=0.0) -> None:
        """Set chamber and commanded pressures (kPa) and run ``mj_forward`` (valve command:
        the valves closed)."""
        if self.chamber is not None and self.chamber.gas.command == "valve":
            self.set_command(0.0)
            self.pressure_kpa[:] = pressure_kpa
        else:
            self.set_command(pressure_kpa)
            if self.valve_tau_s > 0.0 or self.chamber is not None:
                self.pressure_kpa[:] = self.command_kpa
        mujoco.mj_forward(self.model, self.data)

    def apply(self) -> None:
        """Recompute the forces from the current state (``mj_forward``)."""
        mujoco.mj_forward(self.model, self.data)

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps (``mj_step``), in calls of at most ``STEP_CHUNK`` so
        that Ctrl-C is answered between them (the same trajectory as one call)."""
        n = int(nstep)
        while n > 0:
            k = min(n, STEP_CHUNK)
            mujoco.mj_step(self.model, self.data, k)
            n -= k

    @property
    def force_n(self) -> NDArray:
        """Muscle forces F >= 0 (N) applied in the last step, a copy."""
        return -self._force


__all__ = ["AIR_VALUES", "EngineBank"]
