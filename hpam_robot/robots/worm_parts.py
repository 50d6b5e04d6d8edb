"""The v2 worm's parts, each from its material and size (issue 21): what ``hpam/Worm-v2``'s
config is derived from.

- Lids: solid Onyx discs of the muscle's end radius and ``lid_thickness_m`` (density x volume;
  the paper's lid material, :data:`~.arm_parts.ONYX`).
- Muscles: the rubber hyperboloid and its fibers (:func:`~.arm_parts.muscle_mass_kg`), plus the
  return spring inside it.
- Return spring: a music-wire helical compression spring inside each muscle, lid to lid, free
  length h_max (no preload), :data:`WORM_SPRING` (:class:`~.arm_parts.HelicalSpring`: rate
  G d^4 / (8 D^3 n_a), Shigley). The muscles only pull and the vented membrane's own restoring
  force is tiny (the rubber tube's axial stiffness, ~19 N/m for Table 1,
  ``hpam_core.model.vented``), so without a spring a contracted segment does not re-extend. The
  spring's dimensions are a design choice (stated here, their effect measured in
  ``benchmarks/bench_faithful.py``); its material and formula are sourced. OD 22 mm inside the
  50 mm chamber; solid at 16 mm (68 % contraction, beyond the stroke).
- Supply tubes: one SMC TU0604 polyurethane tube (6 mm OD, 4 mm ID) per muscle from the valve
  manifold, dragged along the pipe floor behind the worm (:class:`TubeBundle`): drag per metre
  travelled = friction x weight per metre. The friction coefficient is assumed.
- Pneumatics: each muscle through the CKD M3GA1 valve (catalogue C and b,
  :data:`hpam_robot.actuation.valves.VALVES`) and 1 m of the same tube (its 12.6 cm^3 added to
  the chamber), at the paper's 50 kPa.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hpam_core import MuscleDesign

from .._validate import check_int
from ..actuation.valves import PneumaticLine
from ..params import check_fields, quantity
from .arm_parts import ONYX, HelicalSpring, Material, muscle_mass_kg, plate_mass_kg

__all__ = ["POLYURETHANE", "V2_LAG_NUMERICS", "V2_LINE", "V2_NUMERICS", "WORM_SPRING",
           "TubeBundle", "worm_v2_changes"]

V2_NUMERICS = {"timestep_s": 1e-3, "limit_timeconst_s": 2e-3, "n_pads": 2,
               "wall_contact": "planes", "pad_modulus_pa": 2.45e6, "cone": "pyramidal",
               "guard_model": "calibrated", "implicit_stiffness": 1.0,
               "integrator": "discrete"}
"""The v2 worm's timestep and contact settings (issue 22, chosen on
``benchmarks/bench_frontier_worm.py``): 2 pads per muscle on explicit pad-plane pairs (the
cheaper step), a pad contact with the static stiffness of a 50 Shore A rubber layer (E 2.45 MPa
by Gent's relation; k_n = E pi rho^2 / t) at a constraint time constant of 2e-3 s that no longer
follows dt (the guard refuses dt > tc / 2), and the calibrated stability guard. The timestep:
1e-3 s with the muscles' stiffness integrated implicitly (``implicit_stiffness`` 1: backward
Euler of the curve's slope and the trapped gas's spring, ``hpam_muscle.c``) under MuJoCo's
discrete integrator (its constraint solve sees that implicit damping; under implicitfast a muscle
held by its fiber stop or waist equality chatters at 1e-3 s and the gait fails): within 1 % of
the converged reference for the hand-made and two CEM-tuned gaits, 2.9 x less CPU per simulated
second than the previous 2.5e-4 s (explicit Euler, the trapped gas's spring, 2.1e5 N/m on the
chain's 2.6 g mode, bounds it near 2.2e-4 s). The constraint time constant went from 1e-3 s to
2e-3 s (the smallest MuJoCo keeps at 1e-3 s): it moves the converged speeds by +5 % (a
numerical contact regularisation with a measured effect). :data:`V2_LAG_NUMERICS`: the
first-order valve's (no implicit stiffness)."""

V2_LAG_NUMERICS = {"timestep_s": 2.5e-4, "limit_timeconst_s": 1e-3, "integrator": ""}
"""Worm-v2 with the first-order valve instead of the gas model (``pneumatics="lag"``): the
implicit stiffness needs the gas model; explicit Euler is within 0.3 % at 2.5e-4 s and 1 % at
5e-4 s, which the calibrated guard refuses (its valve-limited estimate of the curve's stiffness
cannot tell the 50 ms lag there from the 5 ms lag's 8 % at 2.5e-4 s); at 1e-3 s the curve's
slope, 5.7e4 N/m on 2.6 g, makes the wave 200 % off"""

POLYURETHANE = Material(
    "polyurethane tube (TPU)", density_kg_m3=1120.0, youngs_modulus_pa=30e6,
    shear_modulus_pa=10e6,
    source="BASF Elastollan 1185A data sheet: density 1.12 g/cm^3 (moduli unused here)")

WORM_SPRING = HelicalSpring(wire_diameter_m=2.0e-3, mean_diameter_m=20.0e-3, active_coils=6.0)
"""The v2 worm's return spring (one per muscle): music wire d 2.0 mm, mean coil diameter 20 mm,
6 active coils (+ 2 closed ends): 3.4 kN/m, 12.4 g."""

V2_LINE = PneumaticLine(valve="ckd-m3ga1-2pos", tube_bore_m=0.004, tube_length_m=1.0,
                        supply_kpa=50.0)
"""Each v2 muscle's line: CKD M3GA1 (C 0.99 dm^3/(s bar), b 0.20), 1 m of 4 mm bore tube,
50 kPa supply."""


@dataclass(frozen=True)
class TubeBundle:
    """The supply tubes a worm drags: ``n_tubes`` tubes (OD, ID) of ``material``; drag per metre
    of tube paid out = friction x weight per metre (the air inside neglected)."""

    n_tubes: int = 6
    outer_diameter_m: float = quantity(0.006, unit="m", range=(0.0, 0.05), lo_open=True,
                                       source="SMC TU0604 polyurethane tube, 6 mm OD")
    inner_diameter_m: float = quantity(0.004, unit="m", range=(0.0, 0.05), lo_open=True,
                                       source="SMC TU0604 polyurethane tube, 4 mm ID")
    friction: float = quantity(0.5, unit="1", range=(0.0, 3.0),
                               source="assumed: polyurethane on a dry pipe")
    material: Material = POLYURETHANE

    def __post_init__(self) -> None:
        check_int("n_tubes", self.n_tubes, 0, 64)
        check_fields(self)
        if self.inner_diameter_m >= self.outer_diameter_m:
            raise ValueError(f"inner_diameter_m must be < outer_diameter_m = "
                             f"{self.outer_diameter_m} m, got {self.inner_diameter_m}")

    @property
    def mass_per_m_kg(self) -> float:
        a = math.pi / 4 * (self.outer_diameter_m ** 2 - self.inner_diameter_m ** 2)
        return self.n_tubes * a * self.material.density_kg_m3

    def drag_n_per_m(self, g_m_s2: float = 9.81) -> float:
        return self.friction * self.mass_per_m_kg * g_m_s2


def worm_v2_changes(design: MuscleDesign, n_muscles: int = 6, lid_thickness_m: float = 0.004,
                    spring: HelicalSpring | None = WORM_SPRING,
                    tubes: TubeBundle | None = None, line: PneumaticLine | None = V2_LINE,
                    lid_material: Material = ONYX) -> tuple[dict, dict]:
    """The WormConfig changes of the v2 worm and the source of each derived field:
    (changes, sources). ``spring=None``: no return spring; ``tubes=None``: the default bundle
    (one tube per muscle); ``line=None``: the first-order valve."""
    r_m = design.r_mm * 1e-3
    tubes = TubeBundle(n_tubes=n_muscles) if tubes is None else tubes
    m_lid = plate_mass_kg(lid_material, r_m, lid_thickness_m)
    m_muscle = muscle_mass_kg(design) + (spring.mass_kg if spring is not None else 0.0)
    k = spring.axial_stiffness_n_per_m if spring is not None else 0.0
    changes = {
        "n_muscles": n_muscles, "lid_thickness_m": lid_thickness_m,
        "lid_mass_kg": m_lid, "muscle_mass_kg": m_muscle,
        "spring_stiffness_n_per_m": k, "spring_preload_n": 0.0,
        "tether_drag_n_per_m": tubes.drag_n_per_m(),
        "muscle_table": "confined+elastic", "line": line, "gas": None,
        "pipe_ahead_m": 2.0, "floor_friction": 0.6,
        **V2_NUMERICS, **({} if line is not None else V2_LAG_NUMERICS),
    }
    sources = {
        "lid_mass_kg": f"derived: {lid_material.name} disc r x {lid_thickness_m * 1e3:g} mm "
                       f"(density x volume; {lid_material.source})",
        "muscle_mass_kg": "derived: rubber hyperboloid + fibers (arm_parts.muscle_mass_kg) + "
                          "the return spring's wire",
        "spring_stiffness_n_per_m": (
            f"derived: music-wire spring d {spring.wire_diameter_m * 1e3:g} mm, D "
            f"{spring.mean_diameter_m * 1e3:g} mm, {spring.active_coils:g} active coils, "
            f"k = G d^4/(8 D^3 n_a) (Shigley; G {spring.material.shear_modulus_pa / 1e9:g} GPa)"
            if spring is not None else "no spring"),
        "spring_preload_n": "derived: free length = h_max (no preload)",
        "implicit_stiffness": "numerical: backward Euler of the muscles' stiffness, chosen on "
                              "benchmarks/bench_frontier_worm.py (issue 22)",
        "tether_drag_n_per_m": f"derived: {tubes.n_tubes} x SMC TU0604 tubes "
                               f"({tubes.mass_per_m_kg * 1e3:.1f} g/m) x friction "
                               f"{tubes.friction:g} (assumed)",
    }
    return changes, sources
