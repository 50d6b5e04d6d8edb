"""Muscle actuation: force tables on MuJoCo tendons.

:mod:`.bank`: the numpy reference :class:`MuscleBank` (valve, lookup, limits, aux outputs), its
resampled :class:`MuscleCurves` and the :class:`ForceLookup` protocol any force table meets.
:mod:`.plugin`: the same muscles inside MuJoCo (the ``hpam.muscle`` engine plugin, C, built with
the package): loading it and wiring a spec's actuators to it; :mod:`.engine`: :class:`EngineBank`,
the bank's interface on such a model.
"""

from .bank import AuxOutput, CurveResolution, ForceLookup, MuscleBank, MuscleCurves, MuscleModel

ACTUATIONS = ("engine", "numpy")
"""How a robot runs its muscles: "engine", inside mj_step (:mod:`.plugin`, :mod:`.engine`), or
"numpy", the reference :class:`MuscleBank` between mj_step1 and mj_step2."""

__all__ = ["ACTUATIONS", "AuxOutput", "CurveResolution", "ForceLookup", "MuscleBank", "MuscleCurves",
           "MuscleModel"]
