"""Muscle types behind one protocol (:class:`MuscleModel`): what a robot takes as its muscle.

- the h-PAM: :class:`hpam_core.table.ForceTable` (``get_table(design)``), tabulated from the
  energy model;
- :class:`StraightFiberMuscle`: alpha = 0, no rubber, from the closed form of
  :mod:`hpam_core.model.reference`;
- :class:`ChouHannafordMuscle`: the ideal cylindrical McKibben (closed form, no end effects);
- :func:`mckibben_muscle`: the McKibben with end effects (:mod:`.mckibben`, the h-PAM's energy
  principle with a helical braid clamped to the lids), tabulated as a :class:`TabulatedMuscle`.

Each gives force, stiffness and r_max (``lookup``), volume and eps_max, and its geometry
(``r_mm``, ``h_max_mm``), so ``WormConfig(design=m)`` or ``ArmConfig(design=m)`` runs it.
"""

from .chou_hannaford import ChouHannafordMuscle
from .mckibben import McKibbenDesign, mckibben_muscle
from .protocol import ForceLookup, MuscleModel
from .straight_fiber import StraightFiberMuscle
from .tabulated import TabulatedMuscle

__all__ = ["ChouHannafordMuscle", "ForceLookup", "McKibbenDesign", "MuscleModel",
           "StraightFiberMuscle", "TabulatedMuscle", "mckibben_muscle"]
