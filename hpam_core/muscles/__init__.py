"""Muscle types behind one protocol (:class:`MuscleModel`): what a robot takes as its muscle.

- the h-PAM: :class:`hpam_core.table.ForceTable` (``get_table(design)``), tabulated from the
  energy model;
- :class:`StraightFiberMuscle`: alpha = 0, no rubber, from the closed form of
  :mod:`hpam_core.reference`;
- :class:`ChouHannafordMuscle`: the ideal cylindrical McKibben (closed form, no end effects).

Each gives force, stiffness and r_max (``lookup``), volume and eps_max, and its geometry
(``r_mm``, ``h_max_mm``), so ``WormConfig(design=m)`` or ``ArmConfig(design=m)`` runs it.
"""

from .chou_hannaford import ChouHannafordMuscle
from .protocol import ForceLookup, MuscleModel
from .straight_fiber import StraightFiberMuscle

__all__ = ["ChouHannafordMuscle", "ForceLookup", "MuscleModel", "StraightFiberMuscle"]
