"""The ideal cylindrical McKibben muscle (Chou and Hannaford 1996), closed form.

A braid of fibers of length b making n turns, braid angle theta from the axis, on a cylinder
with no end effects and a wall of zero thickness:

    L = b cos(theta),  D = b sin(theta) / (n pi),  V = b^3 sin^2(theta) cos(theta) / (4 pi n^2),
    F = p b^2 (3 cos^2(theta) - 1) / (4 pi n^2)        (F = -p dV/dL, virtual work)

From the relaxed length L0 = h_max, diameter D0 = 2 r and angle theta0: b = L0 / cos(theta0),
n = b sin(theta0) / (pi D0); a contraction eps gives cos(theta) = (1 - eps) cos(theta0).
F = 0 at cos^2(theta) = 1/3 (54.7 deg): eps_max = 1 - 1 / (sqrt(3) cos(theta0)), the same at
every pressure. Beyond eps_max the muscle is slack: F = 0, dF = 0 and the shape of eps_max.

The lids (radius r, the relaxed braid radius) are the muscle's ends; r_max = D / 2 is the
cylinder's radius (the model has no end restraint, so the whole muscle bulges). At p = 0:
F = 0, r_max = r, V the relaxed cylinder's (the tables' convention).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._checks import eps_p, positive


@dataclass(frozen=True)
class ChouHannafordMuscle:
    """Ideal McKibben: relaxed radius ``r_mm`` and length ``h_max_mm`` (mm), braid angle
    ``theta0_deg`` from the axis in (0, 54.7) deg, pressures up to ``p_kpa_max`` (kPa).
    A :class:`hpam_core.muscles.MuscleModel`."""

    r_mm: float = 25.0
    h_max_mm: float = 50.0
    theta0_deg: float = 25.0
    p_kpa_max: float = 100.0

    def __post_init__(self) -> None:
        for name in ("r_mm", "h_max_mm", "p_kpa_max"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        t = float(self.theta0_deg)
        t_max = math.degrees(math.acos(1.0 / math.sqrt(3.0)))
        if not (math.isfinite(t) and 0.0 < t < t_max):
            raise ValueError(f"theta0_deg must be in (0, {t_max:.4f}) deg, got {self.theta0_deg!r}")
        object.__setattr__(self, "theta0_deg", t)

    @property
    def fiber_length_mm(self) -> float:
        """b = L0 / cos(theta0), mm."""
        return self.h_max_mm / math.cos(math.radians(self.theta0_deg))

    @property
    def turns(self) -> float:
        """n = b sin(theta0) / (pi D0)."""
        return self.fiber_length_mm * math.sin(math.radians(self.theta0_deg)) / (
            2.0 * math.pi * self.r_mm)

    @property
    def eps_max_value(self) -> float:
        return 1.0 - 1.0 / (math.sqrt(3.0) * math.cos(math.radians(self.theta0_deg)))

    def _state(self, eps, p_kpa):
        e, p = eps_p(eps, p_kpa, self.p_kpa_max)
        em = self.eps_max_value
        ec = np.clip(e, 0.0, em)  # eps <= 0: the relaxed braid (fibers taut, no stretch)
        c0 = math.cos(math.radians(self.theta0_deg))
        c = (1.0 - ec) * c0
        s = np.sqrt(1.0 - c * c)
        return e, p, ec, c, s, c0

    def lookup(self, eps, p_kpa) -> tuple[NDArray, NDArray, NDArray]:
        """(F in N, dF/deps in N, r_max in mm), broadcast shape."""
        e, p, _ec, c, s, c0 = self._state(eps, p_kpa)
        b, n = self.fiber_length_mm, self.turns
        k = p * 1e-3 * b * b / (4.0 * math.pi * n * n)  # N
        slack = e >= self.eps_max_value
        F = np.where(slack, 0.0, np.maximum(k * (3.0 * c * c - 1.0), 0.0))
        dF = np.where(slack | (e < 0.0), 0.0, -6.0 * k * c * c0)
        R = np.where(p > 0.0, b * s / (2.0 * math.pi * n), self.r_mm)
        return F, dF, R

    def volume_mm3(self, eps, p_kpa) -> NDArray:
        """V = b^3 sin^2 cos / (4 pi n^2) (mm^3); the relaxed cylinder at p = 0."""
        _e, p, _ec, c, s, _c0 = self._state(eps, p_kpa)
        b, n = self.fiber_length_mm, self.turns
        V = b ** 3 * s * s * c / (4.0 * math.pi * n * n)
        return np.where(p > 0.0, V, math.pi * self.r_mm ** 2 * self.h_max_mm)

    def eps_max(self, p_kpa) -> NDArray:
        p = np.asarray(p_kpa, dtype=float)
        eps_p(0.0, p, self.p_kpa_max)
        return np.full(p.shape, self.eps_max_value)


__all__ = ["ChouHannafordMuscle"]
