"""Stiffness of a vented (p = 0) muscle, from its fibers and its rubber (no measured value exists).

The paper shows a vented h-PAM bent by hand (Fig. 18, a photo: "adequate flexibility") and
measures no bending stiffness. This module derives the elastic constants of a vented muscle
at its relaxed length h_max from the design alone, as thin-beam and thin-shell estimates:

- **Fibers in tension** (the shell's axial stiffness at h_max): each straight fiber of length
  L_f, modulus E and diameter d is an axial spring E (pi d^2 / 4) / L_f; an axial stretch dz of the
  muscle (lids not turning) stretches a fiber by (h / L_f) dz, so the shell is
  ``k = N E A / L_f (h / L_f)^2``. About 230 N/mm for Table 1: the vented muscle cannot be
  stretched past h_max.
- **Fibers in compression**: a fiber clamped at both lids buckles at 4 pi^2 E I / L_f^2 (about
  1 mN for Table 1), so the fibers carry no compression: a vented muscle shortens freely.
- **Bending, untensioned** (the "flexibility" of Fig. 18): the lids turned by theta relative to
  each other about a transverse axis. The fibers cannot stretch, so the muscle does not bend
  about its centre line but pivots about its convex edge; what resists is (a) the rubber tube as a
  thin-walled beam, E_r = 3 mu0 (incompressible, mu0 the Ogden small-strain shear modulus),
  I(z) = pi rho(z)^3 t along the relaxed hyperboloid rho(z), compliance int dz / (E_r I(z)), and
  (b) each fiber bent on its own, N E I_f / L_f (torsion counted as bending: GJ = EI / (1 + nu),
  within 25 % for nu = 0.33, a handbook value for NiTi). Both are tiny (about 4e-3 and 1e-4 N m/rad for Table 1).
- **Bending, taut** (fibers held taut by an axial pull larger than the bending moment / r): the
  fiber ends sit at radius r, a lid turned by theta stretches fiber j by (h / L_f) r sin(psi_j)
  theta, so ``K = k r^2 / 2`` (about 70 N m/rad for Table 1), some 10^4 times the untensioned
  value. A vented muscle is therefore stiff only while something pulls it taut, and then only up
  to the moment that slackens its concave side.

The rubber's modulus is the Ogden fit's small-strain value (Table 1's DragonSkin fit gives
mu0 = 2.28 kPa; its secant modulus at 100 % uniaxial strain is about 5 times larger), so the rubber
figures are lower estimates; the arm benchmark shows that even 100 times more changes nothing
that matters (``benchmarks/bench_arm_stiffness.py``).

Units: mm, N, MPa (N/mm^2); bending stiffnesses in N mm/rad, axial stiffnesses in N/mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .design import MuscleDesign

N_QUADRATURE = 401
"""Points of the trapezoidal rule along the muscle's axis (the integrands are smooth)."""


@dataclass(frozen=True)
class VentedStiffness:
    """Elastic constants of a vented muscle at h_max (see the module docstring).

    fiber_axial_n_per_mm       the fiber shell in tension along the axis, N E A / L_f (h/L_f)^2
    fiber_buckling_n           axial load at which all fibers buckle (clamped ends)
    rubber_axial_n_per_mm      the rubber tube in axial compression, 1 / int dz / (E_r 2 pi rho t)
    rubber_bending_nmm_per_rad the rubber tube as a thin-walled beam, 1 / int dz / (E_r pi rho^3 t)
    fiber_bending_nmm_per_rad  the fibers bent one by one, N E I_f / L_f
    taut_bending_nmm_per_rad   bending with the fibers held taut, fiber_axial r^2 / 2
    """

    fiber_axial_n_per_mm: float
    fiber_buckling_n: float
    rubber_axial_n_per_mm: float
    rubber_bending_nmm_per_rad: float
    fiber_bending_nmm_per_rad: float
    taut_bending_nmm_per_rad: float

    @property
    def bending_nmm_per_rad(self) -> float:
        """Untensioned bending stiffness of the vented muscle: rubber + fibers (N mm/rad)."""
        return self.rubber_bending_nmm_per_rad + self.fiber_bending_nmm_per_rad


def relaxed_radius_mm(design: MuscleDesign, s) -> np.ndarray:
    """Radius (mm) of the relaxed hyperboloid at height s h_max, s in [0, 1]:
    r sqrt(1 - 2 s (1 - s) (1 - cos a)) (r at the lids, r cos(a/2) at the waist)."""
    s = np.asarray(s, dtype=float)
    return design.r_mm * np.sqrt(1.0 - 2.0 * s * (1.0 - s) * (1.0 - math.cos(design.alpha_rad)))


def _series(design: MuscleDesign, per_length) -> float:
    """1 / int_0^h dz / per_length(rho(z)) by the trapezoidal rule (0 when per_length is 0)."""
    s = np.linspace(0.0, 1.0, N_QUADRATURE)
    rho = relaxed_radius_mm(design, s)
    g = per_length(rho)
    if not np.all(g > 0.0):
        return 0.0
    return 1.0 / (design.h_max_mm * np.trapezoid(1.0 / g, s))


def vented_stiffness(design: MuscleDesign) -> VentedStiffness:
    """The vented muscle's elastic constants (:class:`VentedStiffness`) from its design:
    fibers (count, diameter, modulus, relaxed length) and rubber (Ogden mu0, thickness t)."""
    if not isinstance(design, MuscleDesign):
        raise ValueError(f"design must be a MuscleDesign, got {type(design).__name__}")
    n, d, e_f = design.n_fibers, design.fiber_diameter_mm, design.fiber_modulus_mpa
    h, lf, r = design.h_max_mm, design.fiber_length_mm, design.r_mm
    area = math.pi * d**2 / 4.0
    inertia = math.pi * d**4 / 64.0
    proj = h / lf  # the fiber's direction cosine with the muscle axis
    k_fib = n * e_f * area / lf * proj**2
    buckle = n * 4.0 * math.pi**2 * e_f * inertia / lf**2 * proj
    e_r = 3.0 * design.ogden.mu0_mpa
    t = design.t_mm
    k_rub = _series(design, lambda rho: e_r * 2.0 * math.pi * rho * t) if t > 0 else 0.0
    b_rub = _series(design, lambda rho: e_r * math.pi * rho**3 * t) if t > 0 else 0.0
    b_fib = n * e_f * inertia / lf
    return VentedStiffness(
        fiber_axial_n_per_mm=k_fib,
        fiber_buckling_n=buckle,
        rubber_axial_n_per_mm=float(k_rub),
        rubber_bending_nmm_per_rad=float(b_rub),
        fiber_bending_nmm_per_rad=b_fib,
        taut_bending_nmm_per_rad=k_fib * r**2 / 2.0,
    )


__all__ = ["N_QUADRATURE", "VentedStiffness", "relaxed_radius_mm", "vented_stiffness"]
