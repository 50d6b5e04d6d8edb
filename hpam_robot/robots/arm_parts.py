"""The arm's physical parts as named components: materials, the central backbone spring, the
plates, the muscles' own mass, and where the neighbouring muscles' bulges meet.

Every quantity is a field of a frozen dataclass with its unit, allowed range and source
(:func:`hpam_robot.params.quantity`); :func:`hpam_robot.params.check_fields` validates a
component from that metadata (ValueError naming the field and its range). Formulas:

- helical compression spring, axial rate ``k = G d^4 / (8 D^3 n_a)`` (Shigley's Mechanical
  Engineering Design, 10th ed., eq. 10-9); bending rate about a transverse axis
  ``K_b = E d^4 / (32 n_a D (2 + nu))`` (Wahl, Mechanical Springs, 2nd ed. 1963, ch. 8: each coil
  a ring of wire under a moment, half bending, half torsion: theta = n pi D M (2 + nu) /
  (2 E I), I = pi d^4 / 64, nu = E / (2 G) - 1); buckling of a spring compressed between
  parallel plates (end condition constant alpha = 0.5), Shigley eq. 10-10:
  ``y_cr = L0 C1 (1 - sqrt(1 - C2 / lambda^2))``, ``C1 = E / (2 (E - G))``,
  ``C2 = 2 pi^2 (E - G) / (2 G + E)``, ``lambda = alpha L0 / D`` (absolutely stable when
  ``C2 / lambda^2 >= 1``);
- a plate: a solid disc, mass = density x pi R^2 t;
- a muscle's own mass: its rubber tube (the relaxed hyperboloid's area x wall thickness x the
  rubber's density) and its fibers (n_f x relaxed length x pi d^2 / 4 x density); its lids are
  the arm's plates (the plates carry the muscles' sites), not counted twice;
- neighbour contact: the three muscle axes of a segment lie at ``muscle_offset`` from the arm's
  axis, 120 deg apart, so neighbouring axes are ``sqrt(3) muscle_offset`` apart and two equal
  bulges touch when each reaches ``r_max = sqrt(3) / 2 muscle_offset`` (the force table's r_max,
  the bulge radius). :func:`contact_eps` is the contraction where that happens (at the table's
  largest pressure, where a bulge is largest); beyond it the muscle model (a free membrane) no
  longer holds.

Units: SI (m, kg, Pa, N/m, N m/rad) unless a field says otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hpam_core import MuscleDesign
from hpam_core.model.vented import relaxed_radius_mm

from ..actuation.pneumatics import GasConfig
from ..actuation.valves import PneumaticLine
from ..params import check_fields, quantity

SQRT3 = math.sqrt(3.0)


_DATASHEET = "the material's datasheet (each Material's `source`)"
_SIZED = "assumed: design choice, sized (see class)"


# ---- materials ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Material:
    """A solid's density and elastic moduli. ``name`` and ``source`` say what and where from."""

    name: str
    density_kg_m3: float = quantity(1000.0, unit="kg/m^3", range=(0.0, 25_000.0),
                                    source=_DATASHEET, lo_open=True)
    youngs_modulus_pa: float = quantity(1e9, unit="Pa", range=(0.0, 1e12), source=_DATASHEET,
                                        lo_open=True)
    shear_modulus_pa: float = quantity(0.4e9, unit="Pa", range=(0.0, 1e12), source=_DATASHEET,
                                       lo_open=True)
    source: str = ""

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def poisson_ratio(self) -> float:
        """nu = E / (2 G) - 1 (isotropic)."""
        return self.youngs_modulus_pa / (2.0 * self.shear_modulus_pa) - 1.0


MUSIC_WIRE = Material(
    "music wire ASTM A228", density_kg_m3=7850.0, youngs_modulus_pa=200.0e9,
    shear_modulus_pa=81.7e9,
    source="Shigley's Mechanical Engineering Design, 10th ed., Table 10-5 (music wire A228, "
           "d 0.8-1.6 mm: E 200.0 GPa, G 81.7 GPa); density of carbon steel 7.85 g/cm^3 "
           "(ibid., Table A-5)")
ONYX = Material(
    "Markforged Onyx (chopped-carbon nylon)", density_kg_m3=1200.0, youngs_modulus_pa=2.4e9,
    shear_modulus_pa=0.86e9,
    source="Markforged, Material Datasheet: Composites (Onyx: density 1.2 g/cm^3, tensile "
           "modulus 2.4 GPa); G from E with nu = 0.4 (nylon, assumed). The paper's lid "
           "material (Table 1: Onyx and carbon fiber); solid parts assumed (100 % infill)")
