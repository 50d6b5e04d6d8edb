"""What a robot needs from a muscle, of any type: the :class:`ForceLookup` and :class:`MuscleModel`
protocols.

The actuators (``hpam_robot.actuation``) need only :class:`ForceLookup`: ``p_kpa_max`` and
``lookup(eps, p_kpa) -> (force_n, dforce_deps, r_max_mm)``. A robot also needs the muscle's
geometry (its end radius ``r_mm``, the lid radius the robot's disks take, and its relaxed height
``h_max_mm``, the tendon's rest length) and, for the gas model, its inner volume ``volume_mm3``.
:class:`MuscleModel` is all of it; ``eps_max(p_kpa)`` (the free contraction) is optional for the
actuators (they find F = 0 on a probe grid without it) but every type here has it.

Conventions every muscle type keeps (the h-PAM's :class:`hpam_core.table.ForceTable` sets them):

- eps = 1 - h / h_max (dimensionless), p in kPa (gauge), F in N (>= 0: a muscle only pulls),
  dF/deps in N per unit contraction at fixed p, r_max (largest radius of the muscle) and r in mm,
  V in mm^3;
- F = 0 for eps >= eps_max(p), and F = 0, r_max = r at p = 0;
- inputs broadcast; NaN/inf or p outside [0, p_kpa_max] -> ValueError.

A ForceTable conforms (its ``r_mm`` and ``h_max_mm`` are its design's).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from numpy.typing import NDArray


@runtime_checkable
class ForceLookup(Protocol):
    """What the actuator layer needs from a force table (:class:`hpam_core.table.ForceTable`).

    ``lookup(eps, p_kpa)`` takes broadcastable arrays of contraction (dimensionless) and pressure
    (kPa) and returns ``(force_n, dforce_deps, r_max_mm)`` arrays of the broadcast shape, with
    F = 0 for eps >= eps_max(p) and F = 0, r_max = r at p = 0.
    """

    p_kpa_max: float

    def lookup(self, eps, p_kpa) -> tuple[NDArray, NDArray, NDArray]: ...


@runtime_checkable
class MuscleModel(ForceLookup, Protocol):
    """A muscle type a robot can take by config: a :class:`ForceLookup` with its geometry and
    volume.

    r_mm        end (lid) radius, mm
    h_max_mm    relaxed height (the length at eps = 0, fibers taut), mm
    volume_mm3(eps, p_kpa) -> inner volume (mm^3), broadcast shape
    eps_max(p_kpa)         -> free contraction at p (dimensionless), shape of p_kpa
    """

    r_mm: float
    h_max_mm: float

    def volume_mm3(self, eps, p_kpa) -> NDArray: ...

    def eps_max(self, p_kpa) -> NDArray: ...


__all__ = ["ForceLookup", "MuscleModel"]
