"""MuJoCo robots driven by h-PAM force tables.

Layers, one way: force table (hpam_core.table) -> :mod:`.actuation` (muscle bank on tendons) ->
:mod:`.robots` (worm, arm, test rig) -> :mod:`.control` (gait, reach controller) and
:mod:`.analysis` (locomotion runs, stress runs, workspace) -> :mod:`.envs` (Gymnasium) and
:mod:`.recording` (Rerun). Units: SI inside MuJoCo, mm/N/kPa in the tables; :mod:`.units` converts.
"""

from .actuation.bank import AuxOutput, CurveResolution, ForceLookup, MuscleBank, MuscleCurves
from .analysis.locomotion import GaitSummary, Trajectory, simulate, summarize
from .control.gait import TravellingWave
from .robots.arm import Arm, ArmConfig, arm_curves
from .robots.worm import Worm, WormConfig, build_spec, worm_curves, write_mjcf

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