DRAGONSKIN_FX_PRO = Material(
    "Smooth-On Dragon Skin FX-Pro", density_kg_m3=1070.0, youngs_modulus_pa=6.75e3,
    shear_modulus_pa=2.25e3,
    source="Smooth-On, Dragon Skin FX-Pro technical bulletin (specific gravity 1.07); moduli "
           "from the paper's Ogden fit (Table 1: mu0 = 1/2 sum mu_n alpha_n = 2.25 kPa, "
           "G = mu0, E = 3 mu0). The paper's rubber; only its density is used here (the "
           "muscle's mass), its mechanics are the force table's")
NITI = Material(
    "superelastic NiTi wire", density_kg_m3=6450.0, youngs_modulus_pa=60e9,
    shear_modulus_pa=23e9,
    source="Special Metals Corp., Shape Memory Alloys, SMC-017 (density 6.45 g/cm^3); E 60 GPa "
           "as the paper's Table 1; G from E with nu = 0.33 (assumed). The paper's fibers")


# ---- the backbone spring -----------------------------------------------------------------------
@dataclass(frozen=True)
class HelicalSpring:
    """A helical compression spring on the segment's axis, plate to plate: the arm's return
    element (the muscles only pull) and a bending spring. Closed and ground ends (2 inactive
    coils). Its free length is the muscles' relaxed length (no preload at h_max).

    The default (music wire d 1.2 mm, mean coil diameter 8 mm, 7.5 active coils) is sized, not
    bought: its rate (5.5 kN/m) is about what lets three Table 1 muscles at 50 kPa just reach
    their neighbour contact (3 F(eps_c, 50 kPa) = 54 N at eps_c h_max = 10 mm: 5.4 kN/m), so
    the whole pressure range maps onto the usable stroke; its outer diameter (9.2 mm) fits the
    free centre between three touching bulges (2 x 5.4 mm at muscle_offset 40 mm). The wire
    and coil dimensions are a design choice (their effect: benchmarks/bench_faithful_arm.py);
    the material and the formulas are sourced (module docstring)."""

    material: Material = MUSIC_WIRE
    wire_diameter_m: float = quantity(1.2e-3, unit="m", range=(0.0, 0.02), source=_SIZED,
                                      lo_open=True)
    mean_diameter_m: float = quantity(8.0e-3, unit="m", range=(0.0, 0.2), source=_SIZED,
                                      lo_open=True)
    active_coils: float = quantity(7.5, unit="1", range=(1.0, 200.0), source=_SIZED)
    inactive_coils: float = quantity(2.0, unit="1", range=(0.0, 4.0),
                                     source="closed and ground ends (Shigley Table 10-1)")

    def __post_init__(self) -> None:
        check_fields(self)
        index = self.mean_diameter_m / self.wire_diameter_m
        if not 3.0 <= index <= 16.0:
            raise ValueError(f"HelicalSpring: spring index D / d = {index:.3g} must be in "
                             f"[3, 16] (Shigley: 4-12 preferred; outside, the formulas and "
                             f"manufacture fail): mean_diameter_m {self.mean_diameter_m!r}, "
                             f"wire_diameter_m {self.wire_diameter_m!r}")

    @property
    def axial_stiffness_n_per_m(self) -> float:
        """k = G d^4 / (8 D^3 n_a) (N/m)."""
        return (self.material.shear_modulus_pa * self.wire_diameter_m**4
                / (8.0 * self.mean_diameter_m**3 * self.active_coils))

    @property
    def bending_stiffness_nm_per_rad(self) -> float:
        """K_b = E d^4 / (32 n_a D (2 + nu)) (N m/rad, Wahl)."""
        m = self.material
        return (m.youngs_modulus_pa * self.wire_diameter_m**4
                / (32.0 * self.active_coils * self.mean_diameter_m * (2.0 + m.poisson_ratio)))

    @property
    def outer_radius_m(self) -> float:
        return 0.5 * (self.mean_diameter_m + self.wire_diameter_m)

    @property
    def solid_length_m(self) -> float:
        """(n_a + n_inactive) d: the length at which the coils touch (m)."""
        return (self.active_coils + self.inactive_coils) * self.wire_diameter_m

    @property
    def mass_kg(self) -> float:
        """Wire volume x density: pi D (n_a + n_inactive) x pi d^2 / 4 (kg)."""
        length = math.pi * self.mean_diameter_m * (self.active_coils + self.inactive_coils)
        return self.material.density_kg_m3 * length * math.pi * self.wire_diameter_m**2 / 4.0

    def buckling_deflection_m(self, free_length_m: float, alpha: float = 0.5) -> float:
        """Compression (m) at which the spring buckles between parallel plates (Shigley eq.
        10-10), inf when absolutely stable."""
        m = self.material
        e, g = m.youngs_modulus_pa, m.shear_modulus_pa
        c1 = e / (2.0 * (e - g))
        c2 = 2.0 * math.pi**2 * (e - g) / (2.0 * g + e)
        lam = alpha * free_length_m / self.mean_diameter_m
        if c2 / lam**2 >= 1.0:
            return math.inf
        return free_length_m * c1 * (1.0 - math.sqrt(1.0 - c2 / lam**2))


