"""What every muscle robot shares: its muscle, spec -> compile -> data -> actuators, reset, step.

A robot is a frozen config (a :class:`RobotConfig`: the muscle plus the robot's own parameters)
and a :class:`MuscleRobot` built from it. A subclass supplies only what is its own:

- :meth:`MuscleRobot.build_spec` (the MjSpec of the scene), :meth:`MuscleRobot.make_curves` (the
  resampled curves its actuators need) and :meth:`MuscleRobot.curves_key`;
- :meth:`MuscleRobot._muscle_names` (each muscle's tendon and actuator name),
  :meth:`MuscleRobot._aux_outputs` (further actuator outputs of the same lookup, e.g. the worm's
  pads), :meth:`MuscleRobot._bind` (the ids its readouts use) and
  :meth:`MuscleRobot._perturb` (the reset noise);
- its readouts (tip position, lid positions, wall forces, ...).

The base owns the rest: the force lookup (the config's muscle, or ``hpam_core.table.get_table``
of its design), compiling, the actuators (:meth:`MuscleRobot.make_bank`: the one place that
creates them), commands, reset, step, time, energy, stretch and work bounds.

Actuation (``actuation=``): "engine" (default) runs the muscles inside ``mj_step``, the
``hpam.muscle`` engine plugin wired by :meth:`MuscleRobot.engine_spec` (the bank is an
:class:`~hpam_robot.actuation.engine.EngineBank`; pressures are actuator activations, MuJoCo
state); "numpy" drives the bare spec with the reference :class:`MuscleBank` between
``mj_step1`` and ``mj_step2``. Both give the same trajectories bit for bit
(``tests/robot/actuation/test_engine.py``). A subclass with pads (further actuators of a muscle)
says so in :meth:`MuscleRobot.engine_pads` as well as in :meth:`MuscleRobot._aux_outputs`.

The muscle of a config (``design``) is either an :class:`hpam_core.MuscleDesign` (its force table
comes from ``get_table``) or any force lookup (the :class:`ForceLookup` protocol, e.g. a
:class:`hpam_core.table.ForceTable` or another muscle type's model) that also gives its geometry:
a ``design`` attribute (a MuscleDesign, as a ForceTable has) or ``r_mm`` (end radius, mm) and
``h_max_mm`` (relaxed length, mm) attributes.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import mujoco
import numpy as np
from numpy.typing import NDArray

from hpam_core import MuscleDesign, preset

from .. import units
from .._validate import check_gravity, check_range, replace_checked
from ..actuation import ACTUATIONS
from ..actuation.bank import AuxOutput, CurveResolution, ForceLookup, MuscleBank, MuscleCurves
from ..actuation.chamber import ChamberModel
from ..actuation.engine import EngineBank
from ..actuation.plugin import use_plugin
from ..actuation.pneumatics import GasConfig
from ..actuation.stability import SAFETY, Assessment, Element, assess, enforce
from ..actuation.valves import PneumaticLine
from ..params import check_fields, quantity


def muscle_geometry_mm(muscle) -> tuple[float, float]:
    """(r_mm, h_max_mm) of a muscle: a MuscleDesign, or a force lookup with a ``design`` or with
    ``r_mm`` and ``h_max_mm``; else ValueError naming ``design``."""
    if isinstance(muscle, MuscleDesign):
        return muscle.r_mm, muscle.h_max_mm
    if not isinstance(muscle, ForceLookup):
        raise ValueError(
            f"design must be a MuscleDesign or a force lookup (p_kpa_max and lookup(eps, p_kpa)), "
            f"got {type(muscle).__name__}")
    inner = getattr(muscle, "design", None)
    if isinstance(inner, MuscleDesign):
        return inner.r_mm, inner.h_max_mm
    try:
        r, h = float(muscle.r_mm), float(muscle.h_max_mm)
    except (AttributeError, TypeError, ValueError):
        raise ValueError(
            "design: a force lookup must give its geometry, a `design` (MuscleDesign) or "
            "`r_mm` and `h_max_mm` (mm)") from None
    if not (math.isfinite(r) and math.isfinite(h) and r > 0 and h > 0):
        raise ValueError(f"design: r_mm and h_max_mm must be > 0 mm, got {r!r}, {h!r}")
    return r, h


def _resolution_pairs(value, design) -> tuple:
    """A table resolution (dict or pairs of get_table keys) as sorted pairs; ValueError naming
    ``table_resolution`` for another shape, an unknown key, or a force lookup as design."""
    from hpam_core.table import RESOLUTION_KEYS

    try:
        items = dict(value).items()
    except (TypeError, ValueError):
        raise ValueError(f"table_resolution must be a dict of get_table keys "
                         f"{list(RESOLUTION_KEYS)} or None, got {value!r}") from None
    unknown = sorted({k for k, _ in items} - set(RESOLUTION_KEYS))
    if unknown:
        raise ValueError(f"table_resolution: unknown keys {unknown}; valid: "
                         f"{list(RESOLUTION_KEYS)}")
    if design is None:
        raise ValueError("table_resolution applies to a MuscleDesign only; a force lookup "
                         "given as design is used as it is")
    return tuple(sorted(items))


def _source_pairs(config, value) -> tuple:
    try:
        pairs = tuple(sorted(dict(value).items()))
    except (TypeError, ValueError):
        raise ValueError(f"sources must be (field, source) pairs or a dict, got {value!r}") \
            from None
    names = {f.name for f in fields(config)}
    for k, v in pairs:
        if k not in names or not isinstance(v, str):
            raise ValueError(f"sources: {k!r} must be a field of {type(config).__name__} with "
                             f"a text source, got {v!r}")
    return pairs


def _same_value(a, b) -> bool:
    """Whether a config field keeps its value (a with_ that sets a field to what it is)."""
    if a is b:
        return True
    try:
        return type(a) is type(b) and bool(a == b)
    except (TypeError, ValueError):  # values whose == is not a truth value (arrays)
        return False



INTEGRATORS = {"": mujoco.mjtIntegrator.mjINT_EULER, "euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE}
"""``RobotConfig.integrator``: MuJoCo's integrator of each name ("": the robot's default)."""

@dataclass(frozen=True)
class RobotConfig:
    """What every robot config has (SI units). Subclasses add their own fields and call
    ``super().__post_init__()`` first.

    Every physical quantity is a :func:`hpam_robot.params.quantity` field (unit, range, source
    in its metadata), validated in one place (:func:`hpam_robot.params.check_fields`:
    ValueError naming the field and its range) and listed by ``params.describe``. The config
    is the one owner of the
    robot's physics: the robot, the env and the in-engine plugin read the valve, the gas model,
    the table options and the curve resolution from it (an env's explicit arguments become a
    changed copy, ``with_``; an explicit config is never overridden by an env default).

    design             the muscle: a MuscleDesign (default the preset "table1-a60") or a force
                       lookup that gives its geometry (see the module docstring)
    timestep_s         physics timestep, in (0, 0.01]
    limit_timeconst_s  solref time constant of the fiber limits (and the robot's other stiff
                       constraints); 0: the robot's default (:attr:`solref_timeconst_s`), else
                       in [2 timestep, 1] (2 timestep is the stiffest MuJoCo allows)
    gravity            (3,) m/s^2 in the world frame
    valve_tau_s        time constant of the first-order valve (s), in [0, 10] (0: ideal); unused
                       with ``gas``. An idealisation: it fills any chamber volume in the same
                       time, whatever the flow that needs (see :mod:`hpam_robot.actuation.bank`)
    gas                the gas model (:class:`~hpam_robot.actuation.pneumatics.GasConfig`: ISO
                       6358 valve into the muscle's volume) instead of the first-order valve, or
                       None
    line               the muscles' pneumatic line (:class:`~hpam_robot.actuation.valves.
                       PneumaticLine`: a named valve with its catalogue C and b, a tube of
                       stated bore and length, the supply pressure), or None. When given, it is
                       the gas model's one owner: ``gas`` is derived from it
                       (``line.gas_config()``) whatever ``gas`` was
    implicit_stiffness alpha in [0, 4] (0: off, explicit): with the gas model, each muscle's
                       stiffness (curve slope + trapped-gas spring at its current state) is
                       integrated linearly implicitly, as a damping alpha dt K solved by the
                       ``implicitfast`` integrator at the end-of-step velocity (the plugin's
                       "implicit stiffness"; alpha 1: backward Euler, >= 1/2 unconditionally
                       stable for a linear spring); it vanishes with dt. Ignored without gas
    integrator         MuJoCo's integrator: "" (default: Euler, or implicitfast with the
                       implicit stiffness), "euler", "implicitfast" or "discrete" (MuJoCo's
                       discrete step map: the constraint solve sees the implicit damping, so
                       a muscle held by a stop or equality stays consistent at larger dt)
    curve_resolution   the grid of the per-step lookup (:class:`CurveResolution`)
    table_resolution   the force table's resolution (``get_table`` keys p_kpa_max, n_p, n_eps,
                       p_scale_kpa; a dict or pairs, held as sorted pairs), or None: the
                       shipped default. With :meth:`table_options` it is the table's cache key
    sources            (field, source) pairs that state where this config's values of those
                       fields come from, replacing the class's ``source`` metadata in
                       ``params.describe`` (e.g. "derived: ..." for a value computed from a
                       named part)
    """

    design: Any = field(default_factory=lambda: preset("table1-a60"))
    timestep_s: float = quantity(1e-4, unit="s", range=(0.0, 0.01), lo_open=True,
                                 source="numerical choice (benchmarks/bench_worm.py)")
    limit_timeconst_s: float = 0.0
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    valve_tau_s: float = quantity(0.05, unit="s", range=(0.0, 10.0),
                                  source="assumed: first-order valve, an idealisation")
    gas: GasConfig | None = None
    line: PneumaticLine | None = None
    implicit_stiffness: float = quantity(0.0, unit="1", range=(0.0, 4.0),
                                         source="numerical: 0, explicit (v0/v1)")
    integrator: str = ""
    curve_resolution: CurveResolution = field(default_factory=CurveResolution)
    table_resolution: tuple | None = None
    sources: tuple = ()

    def __post_init__(self) -> None:
        muscle_geometry_mm(self.design)  # ValueError naming `design` if it is neither
        check_fields(self)
        # also for a subclass that redeclares the field without its metadata
        check_range("timestep_s", self.timestep_s, 0.0, 0.01, lo_open=True)
        if self.limit_timeconst_s != 0.0:
            check_range("limit_timeconst_s", self.limit_timeconst_s, 2 * self.timestep_s, 1.0)
        object.__setattr__(self, "gravity", check_gravity(self.gravity))
        if self.line is not None:
            if not isinstance(self.line, PneumaticLine):
                raise ValueError(f"line must be a PneumaticLine or None, got {self.line!r}")
            object.__setattr__(self, "gas", self.line.gas_config())
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {tuple(INTEGRATORS)}, got "
                             f"{self.integrator!r}")
        if self.gas is not None and not isinstance(self.gas, GasConfig):
            raise ValueError(f"gas must be a GasConfig or None, got {self.gas!r}")
        if self.table_resolution is not None:
            object.__setattr__(self, "table_resolution",
                               _resolution_pairs(self.table_resolution, self.muscle_design))
        object.__setattr__(self, "sources", _source_pairs(self, self.sources))
        if not isinstance(self.curve_resolution, CurveResolution):
            raise ValueError(f"curve_resolution must be a CurveResolution, got "
                             f"{self.curve_resolution!r}")

    def table_options(self) -> dict:
        """The model options of the muscle's force table (``hpam_core.table.get_table``
        ``options``: a pipe radius, elastic fibers); none by default (a subclass's choice)."""
        return {}

    @property
    def solref_timeconst_s(self) -> float:
        """The limits' time constant: ``limit_timeconst_s``, or 2 timestep when 0."""
        return self.limit_timeconst_s or 2.0 * self.timestep_s

    def with_(self, **changes):
        """A copy with some fields changed (validated again). A changed field loses its own
        ``sources`` entry unless ``changes`` gives new ``sources``: the entry said where the
        old value came from, not the new one (its class's source then applies)."""
        if self.sources and "sources" not in changes:
            changes = dict(changes, sources=tuple(
                (k, s) for k, s in self.sources
                if k not in changes or _same_value(getattr(self, k), changes[k])))
        return replace_checked(self, changes)

    @property
    def r_mm(self) -> float:
        """Muscle end radius (mm)."""
        return muscle_geometry_mm(self.design)[0]

    @property
    def h_max_mm(self) -> float:
        """Relaxed muscle length (mm)."""
        return muscle_geometry_mm(self.design)[1]

    @property
    def r_m(self) -> float:
        """Muscle end radius in m."""
        return units.mm_to_m(self.r_mm)

    @property
    def h_max_m(self) -> float:
        """Relaxed muscle length in m."""
        return units.mm_to_m(self.h_max_mm)

    @property
    def muscle_design(self) -> MuscleDesign | None:
        """The MuscleDesign of the muscle (its own or its lookup's), None for a lookup without."""
        if isinstance(self.design, MuscleDesign):
            return self.design
        inner = getattr(self.design, "design", None)
        return inner if isinstance(inner, MuscleDesign) else None

    def force_lookup(self) -> ForceLookup:
        """The muscle's force lookup: the config's own, or ``get_table(design)`` (shipped table,
        on-disk cache, or built)."""
        if isinstance(self.design, MuscleDesign):
            from hpam_core.table import get_table

            return get_table(self.design, options=self.table_options(),
                             **dict(self.table_resolution or ()))
        return self.design


class MuscleRobot:
    """A compiled robot with its muscle actuators (see the module docstring).

    Parameters
    ----------
    config : the robot's :class:`RobotConfig` subclass (``config_class``)
    table : ForceLookup, optional
        The muscle's force lookup; default ``config.force_lookup()``.
    curves : MuscleCurves, optional
        Precomputed :meth:`make_curves` (share them between robots of one config).
    valve_tau_s : float, optional
        Override of ``config.valve_tau_s`` (the robot's config is then ``config.with_(
        valve_tau_s=...)``; the config is the valve's one owner).
    actuation : "engine" (default) or "numpy"
        Where the muscles run (see the module docstring).
    gas : hpam_robot.actuation.pneumatics.GasConfig, optional
        Override of ``config.gas`` (the gas model instead of the first-order valve).
    stability : "raise", "warn" or "off"
        What the stability guard (:mod:`hpam_robot.actuation.stability`) does when the timestep
        exceeds the bound of the robot's stiffest element (:meth:`stability_elements`).

    Attributes: ``config``, ``actuation``, ``spec``, ``model``, ``data``, ``bank`` (the
    actuators: an EngineBank or a MuscleBank, one interface),
    ``muscle_names`` (tendon = actuator name of each muscle, in bank order), ``stability``
    (the guard's :class:`~hpam_robot.actuation.stability.Assessment`, None without elements).
    """

    config_class: ClassVar[type[RobotConfig]] = RobotConfig
    stability_safety: ClassVar[float] = SAFETY
    """Fraction of the stiffest element's explicit limit the guard accepts (each robot's own,
    measured by its guard study in benchmarks/bench_stability.py)."""

    def __init__(self, config: RobotConfig | None = None, table: ForceLookup | None = None, *,
                 curves: MuscleCurves | None = None, valve_tau_s: float | None = None,
                 actuation: str = "engine", gas: GasConfig | None = None,
                 stability: str = "raise") -> None:
        if actuation not in ACTUATIONS:
            raise ValueError(f"actuation must be one of {ACTUATIONS}, got {actuation!r}")
        config = self.config_class() if config is None else config
        if not isinstance(config, self.config_class):
            raise ValueError(f"config must be a {self.config_class.__name__}, got "
                             f"{type(config).__name__}")
        overrides = {k: v for k, v in (("valve_tau_s", valve_tau_s), ("gas", gas))
                     if v is not None}
        if gas is not None:
            overrides["line"] = None  # an explicit gas model replaces the config's line
        if overrides:
            config = config.with_(**overrides)
        if curves is None:
            curves = self.make_curves(table if table is not None else config.force_lookup(),
                                      config, config.curve_resolution)
        if abs(curves.h_max_m - config.h_max_m) > 1e-12:
            raise ValueError(f"curves.h_max_m = {curves.h_max_m} m does not match the muscle's "
                             f"h_max = {config.h_max_m} m")
        chamber = None if config.gas is None else ChamberModel(config.gas, curves)
        # the guard first: a refused timestep raises before anything is compiled
        elements = self.stability_elements_of(config, curves, chamber)
        assessment = None if elements is None or not elements else \
            enforce(assess(config.timestep_s, elements, self.stability_safety), stability)
        self.config = config
        self.actuation = actuation
        self.gas = config.gas
        self.chamber = chamber
        self.spec = (self.engine_spec(config, curves, chamber=self.chamber)
                     if actuation == "engine" else self.build_spec(config))
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.muscle_names: tuple[str, ...] = tuple(self._muscle_names())
        self._bind()
        self.bank = self.make_bank(curves, config.valve_tau_s)
        if elements is None:  # a robot whose elements need the compiled model
            elements = self.stability_elements()
            assessment = None if not elements else \
                enforce(assess(config.timestep_s, elements, self.stability_safety), stability)
        self.stability = assessment
        self.bank.reset(0.0)

    @classmethod
    def assess_config(cls, config: RobotConfig, curves: MuscleCurves) -> Assessment | None:
        """The stability guard's assessment of a robot of ``config`` with ``curves`` (None
        without elements), without raising: what a new config would get before it is built
        (envs check reset options and randomisation ranges with it). Builds the robot only if
        its elements need the compiled model."""
        chamber = None if config.gas is None else ChamberModel(config.gas, curves)
        elements = cls.stability_elements_of(config, curves, chamber)
        if elements is None:
            elements = cls(config, curves=curves, stability="off").stability_elements()
        return None if not elements else assess(config.timestep_s, elements,
                                                cls.stability_safety)

    # ---- what a robot supplies -----------------------------------------------------------------
    @classmethod
    def build_spec(cls, config: RobotConfig) -> mujoco.MjSpec:
        """The robot's scene as an MjSpec."""
        raise NotImplementedError

    @classmethod
    def engine_spec(cls, config: RobotConfig, curves: MuscleCurves,
                    valve_tau_s: float | None = None, chamber: ChamberModel | None = None
                    ) -> mujoco.MjSpec:
        """:meth:`build_spec` with the muscles (and pads) made ``hpam.muscle`` plugin actuators
        (:func:`hpam_robot.actuation.plugin.use_plugin`): controls = commanded pressures (kPa),
        activations = chamber pressures (kPa); the curves travel inside the spec. The valve is
        the config's (``valve_tau_s``: an override of ``config.valve_tau_s``); ``chamber``
        default: the config's gas model on ``curves``."""
        pads, gain = cls.engine_pads(config)
        tau = config.valve_tau_s if valve_tau_s is None else valve_tau_s
        if chamber is None and config.gas is not None:
            chamber = ChamberModel(config.gas, curves)
        alpha = getattr(config, "implicit_stiffness", 0.0)
        spec = use_plugin(cls.build_spec(config), curves, cls.muscle_names_of(config),
                          valve_tau_s=tau, pads=pads, pad_gain_n_per_m=gain,
                          gas=chamber, implicit_stiffness=alpha if chamber is not None else 0.0)
        integ = getattr(config, "integrator", "")
        if integ:
            spec.option.integrator = INTEGRATORS[integ]
        elif alpha > 0 and chamber is not None:  # the implicit stiffness needs an implicit step
            spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        return spec

    @classmethod
    def muscle_names_of(cls, config: RobotConfig) -> Sequence[str]:
        """The tendon (and actuator) name of each muscle of ``config``, in bank order."""
        raise NotImplementedError

    @classmethod
    def engine_pads(cls, config: RobotConfig) -> tuple[dict[str, list[str]], float]:
        """Each muscle's pad actuators (position servos towards the ``pad_target_m`` curve, right
        after the muscle in actuator order) and their stiffness (N/m); none by default."""
        return {}, 0.0

    @classmethod
    def make_curves(cls, table: ForceLookup, config: RobotConfig,
                    resolution: CurveResolution | None = None) -> MuscleCurves:
        """The resampled curves the robot's actuators need (default: force and r_max only)."""
        return MuscleCurves(table, resolution=resolution or CurveResolution(),
                            h_max_mm=config.h_max_mm)

    @classmethod
    def curves_key(cls, config: RobotConfig, resolution: CurveResolution) -> Hashable:
        """What :meth:`make_curves` depends on besides the table (a cache key)."""
        return resolution

    def _muscle_names(self) -> Sequence[str]:
        """The tendon (and actuator) name of each muscle, in bank order."""
        return self.muscle_names_of(self.config)

    def _aux_outputs(self) -> Sequence[AuxOutput]:
        """Further actuator outputs of the muscles' lookup (none by default)."""
        return ()

    def _bind(self) -> None:
        """Look up the ids the readouts use (called after compiling, before the actuators)."""

    @classmethod
    def stability_elements_of(cls, config: RobotConfig, curves: MuscleCurves,
                              chamber: ChamberModel | None) -> Sequence[Element] | None:
        """The stiff elements the stability guard checks the timestep against, from the config
        and curves alone (so that a config can be judged before it is built); None: this robot
        needs its compiled model (:meth:`stability_elements`). Default: none (no guard)."""
        if cls.stability_elements is not MuscleRobot.stability_elements:
            return None
        return ()

    def stability_elements(self) -> Sequence[Element]:
        """The stiff elements of this robot (default: :meth:`stability_elements_of` of its
        config, curves and chamber)."""
        out = self.stability_elements_of(self.config, self.bank.curves, self.chamber)
        return () if out is None else out

    @staticmethod
    def rise_kpa_s_of(config: RobotConfig, curves: MuscleCurves,
                      chamber: ChamberModel | None) -> float:
        """Fastest pressure rise of the actuators (kPa/s): p_max / tau of the first-order valve
        (inf for an ideal one), or the gas model's fill rate of a relaxed chamber at p = 0."""
        if chamber is not None:
            return chamber.rise_kpa_s()
        tau = config.valve_tau_s
        return math.inf if tau == 0.0 else curves.p_kpa_max / tau

    def pressure_rise_kpa_s(self) -> float:
        """:meth:`rise_kpa_s_of` this robot."""
        return self.rise_kpa_s_of(self.config, self.bank.curves, self.chamber)

    def _perturb(self, qpos_noise: float, rng: np.random.Generator) -> None:
        """Add the reset noise to ``data.qpos`` (after mj_resetData)."""
        raise NotImplementedError

    def _flat(self, p_kpa) -> NDArray:
        """Pressures (kPa) as the bank's (n,) array or a scalar (subclasses accept more shapes)."""
        return np.asarray(p_kpa, dtype=float)

    # ---- actuators -----------------------------------------------------------------------------
    def make_bank(self, curves: MuscleCurves, valve_tau_s: float) -> EngineBank | MuscleBank:
        """The muscles' actuators: the one place they are created (override it to drive the same
        muscles another way): an :class:`EngineBank` on the plugin's actuators, or the numpy
        :class:`MuscleBank` (``actuation="numpy"``)."""
        names = self.muscle_names
        if self.actuation == "engine":
            return EngineBank(self.model, self.data, curves, names, chamber=self.chamber)
        return MuscleBank(self.model, self.data, curves, names, names, valve_tau_s=valve_tau_s,
                          aux=self._aux_outputs(), chamber=self.chamber)

    # ---- sizes and time ------------------------------------------------------------------------
    @property
    def n_muscles(self) -> int:
        return len(self.muscle_names)

    @property
    def p_kpa_max(self) -> float:
        """Largest pressure (kPa) the table allows."""
        return self.bank.curves.p_kpa_max

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    # ---- commands, reset, step -----------------------------------------------------------------
    def set_pressures(self, p_kpa) -> None:
        """Commanded pressures (kPa), shape (n_muscles,) or scalar, each in [0, p_kpa_max]."""
        self.bank.set_command(self._flat(p_kpa))

    def reset(self, qpos_noise: float = 0.0, rng: np.random.Generator | None = None,
              pressure_kpa=0.0) -> None:
        """At rest in the relaxed pose, chamber and commanded pressures ``pressure_kpa``; with
        ``qpos_noise`` > 0 the subclass's noise (needs ``rng``). Ends with mj_forward."""
        mujoco.mj_resetData(self.model, self.data)
        if qpos_noise:
            if rng is None:
                raise ValueError("rng is required when qpos_noise > 0")
            self._perturb(qpos_noise, rng)
        self.bank.reset(self._flat(pressure_kpa))

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps with the muscles acting."""
        self.bank.step(nstep)

    # ---- energy and bounds ---------------------------------------------------------------------
    def energy_j(self) -> float:
        """Kinetic + potential (springs, gravity) energy (J); valid after a step or mj_forward.
        The muscles' work is not a potential and is not included."""
        return float(self.data.energy.sum())

    def kinetic_energy_j(self) -> float:
        """Kinetic energy (J)."""
        return float(self.data.energy[1])

    def stretch_max(self) -> float:
        """Largest L / h_max - 1 over the muscles (> 0: a muscle stretched past h_max)."""
        return self.bank.stretch_max()

    def work_bound_j(self) -> float:
        """Work of one full contraction of every muscle at the table's largest pressure (J): an
        upper bound for the kinetic energy the muscles can pump in from rest in one stroke."""
        return self.bank.work_bound_j()


__all__ = ["MuscleRobot", "RobotConfig", "muscle_geometry_mm"]
