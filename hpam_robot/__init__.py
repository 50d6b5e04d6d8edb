"""MuJoCo robots driven by h-PAM force tables.

Layers, one way: force table (hpam_core.table) -> :mod:`.actuation` (muscles on tendons: inside
MuJoCo, the ``hpam.muscle`` engine plugin that ``import hpam_robot`` registers, or the numpy
reference bank) ->
:mod:`.robots` (worm, arm, test rig) -> :mod:`.control` (gait, reach controller) and
:mod:`.analysis` (locomotion runs, stress runs, workspace) -> :mod:`.envs` (Gymnasium) and
:mod:`.recording` (Rerun). Units: SI inside MuJoCo, mm/N/kPa in the tables; :mod:`.units` converts.
"""

from .actuation.plugin import load as _load_plugin

_load_plugin()  # registers the in-engine actuator "hpam.muscle" (the package's own library, once)

from .actuation.bank import (
    AuxOutput,
    CurveResolution,
    ForceLookup,
    MuscleBank,
    MuscleCurves,
    MuscleModel,
)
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
    "MuscleModel",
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

from . import envs as _envs  # noqa: F401  registers hpam/Worm-v0, hpam/Arm-v0 (idempotent)
