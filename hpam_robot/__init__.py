"""MuJoCo robots driven by h-PAM force tables.

Layers, one way: force table (hpam_core.table) -> :mod:`.actuator` (muscle bank on tendons) ->
scene builders (:mod:`.worm`, :mod:`.rigs`) -> controllers (:mod:`.gait`) and runs
(:mod:`.locomotion`). Units: SI inside MuJoCo, mm/N/kPa in the tables; :mod:`.units` converts.
"""

from .actuator import AuxOutput, CurveResolution, ForceLookup, MuscleBank, MuscleCurves
from .arm import Arm, ArmConfig, arm_curves
from .gait import TravellingWave
from .locomotion import GaitSummary, Trajectory, simulate, summarize
from .worm import Worm, WormConfig, build_spec, worm_curves, write_mjcf

__all__ = [
    "Arm",
    "ArmConfig",
    "AuxOutput",
    "CurveResolution",
    "ForceLookup",
    "GaitSummary",
    "MuscleBank",
    "MuscleCurves",
    "Trajectory",
    "TravellingWave",
    "Worm",
    "WormConfig",
    "arm_curves",
    "build_spec",
    "simulate",
    "summarize",
    "worm_curves",
    "write_mjcf",
]

from . import envs as _envs  # noqa: E402,F401  registers hpam/Worm-v0, hpam/Arm-v0 (idempotent)