CENTRAL_SPRING = HelicalSpring()
"""The v2 arm's backbone: one :class:`HelicalSpring` per segment on its axis."""


# ---- plates and muscles ------------------------------------------------------------------------
def plate_mass_kg(material: Material, radius_m: float, thickness_m: float) -> float:
    """A solid disc's mass: density x pi R^2 t (kg)."""
    return material.density_kg_m3 * math.pi * radius_m**2 * thickness_m


def muscle_mass_kg(design: MuscleDesign, rubber: Material = DRAGONSKIN_FX_PRO,
                   fiber: Material = NITI) -> float:
    """A muscle's own mass without its lids (kg): the relaxed rubber hyperboloid (area x t x
    density, area = 2 pi int rho(z) sqrt(1 + rho'(z)^2) dz) and its fibers (n_f x relaxed fiber
    length x pi d^2 / 4 x density)."""
    s = np.linspace(0.0, 1.0, 401)
    rho = relaxed_radius_mm(design, s)
    z = s * design.h_max_mm
    slope = np.gradient(rho, z)
    area_mm2 = float(np.trapezoid(2.0 * math.pi * rho * np.sqrt(1.0 + slope**2), z))
    rubber_kg = rubber.density_kg_m3 * area_mm2 * design.t_mm * 1e-9
    fib_mm3 = design.n_fibers * design.fiber_length_mm * math.pi * design.fiber_diameter_mm**2 / 4
    return rubber_kg + fiber.density_kg_m3 * fib_mm3 * 1e-9


def contact_radius_m(muscle_offset_m: float) -> float:
    """Bulge radius (m) at which two neighbouring muscles of a segment touch: sqrt(3)/2 x offset."""
    return 0.5 * SQRT3 * muscle_offset_m


def contact_eps(table, muscle_offset_m: float, p_kpa: float | None = None) -> float:
    """The contraction at which a muscle's bulge (the table's r_max) reaches
    :func:`contact_radius_m` at pressure ``p_kpa`` (default: the table's largest, where bulges
    are largest; so the smallest contact contraction), by bisection on the table; inf if the
    bulge never reaches it (up to eps_max)."""
    p = float(table.p_kpa_max if p_kpa is None else p_kpa)
    rc_mm = 1e3 * contact_radius_m(muscle_offset_m)
    em = float(table.eps_max(p))

    def r_mm(e: float) -> float:
        return float(table.lookup(e, p)[2])

    if r_mm(em) < rc_mm:
        return math.inf
    if r_mm(0.0) >= rc_mm:
        return 0.0
    lo, hi = 0.0, em
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if r_mm(mid) < rc_mm:
            lo = mid
        else:
            hi = mid
    return lo


# ---- the pneumatic line --------------------------------------------------------------------
ARM_V2_LINE = PneumaticLine(valve="ckd-m3ga1-2pos", tube_bore_m=2.5e-3, tube_length_m=1.0,
                            supply_kpa=50.0)
"""Each v2 arm muscle's line (:class:`hpam_robot.actuation.valves.PneumaticLine`): the CKD
M3GA1 2-position valve (C 0.99 dm^3/(s bar), b 0.20, its catalogue in
:data:`hpam_robot.actuation.valves.VALVES`), 1 m of 2.5 mm bore tube (SMC TU0425, 4 mm OD x
2.5 mm ID, SMC TU series catalogue: twelve of them run along the arm; 4.9 cm^3 added to each
chamber; the length, valve manifold to the arm, is assumed), a 50 kPa supply (the paper's
working pressure)."""


def v2_gas(line: PneumaticLine = ARM_V2_LINE) -> GasConfig:
    """The v2 arm's gas model: ``line.gas_config()`` (regulator command through the valve's
    supply-path C and b, the tube's volume in the chamber; isothermal, 20 C, 101.325 kPa)."""
    return line.gas_config()


__all__ = [
    "ARM_V2_LINE",
    "CENTRAL_SPRING",
    "DRAGONSKIN_FX_PRO",
    "MUSIC_WIRE",
    "NITI",
    "ONYX",
    "HelicalSpring",
    "Material",
    "contact_eps",
    "contact_radius_m",
    "muscle_mass_kg",
    "plate_mass_kg",
    "v2_gas",
]
