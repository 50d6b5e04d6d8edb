"""Muscle actuation: force tables on MuJoCo tendons.

:mod:`.bank`: the numpy reference :class:`MuscleBank` (valve, lookup, limits, aux outputs), its
resampled :class:`MuscleCurves` and the :class:`ForceLookup` protocol any force table meets.
"""

from .bank import AuxOutput, CurveResolution, ForceLookup, MuscleBank, MuscleCurves

__all__ = ["AuxOutput", "CurveResolution", "ForceLookup", "MuscleBank", "MuscleCurves"]
