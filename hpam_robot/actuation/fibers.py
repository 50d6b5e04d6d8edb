"""The muscles' fiber stress at a state (eps, F, p): the force table's own where it records it,
else an estimate from the lid's force balance; and the fibers' strength.

- The table's own: ``ForceTable.fiber_stress_mpa`` (the largest link tension over the fiber's
  area from the solver's multipliers, ``hpam_core``; tables built since fiber stresses are
  recorded).
- The estimate (:func:`lid_balance_stress_mpa`): the fibers hold the lid against the muscle's
  pull F and the pressure on the lid, n_f T cos(beta) = F + p pi r^2, so
  sigma = (F + p pi r^2) / (n_f A_f cos(beta)), beta the relaxed fiber's angle to the axis
  (cos(beta) = h_max / L_fiber), A_f = pi d^2 / 4. The rubber's share of the axial load (a few N
  for Table 1) is neglected and a bulged fiber leaves the lid at a larger angle than the relaxed
  one, so the true stress is somewhat higher. For the Table 1 muscle at 50 kPa and eps 0.01
  it gives 3.23 GPa where the solver gives 3.3 GPa (docs: model notes).
- The strength: the table's fiber law's (``ForceTable.model.fiber.strength_mpa``), else
  ``hpam_core.model.fiber.FIBER_STRENGTH_MPA`` (superelastic NiTi, SMC-017: 1068 MPa).

Units: MPa, N, kPa.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numpy.typing import NDArray

from hpam_core import MuscleDesign
from hpam_core.model.fiber import FIBER_STRENGTH_MPA


def lid_balance_stress_mpa(design: MuscleDesign, force_n, p_kpa) -> NDArray:
    """Fiber stress estimate (MPa) from the lid's axial force balance, elementwise (module
    docstring)."""
    f = np.asarray(force_n, dtype=float)
    p = np.asarray(p_kpa, dtype=float)
    area_lid_mm2 = math.pi * design.r_mm**2
    cos_b = design.h_max_mm / design.fiber_length_mm
    a_f = math.pi * design.fiber_diameter_mm**2 / 4.0
    return (f + 1e-3 * p * area_lid_mm2) / (design.n_fibers * a_f * cos_b)


def records_fiber_stress(table) -> bool:
    """Whether ``table`` holds solved fiber stresses (``fiber_stress_nodes``)."""
    return getattr(table, "fiber_stress_nodes", None) is not None and \
        callable(getattr(table, "fiber_stress_mpa", None))


def fiber_stress_mpa(table, design: MuscleDesign | None, eps, force_n, p_kpa) -> NDArray:
    """The largest fiber stress (MPa) of muscles at contraction ``eps``, force ``force_n`` (N)
    and pressure ``p_kpa`` (kPa), elementwise: the table's own if it records them, else the
    lid-balance estimate of ``design``, else NaN. Pressures are clipped to the table's range,
    contractions to >= 0."""
    return FiberStress(table, design)(eps, force_n, p_kpa)


class FiberStress:
    """:func:`fiber_stress_mpa` of one table and design, its constants worked out once (an env
    step's readout): ``FiberStress(table, design)(eps, force_n, p_kpa)``, the same values."""

    def __init__(self, table, design: MuscleDesign | None) -> None:
        self.table, self.design = table, design
        self._p_max = float(table.p_kpa_max)
        self._records = records_fiber_stress(table)
        if design is not None:  # lid_balance_stress_mpa's constants, in its order
            self._area_lid_mm2 = math.pi * design.r_mm**2
            cos_b = design.h_max_mm / design.fiber_length_mm
            a_f = math.pi * design.fiber_diameter_mm**2 / 4.0
            self._den = design.n_fibers * a_f * cos_b

    def __call__(self, eps, force_n, p_kpa) -> NDArray:
        p = np.minimum(np.maximum(np.asarray(p_kpa, dtype=float), 0.0), self._p_max)
        if self._records:
            e = np.maximum(np.asarray(eps, dtype=float), 0.0)
            return np.asarray(self.table.fiber_stress_mpa(e, p), dtype=float)
        if self.design is None:
            return np.full(np.shape(p), np.nan)
        f = np.asarray(force_n, dtype=float)
        return (f + 1e-3 * p * self._area_lid_mm2) / self._den


def fiber_strength_mpa(table) -> float:
    """The fibers' strength (MPa): the table's fiber law's, else ``FIBER_STRENGTH_MPA``."""
    law = getattr(getattr(table, "model", None), "fiber", None)
    s = getattr(law, "strength_mpa", None)
    return float(s) if s is not None else FIBER_STRENGTH_MPA


class StrengthWatch:
    """An episode's over-strength flag: :meth:`check` says whether any fiber stress exceeds the
    strength at this step and warns at the first such step of the episode only (RuntimeWarning);
    :meth:`reset` starts a new episode. ``who`` names the robot in the warning."""

    def __init__(self, who: str):
        self.who = who
        self.warned = False

    def reset(self) -> None:
        self.warned = False

    def check(self, sigma_mpa, strength_mpa: float, t_s: float) -> bool:
        top = float(np.max(sigma_mpa))  # nanmax's value when no stress is NaN, cheaper
        if math.isnan(top):
            top = float(np.nanmax(sigma_mpa))
        over = bool(top > strength_mpa)
        if over and not self.warned:
            self.warned = True
            warnings.warn(f"{self.who}: a fiber stress of {np.nanmax(sigma_mpa):.0f} MPa "
                          f"exceeds the fibers' strength {strength_mpa:.0f} MPa at t = "
                          f"{t_s:.3f} s (muscle {int(np.nanargmax(sigma_mpa))}); further steps "
                          f"of this episode are flagged in info['fiber_over_strength'] only",
                          RuntimeWarning, stacklevel=4)  # the env's step or reset
        return over


__all__ = ["FiberStress", "StrengthWatch", "fiber_strength_mpa", "fiber_stress_mpa", "lid_balance_stress_mpa",
           "records_fiber_stress"]
