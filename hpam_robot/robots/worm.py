"""A peristaltic worm: n h-PAMs in series between rigid lids, crawling inside a straight pipe.

Model (built with :class:`mujoco.MjSpec`, SI units; lengths converted once by :mod:`.units`)
--------------------------------------------------------------------------------------------
- The pipe axis is world x; the head is the +x end. Lids ``lid0`` (tail) .. ``lid{n}`` (head) are
  cylinders of the muscle's end radius r. ``lid0`` slides on world x; ``lid{k+1}`` is a child of
  ``lid{k}`` on a slide joint along x whose coordinate is the extension of muscle k beyond h_max
  (muscle k, counted from the tail, spans lid k -> lid k+1). All internal elements therefore act
  between neighbours and conserve the worm's axial momentum.
- Muscle k is the spatial tendon ``muscle{k}`` between sites on the facing lid faces, driven by the
  actuator ``muscle{k}``: in-engine (the ``hpam.muscle`` plugin; ctrl = commanded pressure in
  kPa, activation = chamber pressure), or in the bare spec a motor whose ctrl (the tendon force)
  a :class:`MuscleBank` writes. Its length
  is limited to [0, h_max]: braided fibers are inextensible (``solreflimit`` stiff, see
  ``limit_timeconst_s``).
- Return spring: muscles only pull, so each segment is re-extended by a passive internal spring
  (stiffness ``spring_stiffness_n_per_m``, force ``spring_preload_n`` at h_max, pushing the lids
  apart) and damped by ``muscle_damping_ns_per_m``: joint stiffness and damping on the lid slide
  (joint damping is integrated implicitly by MuJoCo's Euler integrator; no tendon damping, which
  breaks momentum conservation with the implicit integrators).
- Anchoring follows the table's bulge. Each muscle has a ``waist{k}`` body held at the muscle's
  midpoint (a joint equality) that carries ``n_pads`` small spherical pads on radial slide joints.
  A position servo (actuator ``pad{k}_{j}``, stiffness ``pad_servo_n_per_m``) drives every pad's
  outer surface to the muscle's bulge radius r_max(eps, p) from the table. While r_max < R_pipe the
  pads hover clear of the wall. Once the bulge reaches the wall, the servo target is set past the
  wall by N_pad / kp, so the pad presses the wall with N_pad, the wall force of the inflated
  membrane: pressure times contact area,

      N = p * A,   A = 2 pi R_pipe * w,   w = h * sqrt((r_max - R_pipe) / (r_max - r)),

  where h = h_max (1 - eps) and w is the width of the band of the free (unconfined) bulge that
  lies beyond the wall, for a meridian approximated by a parabola through the lid edges (r at the
  ends, r_max at the equator): w = 0 when the bulge just touches, w -> h when the wall is at the
  lid radius. Friction (coefficient ``friction``) on the pads then holds the muscle. The pads never
  change size, so no geom_rbound/aabb update is needed. With a free muscle's table the
  confinement's effect on the muscle's own force is not modelled; a table built in the pipe
  (``ForceTable.build(design, options={"pipe_radius_mm": R})``, passed as ``table``) carries it:
  the stroke shrinks and the pads press with the solution's wall force (:func:`pad_target_curve`).
- The pipe is a ring of ``n_wall_sides`` flat boxes per ``pipe_segment_m`` of length (MuJoCo
  collides a concave mesh as its convex hull), aligned so every pad faces the middle of a face.
  Only pads collide, and only with the wall. With ``wall_contact="planes"`` (Worm-v2) the boxes
  are drawn only and each pad is an explicit contact pair with the (invisible) plane of the face
  it faces: the same contact while it stays on its face, which its radial slide guarantees, at a
  fraction of the collision cost (no broad phase, one sphere-plane test per pad).
- Weight on the pipe floor (``floor_friction`` > 0; default 0.6, as the Worm-v0 env; 0: the worm
  floats): the lids only slide along x, so gravity loads no contact, and a worm whose pads are clear of the
  wall would glide without resistance. With ``floor_friction`` = mu_f, each lid k gets a Coulomb
  friction mu_f * m_k * |g| against its world-frame axial motion (m_k: the lid's mass plus half
  of each adjoining muscle's), as the fixed tendon ``floor{k}`` = sum_{j <= k} q_j (lid k's world
  x) with that ``frictionloss``. The default 0.6 is an assumed value of the order of rubber or
  plastic lids on a dry pipe (not measured).
- Tether (optional, ``tether_drag_n_per_m`` > 0; default 0): a supply tube paid out behind the
  tail and dragged along the pipe floor pulls the tail lid back with a force that grows with the
  distance travelled, F = tether_drag_n_per_m * max(x_tail - x_start, 0) (the tether's friction
  mu_t times its weight per metre, e.g. 0.5 x 0.2 N/m for 20 g/m of tube). Modelled as a
  one-sided spring (the fixed tendon ``tether`` = lid 0's x with a deadband below 0): it is in
  the engine and costs nothing, but keeps its tension when the worm stops (a dragged tether's
  friction would relax to its static value) and never pushes.

Units: SI (m, kg, s, N); muscle designs in mm (hpam_core); pressures in kPa.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from .. import units
from .._validate import check_range as _check
from ..actuation.bank import AuxOutput, CurveResolution, ForceLookup, MuscleCurves
from ..actuation.stability import (
    CALIBRATED_SAFETY,
    CALIBRATED_SAFETY_DISCRETE,
    CALIBRATED_SAFETY_IMPLICIT,
    Element,
    constraint_element,
    fastest_mode_rad_s,
    muscle_element,
    rate_element,
    spring_limit_s,
)
from ..params import quantity
from ._spec import SOLIMP, new_spec, write_spec
from .base import MuscleRobot, RobotConfig

DEFAULT_TIMESTEP_S = 1e-4
"""Chosen from the timestep study in benchmarks/bench_worm.py: runs converge (advance within
0.3 % of dt = 2.5e-5 s at a fixed constraint time constant), random and bang-bang commands stay
stable up to 5e-4 s with the default valve. The stability guard (:meth:`Worm.stability_elements`,
benchmarks/bench_stability.py) accepts it for the default valve (up to 2.2e-4 s) and the gas
model, and refuses it for an ideal valve (the steepest muscle stiffness, |dF/dL| ~ 7e5 N/m at
eps_floor and 50 kPa, felt at once: 7 % off the converged speed at 1e-4 s; the guard asks for
<= 2.4e-5 s)."""
DEFAULT_LIMIT_TIMECONST_S = 2e-4
"""solref time constant of fiber limits, contacts and equalities (= 2 x DEFAULT_TIMESTEP_S)."""

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"

MUSCLE_TABLES = ("free", "confined", "elastic", "confined+elastic")
"""The muscle models a worm's force table can carry (``WormConfig.muscle_table``)."""
FLOOR_TIMECONST_S = 0.02
"""solref time constant of the floor friction (the floor tendons' frictionloss): MuJoCo's default
solreffriction, which the scene keeps."""
WALL_CONTACTS = ("boxes", "planes")
"""``WormConfig.wall_contact``: how pads meet the wall (see :class:`WormConfig`)."""
CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
"""``WormConfig.cone``: MuJoCo's friction cone."""
GUARD_MODELS = ("v0", "calibrated")
"""``WormConfig.guard_model``: the stability guard's elements (see :class:`WormConfig`)."""


@dataclass(frozen=True)
class WormConfig(RobotConfig):
    """Parameters of the worm and its pipe (SI units; the muscle design in mm).

    design                  the muscle: a hpam_core.MuscleDesign (default preset "table1-a60")
                            or a force lookup with its geometry (see :mod:`.base`)
    n_muscles               muscles in series, in [1, 32]
    pipe_radius_m           inner radius of the pipe, in (r, r + 0.5 h_max]
    friction                pad-wall Coulomb friction coefficient, in [0, 3]
    lid_mass_kg             mass of each lid, in (0, 10]
    muscle_mass_kg          mass of each muscle (half in its waist body, half in its pads), (0, 10]
    lid_thickness_m         axial thickness of a lid, in (0, 0.1]
    spring_stiffness_n_per_m  return spring of a segment, in [0, 1e6]
    spring_preload_n        return-spring force at L = h_max (pushes the lids apart), in [0, 1e4]
    muscle_damping_ns_per_m internal damping of a segment, in [0, 1e4]
    n_pads                  wall pads per muscle, in [1, 12]
    pad_radius_m            radius of a pad sphere, in (0, 0.5 r]
    pad_servo_n_per_m       stiffness of the pad position servo, in (0, 1e6]
    pad_damping_ns_per_m    damping of a pad's radial slide, in [0, 1e4]
    n_wall_sides            flat faces of the pipe's cross-section, a multiple of n_pads, [3, 64]
    pipe_segment_m          axial length of one ring of wall boxes, in (0, 10]
    pipe_behind_m, pipe_ahead_m  pipe length behind the tail and ahead of the head, in [0, 100]
    wall_thickness_m        thickness of the wall boxes, in (0, 0.1]
    timestep_s              physics timestep, in (0, 0.01]
    limit_timeconst_s       solref time constant of tendon limits, contacts and equalities; 0 means
                            max(DEFAULT_LIMIT_TIMECONST_S, 2 * timestep) (2 timestep is the
                            stiffest MuJoCo allows; a fixed value keeps the constraints, and so
                            the model, the same when only the timestep changes); else in
                            [2 timestep, 1]
    gravity                 (3,) m/s^2
    floor_friction          Coulomb coefficient of the worm's weight on the pipe floor, in [0, 3]
                            (0: no floor contact, the worm floats; see the module docstring)
    tether_drag_n_per_m     pull of a dragged tether per metre travelled, in [0, 1e3] N/m (0: no
                            tether; see the module docstring)
    muscle_table            the muscle model of the force table, one of :data:`MUSCLE_TABLES`:
                            "free" (inextensible fibers, no pipe: the shipped table),
                            "confined" (solved in this pipe), "elastic" (elastic fibers),
                            "confined+elastic" (:meth:`table_options`)
    valve_tau_s, gas, curve_resolution   the actuators (:class:`~.base.RobotConfig`)
    wall_contact            how the pads meet the wall: "boxes" (v0/v1: every pad against the
                            ring of wall boxes through MuJoCo's broad phase) or "planes" (each pad
                            paired explicitly with the plane of the face it faces, the boxes kept
                            for drawing only: one sphere-plane test per pad, no broad phase; the
                            same geometry while a pad stays on its face, which its radial slide
                            guarantees). See :data:`WALL_CONTACTS`.
    pad_modulus_pa          Young's modulus of the pads' rubber, in [0, 1e9] Pa; 0 (v0/v1): the
                            contacts are nearly hard (``SOLIMP``), their stiffness set by the
                            constraint time constant. > 0: a pad's static normal stiffness is
                            that of a rubber layer ``pad_thickness_m`` thick under the pad's
                            cross-section, k_n = E pi rho^2 / t (:func:`pad_contact_stiffness`),
                            realised with the constraint time constant ``solref_timeconst_s``
                            as MuJoCo's impedance (:func:`pad_solimp`)
    pad_thickness_m         thickness of the pads' rubber layer, in (0, 0.05] m (default 1 mm:
                            the membrane of the paper's prototype)
    cone                    MuJoCo's friction cone: "pyramidal" (v0/v1) or "elliptic" (the Coulomb
                            cone itself; one constraint row per contact instead of 4 facets)
    guard_model             the stability guard's elements (:meth:`Worm.stability_elements`): "v0"
                            (v0/v1: the muscle curve near eps -> 0 on m_lid / 4, springs, safety
                            SAFETY) or "calibrated" (modal masses of the chain, the curve's slope
                            at the working point as well as near eps -> 0, the constraints' time
                            constant, each with its margin calibrated on the frontier's error;
                            :mod:`hpam_robot.actuation.stability`)

    Every physical quantity carries its unit, range and source (:mod:`hpam_robot.params`,
    ``params.describe(config)``).
    """

    n_muscles: int = quantity(6, unit="1", range=(1, 32), integer=True,
                              source="design choice (the paper's worm has 6)")
    pipe_radius_m: float = quantity(0.030, unit="m", range=(0.0, 1.0), lo_open=True,
                                    source="task: the pipe (checked in (r, r + h_max / 2])")
    friction: float = quantity(0.6, unit="1", range=(0.0, 3.0),
                               source="assumed: rubber on a dry pipe, order of magnitude")
    lid_mass_kg: float = quantity(0.010, unit="kg", range=(0.0, 10.0), lo_open=True,
                                  source="assumed")
    muscle_mass_kg: float = quantity(0.010, unit="kg", range=(0.0, 10.0), lo_open=True,
                                     source="assumed")
    lid_thickness_m: float = quantity(0.004, unit="m", range=(0.0, 0.1), lo_open=True,
                                      source="assumed")
    spring_stiffness_n_per_m: float = quantity(5000.0, unit="N/m", range=(0.0, 1e6),
                                               source="assumed (not in the paper)")
    spring_preload_n: float = quantity(5.0, unit="N", range=(0.0, 1e4),
                                       source="assumed (not in the paper)")
    muscle_damping_ns_per_m: float = quantity(5.0, unit="N s/m", range=(0.0, 1e4),
                                              source="assumed")
    n_pads: int = quantity(4, unit="1", range=(1, 12), integer=True,
                           source="numerical: contact discretisation")
    pad_radius_m: float = quantity(0.004, unit="m", range=(0.0, 1.0), lo_open=True,
                                   source="numerical: contact geometry (checked in (0, 0.5 r])")
    pad_servo_n_per_m: float = quantity(300.0, unit="N/m", range=(0.0, 1e6), lo_open=True,
                                        source="numerical: pad servo (the wall force is set "
                                               "through its target)")
    pad_damping_ns_per_m: float = quantity(1.5, unit="N s/m", range=(0.0, 1e4),
                                           source="numerical")
    n_wall_sides: int = quantity(12, unit="1", range=(3, 64), integer=True,
                                 source="numerical: wall discretisation")
    pipe_segment_m: float = quantity(2.0, unit="m", range=(0.0, 10.0), lo_open=True,
                                     source="numerical")
    pipe_behind_m: float = quantity(0.3, unit="m", range=(0.0, 100.0), source="task")
    pipe_ahead_m: float = quantity(0.6, unit="m", range=(0.0, 100.0), source="task")
    wall_thickness_m: float = quantity(0.003, unit="m", range=(0.0, 0.1), lo_open=True,
                                       source="numerical (rigid wall)")
    timestep_s: float = quantity(DEFAULT_TIMESTEP_S, unit="s", range=(0.0, 0.01), lo_open=True,
                                 source="numerical (benchmarks/bench_worm.py)")
    floor_friction: float = quantity(0.6, unit="1", range=(0.0, 3.0),
                                     source="assumed: lids on a dry pipe, order of magnitude")
    tether_drag_n_per_m: float = quantity(0.0, unit="N/m", range=(0.0, 1e3),
                                          source="assumed (0: no tether)")
    muscle_table: str = "free"
    wall_contact: str = "boxes"
    pad_modulus_pa: float = quantity(0.0, unit="Pa", range=(0.0, 1e9),
                                     source="0: nearly hard contact (v0/v1); v2: Gent's Shore A "
                                            "relation for a 50A rubber, 2.45 MPa")
    pad_thickness_m: float = quantity(0.001, unit="m", range=(0.0, 0.05), lo_open=True,
                                      source="the membrane of the paper's prototype (t = 1 mm)")
    cone: str = "pyramidal"
    guard_model: str = "v0"

    def __post_init__(self) -> None:
        super().__post_init__()  # every quantity in its range (params.check_fields)
        if self.wall_contact not in WALL_CONTACTS:
            raise ValueError(f"wall_contact must be one of {WALL_CONTACTS}, got "
                             f"{self.wall_contact!r}")
        if self.cone not in CONES:
            raise ValueError(f"cone must be one of {tuple(CONES)}, got {self.cone!r}")
        if self.guard_model not in GUARD_MODELS:
            raise ValueError(f"guard_model must be one of {GUARD_MODELS}, got "
                             f"{self.guard_model!r}")
        if self.pad_modulus_pa > 0 and self.wall_contact != "planes":
            raise ValueError("pad_modulus_pa > 0 needs wall_contact='planes' (each pad's contact "
                             f"gets its own impedance), got wall_contact={self.wall_contact!r}")
        r, h = self.r_m, self.h_max_m
        _check("pipe_radius_m", self.pipe_radius_m, r, r + 0.5 * h, lo_open=True)
        _check("pad_radius_m", self.pad_radius_m, 0.0, 0.5 * r, lo_open=True)
        if self.n_wall_sides % self.n_pads:
            raise ValueError(
                f"n_wall_sides must be a multiple of n_pads = {self.n_pads}, got "
                f"{self.n_wall_sides}"
            )
        if self.muscle_table not in MUSCLE_TABLES:
            raise ValueError(f"muscle_table must be one of {MUSCLE_TABLES}, got "
                             f"{self.muscle_table!r}")
        if self.muscle_table != "free" and self.muscle_design is not self.design:
            raise ValueError("muscle_table applies to a MuscleDesign only; a force lookup given "
                             "as design is used as it is")

    def table_options(self) -> dict:
        """The force table's model options (``get_table(design, options=...)``) from
        ``muscle_table``: the pipe radius (mm) when confined, elastic fibers when elastic."""
        out: dict = {}
        if "confined" in self.muscle_table:
            out["pipe_radius_mm"] = units.m_to_mm(self.pipe_radius_m)
        if "elastic" in self.muscle_table:
            out["fiber_compliance"] = True
        return out

    # ---- derived (SI) ------------------------------------------------------------------------
    @property
    def pitch_m(self) -> float:
        """Relaxed distance between neighbouring lid centres (m)."""
        return self.h_max_m + self.lid_thickness_m

    @property
    def body_length_m(self) -> float:
        """Relaxed length of the worm, tail face to head face (m)."""
        return self.n_muscles * self.pitch_m + self.lid_thickness_m

    @property
    def pipe_x_range_m(self) -> tuple[float, float]:
        """World x of the pipe's two ends (m); the tail lid starts at x = 0."""
        return (-self.pipe_behind_m, self.body_length_m + self.pipe_ahead_m)

    @property
    def solref_timeconst_s(self) -> float:
        return self.limit_timeconst_s or max(DEFAULT_LIMIT_TIMECONST_S, 2.0 * self.timestep_s)


_WALL_BIT = 2  # pads: contype = _WALL_BIT, walls: conaffinity = _WALL_BIT; nothing else collides


def pad_angles(n_pads: int) -> NDArray:
    """Angular positions (rad) of a muscle's pads about the pipe axis."""
    return 2.0 * np.pi * np.arange(n_pads) / n_pads


def wall_force_n(config: WormConfig, eps, p_kpa, r_max_m) -> NDArray:
    """Total wall normal force (N) of one muscle: p * A with the contact-band model of the module
    docstring; 0 while the bulge r_max_m (m) is inside the pipe. Broadcasts."""
    R, r = config.pipe_radius_m, config.r_m
    rm = np.asarray(r_max_m, dtype=float)
    over = np.maximum(rm - R, 0.0)
    frac = np.sqrt(over / np.maximum(rm - r, 1e-12))
    h = config.h_max_m * (1.0 - np.asarray(eps, dtype=float))
    area = 2.0 * np.pi * R * h * np.minimum(frac, 1.0)
    return units.kpa_to_pa(p_kpa) * area


def confined_lookup(table, config: WormConfig):
    """``table`` if it was built in this worm's pipe (a hpam_core ForceTable with wall force
    nodes, options pipe_radius_mm = pipe_radius_m in mm), else None (a free muscle's table).
    ValueError for a table built in another pipe."""
    if getattr(table, "wall_force_nodes", None) is None:
        return None
    R_mm = units.m_to_mm(config.pipe_radius_m)
    if abs(table.pipe_radius_mm - R_mm) > 1e-9 * R_mm:
        raise ValueError(f"the table was built in a pipe of radius {table.pipe_radius_mm} mm, "
                         f"the worm's pipe_radius_m is {config.pipe_radius_m} m")
    return table


def pad_target_curve(config: WormConfig, table=None):
    """The FieldFn of the pad servo target (joint position, m) from (eps, p, F, r_max).

    With a table built in this pipe (:func:`confined_lookup`), the pads press the wall with the
    confined equilibrium's own wall force (``table.wall_force_n``; its bulge never passes the
    wall) instead of the contact-band model of :func:`wall_force_n`."""
    R, r, kp, npad = config.pipe_radius_m, config.r_m, config.pad_servo_n_per_m, config.n_pads
    confined = confined_lookup(table, config)

    def fn(eps, p_kpa, force_n, r_max_m):
        if confined is not None:
            N = confined.wall_force_n(eps, p_kpa)
            return np.where(N > 0.0, (R - r) + N / (npad * kp), r_max_m - r)
        N = wall_force_n(config, eps, p_kpa, r_max_m)
        return np.where(r_max_m <= R, r_max_m - r, (R - r) + N / (npad * kp))

    return fn


def pad_mass_kg(config: WormConfig) -> float:
    """Mass of one pad (kg): half the muscle's mass shared by its pads."""
    return 0.5 * config.muscle_mass_kg / config.n_pads


def pad_contact_stiffness(config: WormConfig) -> float:
    """Static normal stiffness (N/m) of a pad on the wall: a rubber layer of modulus
    ``pad_modulus_pa`` and thickness ``pad_thickness_m`` under the pad's cross-section,
    k_n = E pi rho^2 / t (a thin layer in uniaxial compression; free to bulge sideways, the lower
    bound of a bonded layer's stiffness). 0 when ``pad_modulus_pa`` is 0 (nearly hard contact)."""
    c = config
    return c.pad_modulus_pa * math.pi * c.pad_radius_m ** 2 / c.pad_thickness_m


def pad_solimp(config: WormConfig, invweight: float = 0.0) -> list[float]:
    """solimp of a pad-wall contact. With ``pad_modulus_pa`` = 0: ``SOLIMP`` (v0/v1). Else a
    constant impedance d (dmin = dmax = d) that gives the contact the static normal stiffness
    k_n = :func:`pad_contact_stiffness` at the constraint time constant tc
    (``solref_timeconst_s``, damping ratio 1), for a pad body of translational inverse weight
    ``invweight`` (MuJoCo's ``body_invweight0``, 1/kg, which it uses as the contact's diagonal).

    MuJoCo's soft constraint (documentation, "Computation: soft constraints") pulls towards the
    reference acceleration a_ref = -k d r (k = 1 / (d tc)^2 at dmax = d) with the regulariser
    R = w (1 - d) / d, so at rest the normal force is f = k d |r| / R per constraint row:
    k_s = n_f / ((1 - d) tc^2 w), n_f = 1 row for elliptic cones (or condim 1), 2 (condim - 1)
    pyramid facets otherwise. Hence d = 1 - n_f / (k_n tc^2 w). Checked in
    tests/robot/robots/test_worm_contact.py: the penetration of a pressed pad gives k_n within
    a few % (pyramidal: MuJoCo's facet diagonal is ~2 % below w). The contact's response time
    stays tc, slower than the rubber's own sqrt(m / k_n); its effect on the gait is measured in
    ``benchmarks/bench_frontier_worm.py``. ValueError if k_n is too soft for tc."""
    k = pad_contact_stiffness(config)
    if k == 0.0:
        return list(SOLIMP)
    tc = config.solref_timeconst_s
    if config.friction == 0 or config.cone == "elliptic":
        n_f = 1
    else:
        n_f = 4  # condim 3: 4 pyramid facets
    one_minus_d = n_f / (k * tc * tc * invweight) if invweight > 0 else 0.01
    if one_minus_d > 0.5:
        raise ValueError(
            f"pad_modulus_pa = {config.pad_modulus_pa:g} Pa gives a pad stiffness {k:.3g} N/m, "
            f"too soft for the constraint time constant {tc:g} s (needs >= "
            f"{2 * n_f / (tc * tc * invweight):.3g} N/m): raise pad_modulus_pa or lower "
            "limit_timeconst_s")
    d = 1.0 - one_minus_d
    return [d, d, SOLIMP[2], SOLIMP[3], SOLIMP[4]]


def working_stiffness_n_per_m(curves, config: WormConfig) -> float:
    """|dF/dL| (N/m) of the muscle curve at its working point: where a muscle held at the
    largest pressure rests against its return spring, F(eps, p_max) = preload + k_s eps h_max
    (the slope near eps -> 0 is the rest element's). The curve's steepest slope over the stroke
    when the spring never balances it."""
    p, h = curves.p_kpa_max, config.h_max_m
    e_max = float(curves.eps_max(p))
    eps = np.linspace(0.0, e_max, 257)[1:]
    F = curves.force_n(eps, np.full_like(eps, p))
    slope = np.abs(np.gradient(F, eps)) / h
    gap = F - (config.spring_preload_n + config.spring_stiffness_n_per_m * eps * h)
    cross = np.nonzero(gap <= 0.0)[0]
    return float(slope[cross[0]] if cross.size else slope.max())


def worm_curves(table: ForceLookup, config: WormConfig,
                resolution: CurveResolution | None = None) -> MuscleCurves:
    """The resampled curves a worm's bank needs: muscle force, r_max and the pad target."""
    return MuscleCurves(table, resolution=resolution or CurveResolution(),
                        extra={"pad_target_m": pad_target_curve(config, table)},
                        h_max_mm=config.h_max_mm)


def build_spec(config: WormConfig = WormConfig()) -> mujoco.MjSpec:
    """The worm in its pipe as an MjSpec (see the module docstring for the model)."""
    c = config
    n, r, h, t = c.n_muscles, c.r_m, c.h_max_m, c.lid_thickness_m
    tc = c.solref_timeconst_s
    spec = new_spec(f"hpam_worm_{n}", c.timestep_s, c.gravity)
    if c.cone != "pyramidal":
        spec.option.cone = CONES[c.cone]

    world = spec.worldbody
    world.add_light(pos=[0.1, 0, 0.6], dir=[0, 0, -1])
    # --- pipe ---------------------------------------------------------------------------------
    x0, x1 = c.pipe_x_range_m
    n_rings = max(1, math.ceil((x1 - x0) / c.pipe_segment_m))
    seg = (x1 - x0) / n_rings
    R, wt = c.pipe_radius_m, c.wall_thickness_m
    half_w = R * math.tan(math.pi / c.n_wall_sides) + wt
    for j in range(n_rings):
        ring = world.add_body(name=f"pipe{j}", pos=[x0 + (j + 0.5) * seg, 0, 0])
        for s in range(c.n_wall_sides):
            th = 2 * math.pi * s / c.n_wall_sides
            ring.add_geom(
                name=f"wall{j}_{s}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.5 * seg, 0.5 * wt, half_w],
                pos=[0, (R + 0.5 * wt) * math.cos(th), (R + 0.5 * wt) * math.sin(th)],
                quat=[math.cos(th / 2), math.sin(th / 2), 0, 0],
                contype=0,
                conaffinity=_WALL_BIT if c.wall_contact == "boxes" else 0,
                friction=[c.friction, 0.005, 0.0001],
                solref=[tc, 1.0],
                solimp=pad_solimp(c),
                condim=3 if c.friction > 0 else 1,
                rgba=[0.7, 0.7, 0.75, 0.25],
                group=1,
            )
    # --- lids, waists, pads ---------------------------------------------------------------
    zx = [math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0]  # cylinder axis z -> x
    ang = pad_angles(c.n_pads)
    rho = c.pad_radius_m
    m_pad = pad_mass_kg(c)
    pad_imp = pad_solimp(c)
    planes = c.wall_contact == "planes"
    if planes:  # one collision plane per pad direction, normal (local z) pointing inward
        for j, th in enumerate(ang):
            u = (math.cos(th), math.sin(th))
            world.add_geom(name=f"wallplane{j}", type=mujoco.mjtGeom.mjGEOM_PLANE,
                           size=[0, 0, 1], pos=[0, R * u[0], R * u[1]],
                           xyaxes=[1, 0, 0, 0, -u[1], u[0]], contype=0, conaffinity=0,
                           group=3, rgba=[0, 0, 0, 0])
    pad_range = [-0.5 * rho, (R - r) + 0.5 * rho]
    parent = world
    lids = []
    for k in range(n + 1):
        pos = [0, 0, 0] if k == 0 else [c.pitch_m, 0, 0]
        lid = parent.add_body(name=f"lid{k}", pos=pos)
        jn = lid.add_joint(name=f"lid{k}_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
        if k > 0:
            jn.stiffness = [c.spring_stiffness_n_per_m, 0.0, 0.0] if _is_list(jn.stiffness) \
                else c.spring_stiffness_n_per_m
            if c.spring_stiffness_n_per_m > 0:
                jn.springref = c.spring_preload_n / c.spring_stiffness_n_per_m
            jn.damping = [c.muscle_damping_ns_per_m, 0.0, 0.0] if _is_list(jn.damping) \
                else c.muscle_damping_ns_per_m
        lid.add_geom(name=f"lid{k}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r, 0.5 * t, 0],
                     quat=zx, mass=c.lid_mass_kg, contype=0, conaffinity=0,
                     rgba=[0.2, 0.4, 0.8, 1])
        lid.add_site(name=f"lid{k}_rear", pos=[-0.5 * t, 0, 0])
        lid.add_site(name=f"lid{k}_front", pos=[0.5 * t, 0, 0])
        if k < n:
            w = lid.add_body(name=f"waist{k}", pos=[0.5 * t + 0.5 * h, 0, 0])
            w.add_joint(name=f"waist{k}_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
            w.add_geom(name=f"muscle{k}", type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                       size=[0.5 * h, 0.9 * r, 0.9 * r], mass=0.5 * c.muscle_mass_kg,
                       contype=0, conaffinity=0, rgba=[0.9, 0.5, 0.2, 0.35])
            for j, th in enumerate(ang):
                u = [0.0, math.cos(th), math.sin(th)]
                pb = w.add_body(name=f"pad{k}_{j}", pos=[0, 0, 0])
                pj = pb.add_joint(name=f"pad{k}_{j}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=u,
                                  range=pad_range)
                pj.damping = [c.pad_damping_ns_per_m, 0.0, 0.0] if _is_list(pj.damping) \
                    else c.pad_damping_ns_per_m
                pj.solref_limit = [tc, 1.0]
                pb.add_geom(name=f"pad{k}_{j}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                            size=[rho, 0, 0], pos=[(r - rho) * v for v in u], mass=m_pad,
                            contype=0 if planes else _WALL_BIT, conaffinity=0,
                            friction=[c.friction, 0.005, 0.0001], solref=[tc, 1.0],
                            solimp=pad_imp, condim=3 if c.friction > 0 else 1,
                            rgba=[0.1, 0.7, 0.3, 1])
                if planes:
                    spec.add_pair(name=f"pad{k}_{j}", geomname1=f"pad{k}_{j}",
                                  geomname2=f"wallplane{j}",
                                  condim=3 if c.friction > 0 else 1,
                                  friction=[c.friction, c.friction, 0.005, 0.0001, 0.0001],
                                  solref=[tc, 1.0], solimp=pad_imp)
        lids.append(lid)
        parent = lid
    # --- muscles: tendons, limits, actuators, waist equalities ---------------------------------
    for k in range(n):
        ten = spec.add_tendon(name=f"muscle{k}", limited=True, range=[0.0, h],
                              solref_limit=[tc, 1.0], solimp_limit=SOLIMP,
                              rgba=[0.9, 0.3, 0.1, 1], width=0.002)
        ten.wrap_site(f"lid{k}_front")
        ten.wrap_site(f"lid{k + 1}_rear")
        eq = spec.add_equality(name=f"waist{k}", type=mujoco.mjtEq.mjEQ_JOINT,
                               name1=f"waist{k}_x", name2=f"lid{k + 1}_x")
        d = np.zeros(len(eq.data))
        d[1] = 0.5  # waist displacement = half the muscle's extension: the midpoint
        eq.data = d
        eq.solref = [tc, 1.0]
        eq.solimp = SOLIMP
    if c.floor_friction > 0:  # weight on the floor: world-frame Coulomb friction of each lid
        g = math.sqrt(sum(v * v for v in c.gravity))
        for k in range(n + 1):
            m_k = c.lid_mass_kg + 0.5 * c.muscle_mass_kg * ((k > 0) + (k < n))
            ft = spec.add_tendon(name=f"floor{k}")
            for j in range(k + 1):
                ft.wrap_joint(f"lid{j}_x", 1.0)
            ft.frictionloss = c.floor_friction * m_k * g
    if c.tether_drag_n_per_m > 0:  # one-sided spring on the tail lid's world x (lid0_x)
        tt = spec.add_tendon(name="tether")
        tt.wrap_joint("lid0_x", 1.0)
        st = np.zeros(len(tt.stiffness)) if _is_list(tt.stiffness) else 0.0
        if _is_list(tt.stiffness):
            st[0] = c.tether_drag_n_per_m
            tt.stiffness = st.tolist()
        else:
            tt.stiffness = c.tether_drag_n_per_m
        tt.springlength = [-1e6, 0.0]  # deadband below 0: pulls back only ahead of the start
    # actuators muscle by muscle: [muscle k, pad k_0 .. pad k_{n_pads-1}], so the bank writes
    # all controls of a step in one contiguous block
    kp = c.pad_servo_n_per_m
    for k in range(n):
        act = spec.add_actuator(name=f"muscle{k}", target=f"muscle{k}",
                                trntype=mujoco.mjtTrn.mjTRN_TENDON)
        act.gainprm = _prm(1.0)
        act.ctrllimited = False
        for j in range(c.n_pads):
            act = spec.add_actuator(name=f"pad{k}_{j}", target=f"pad{k}_{j}",
                                    trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.gainprm = _prm(kp)
            act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            act.biasprm = _prm(0.0, -kp, 0.0)
            act.ctrllimited = False
    world.add_camera(name="side", pos=[0.5 * c.body_length_m, -0.9, 0.25],
                    xyaxes=[1, 0, 0, 0, 0.27, 0.96])
    if c.pad_modulus_pa > 0:  # each pad's impedance from its body's inverse weight (compiled)
        m = spec.compile()
        for k in range(n):
            for j in range(c.n_pads):
                imp = pad_solimp(c, float(m.body_invweight0[m.body(f"pad{k}_{j}").id, 0]))
                spec.pair(f"pad{k}_{j}").solimp = imp
                spec.geom(f"pad{k}_{j}").solimp = imp
    return spec


def _is_list(v) -> bool:
    return hasattr(v, "__len__")


def _prm(*vals) -> list[float]:
    p = [0.0] * 10
    p[: len(vals)] = vals
    return p


def model_spec(config: WormConfig = WormConfig(), *, table: ForceLookup | None = None,
               valve_tau_s: float | None = None) -> mujoco.MjSpec:
    """The worm's MjSpec with its in-engine muscles (:meth:`Worm.engine_spec`): what
    ``models/worm.xml`` holds. ``table``: default ``config.force_lookup()``; ``valve_tau_s``:
    default the config's."""
    curves = worm_curves(table if table is not None else config.force_lookup(), config,
                         config.curve_resolution)
    return Worm.engine_spec(config, curves, valve_tau_s)


def write_mjcf(config: WormConfig = WormConfig(), path: str | Path | None = None, *,
               table: ForceLookup | None = None, valve_tau_s: float | None = None) -> Path:
    """Write :func:`model_spec` as MJCF (default path ``models/worm.xml``). It loads with
    ``mujoco.MjModel.from_xml_path`` once ``hpam_robot`` is imported (which registers the
    plugin); the curves are inside the file."""
    return write_spec(model_spec(config, table=table, valve_tau_s=valve_tau_s),
                      path if path is not None else MODELS_DIR / "worm.xml")


_PYRAMIDAL = int(mujoco.mjtCone.mjCONE_PYRAMIDAL)


class Worm(MuscleRobot):
    """A compiled worm with its muscle bank: the physics the gait, examples and envs drive
    (:class:`~.base.MuscleRobot`: ``Worm(config, table, *, curves, valve_tau_s)``; ``curves``:
    precomputed :func:`worm_curves`).

    Muscle k is ``muscle{k}`` (tail k = 0 to head); its pads are driven by the same lookup.
    ``reset(qpos_noise, rng)``: ``qpos_noise`` (m) is the largest random compression of each
    muscle, in [0, 0.5 h_max].
    """

    config_class = WormConfig

    build_spec = staticmethod(build_spec)
    make_curves = staticmethod(worm_curves)

    @classmethod
    def curves_key(cls, config: WormConfig, resolution: CurveResolution):
        return (config.pipe_radius_m, config.pad_servo_n_per_m, config.n_pads, resolution)

    @classmethod
    def muscle_names_of(cls, config: WormConfig) -> list[str]:
        return [f"muscle{k}" for k in range(config.n_muscles)]

    @classmethod
    def engine_pads(cls, config: WormConfig) -> tuple[dict[str, list[str]], float]:
        pads = {f"muscle{k}": [f"pad{k}_{j}" for j in range(config.n_pads)]
                for k in range(config.n_muscles)}
        return pads, config.pad_servo_n_per_m

    def _aux_outputs(self) -> list[AuxOutput]:
        m, npad = self.model, self.config.n_pads
        pad_ids = np.array([[m.actuator(f"pad{k}_{j}").id for j in range(npad)]
                            for k in range(self.config.n_muscles)])
        return [AuxOutput("pad_target_m", pad_ids)]

    def _bind(self) -> None:
        m, n, npad = self.model, self.config.n_muscles, self.config.n_pads
        self.lid_body_ids = np.array([m.body(f"lid{k}").id for k in range(n + 1)])
        self.waist_body_ids = np.array([m.body(f"waist{k}").id for k in range(n)])
        lid_joints = [m.joint(f"lid{k}_x") for k in range(n + 1)]
        self.lid_qpos_adr = np.array([j.qposadr[0] for j in lid_joints])
        """qpos address of each lid's slide (lid 0: world x; lid k > 0: muscle k-1's extension)"""
        self.lid_dof_adr = np.array([j.dofadr[0] for j in lid_joints])
        self._pad_geom_muscle = np.full(m.ngeom, -1)
        for k in range(n):
            for j in range(npad):
                self._pad_geom_muscle[m.geom(f"pad{k}_{j}").id] = k
        self._cf = np.zeros(6)

    @classmethod
    def stability_elements_of(cls, config: WormConfig, curves: MuscleCurves,
                              chamber) -> list[Element]:
        """The worm's stiff elements (SI): the muscle curve (|dF/dL| at eps_floor and p_max,
        as the valve lets a relaxed muscle feel it, plus the trapped gas's spring with the gas
        model) and the return spring on a lid of the chain (effective mass m_lid / 4: the
        chain's fastest mode), the pad servo on a pad, and the gas model's pressure ODE."""
        c, cv = config, curves
        if c.guard_model == "calibrated":
            return cls._calibrated_elements(c, cv, chamber)
        m_chain = 0.25 * c.lid_mass_kg
        k = cv.max_stiffness_n_per_m()
        if chamber is not None:
            k += chamber.gas_spring_n_per_m()
        out = [
            muscle_element(k, m_chain, cls.rise_kpa_s_of(c, cv, chamber), cv.p_kpa_max),
            Element("pad servo", spring_limit_s(c.pad_servo_n_per_m,
                                                0.5 * c.muscle_mass_kg / c.n_pads),
                    f"{c.pad_servo_n_per_m:g} N/m on a pad"),
        ]
        if c.spring_stiffness_n_per_m > 0:
            out.append(Element("return spring", spring_limit_s(c.spring_stiffness_n_per_m,
                                                               m_chain),
                               f"{c.spring_stiffness_n_per_m:g} N/m on {m_chain:.3g} kg"))
        if chamber is not None:
            out.append(rate_element("gas (valve flow)", chamber.rate_bound_per_s()))
        return out

    @staticmethod
    def chain_mass_kg(config: WormConfig) -> float:
        """Effective mass (kg) of the chain's fastest axial mode under equal springs on every
        muscle: k / omega_max^2 from the joint-space mass matrix at rest of the compiled scene
        (waists held at their muscles' midpoints, pads at rest on their slides), so lids,
        waists and pads all count."""
        n = config.n_muscles
        m = build_spec(config).compile()
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        lid = [m.joint(f"lid{k}_x").dofadr[0] for k in range(n + 1)]
        T = np.zeros((m.nv, n + 1))  # dofs from the lid coordinates (waist k = half of lid k+1)
        for k in range(n + 1):
            T[lid[k], k] = 1.0
        for k in range(n):
            T[m.joint(f"waist{k}_x").dofadr[0], k + 1] = 0.5
        J = np.zeros((n, n + 1))  # muscle k's extension is lid k+1's coordinate
        J[np.arange(n), np.arange(1, n + 1)] = 1.0
        omega = fastest_mode_rad_s(J.T @ J, T.T @ M @ T)
        return 1.0 / omega ** 2

    @classmethod
    def _calibrated_elements(cls, c: WormConfig, cv: MuscleCurves, chamber) -> list[Element]:
        """``guard_model="calibrated"``: every stiff element on the chain's modal mass
        (:meth:`chain_mass_kg`), each with its margin
        (:data:`~hpam_robot.actuation.stability.CALIBRATED_SAFETY`, from the frontier grid):
        the muscle curve near eps -> 0 as the valve lets a relaxed muscle feel it, the curve at
        its working point (:func:`working_stiffness_n_per_m`), the trapped gas's spring (gas
        model), the return spring, the pad servo on a pad, the soft constraints' time constant
        (fiber stop, pad contact, waist equality, pad slide limits: dt <= tc / 2), the floor
        friction's, and the gas model's pressure ODE."""
        m = cls.chain_mass_kg(c)
        k0 = cv.max_stiffness_n_per_m()
        # with the implicit stiffness (gas model), the muscle's own springs are solved
        # implicitly: their elements keep their explicit limits but take the implicit margins
        implicit = c.implicit_stiffness > 0 and chamber is not None
        discrete = implicit and c.integrator == "discrete"
        tag = ", discrete" if discrete else ", implicit" if implicit else ""
        margins = (CALIBRATED_SAFETY_DISCRETE if discrete else
                   CALIBRATED_SAFETY_IMPLICIT if implicit else CALIBRATED_SAFETY)
        rest = muscle_element(k0, m, cls.rise_kpa_s_of(c, cv, chamber), cv.p_kpa_max,
                              name=f"muscle curve (rest{tag})")
        kw = working_stiffness_n_per_m(cv, c)
        m_pad = pad_mass_kg(c)
        tc = c.solref_timeconst_s
        out = [
            Element(rest.name, rest.limit_s, rest.detail,
                    safety=margins["muscle curve (rest)"]),
            Element(f"muscle curve (working point{tag})", spring_limit_s(kw, m),
                    f"|dF/dL| {kw:.3g} N/m at p_max against the return spring, on {m:.3g} kg",
                    safety=margins["muscle curve (working point)"]),
            Element("pad servo", spring_limit_s(c.pad_servo_n_per_m, m_pad),
                    f"{c.pad_servo_n_per_m:g} N/m on a {m_pad:.3g} kg pad",
                    safety=CALIBRATED_SAFETY["spring"]),
            constraint_element("constraints", tc, "pad contact, fiber stop [0, h_max], waist "
                               f"equality, pad slide limits: solref {tc:.3g} s"),
        ]
        if c.floor_friction > 0:
            out.append(constraint_element("floor friction", FLOOR_TIMECONST_S,
                                          "floor{k} tendons' solreffriction (MuJoCo's default)"))
        if c.spring_stiffness_n_per_m > 0:
            out.append(Element("return spring", spring_limit_s(c.spring_stiffness_n_per_m, m),
                               f"{c.spring_stiffness_n_per_m:g} N/m on {m:.3g} kg",
                               safety=CALIBRATED_SAFETY["spring"]))
        if chamber is not None:
            kg = chamber.gas_spring_n_per_m()
            out.append(Element(f"gas spring{f' ({tag[2:]})' if implicit else ''}",
                               spring_limit_s(kg, m),
                               f"trapped gas {kg:.3g} N/m on {m:.3g} kg",
                               safety=margins["gas spring"]))
            flow = rate_element("gas (valve flow)", chamber.rate_bound_per_s())
            out.append(Element(flow.name, flow.limit_s, flow.detail,
                               safety=CALIBRATED_SAFETY["gas (valve flow)"]))
        return out

    def _perturb(self, qpos_noise: float, rng: np.random.Generator) -> None:
        _check("qpos_noise", qpos_noise, 0.0, 0.5 * self.config.h_max_m)
        adr = self.lid_qpos_adr[1:]
        self.data.qpos[adr] = -rng.uniform(0.0, qpos_noise, size=len(adr))

    @property
    def n(self) -> int:
        """Number of muscles."""
        return self.config.n_muscles

    # ---- readouts ------------------------------------------------------------------------------
    def lid_x(self) -> NDArray:
        """World x of the lid centres (m), tail to head, a copy."""
        return self.data.xpos[self.lid_body_ids, 0].copy()

    def centroid_x(self) -> float:
        """Mean x of the lid centres (m)."""
        return float(self.data.xpos[self.lid_body_ids, 0].mean())

    def momentum_x(self) -> float:
        """Total axial momentum (kg m/s) of the worm."""
        mujoco.mj_subtreeVel(self.model, self.data)
        return float(self.data.subtree_linvel[0, 0] * self.model.body_subtreemass[0])

    def wall_force_n(self) -> NDArray:
        """Total wall normal force on each muscle's pads (N), from the current contacts."""
        out = np.zeros(self.n)
        d, m = self.data, self.model
        if d.ncon == 0:
            return out
        con = d.contact
        g, pad = con.geom, self._pad_geom_muscle
        k = np.maximum(pad[g[:, 0]], pad[g[:, 1]])
        adr = con.efc_address
        sel = (k >= 0) & (adr >= 0)  # a pad's contact in the solve (else its force is 0)
        if m.opt.cone == _PYRAMIDAL and (con.dim[sel] == 3).all():
            # mj_contactForce's normal force of a pyramidal condim-3 contact, vectorised: the
            # sum of its four pyramid forces in order (mju_decodePyramid), in contact order
            a, f = adr[sel], d.efc_force
            # bincount adds each muscle's weights in order from 0.0: the loop's sums
            return np.bincount(k[sel], ((f[a] + f[a + 1]) + f[a + 2]) + f[a + 3],
                               minlength=self.n)
        for i in np.flatnonzero(sel):
            mujoco.mj_contactForce(m, d, int(i), self._cf)
            out[k[i]] += self._cf[0]
        return out

    def wall_force_model_n(self) -> NDArray:
        """The wall force p * A (N) the contact-band model asks for at the current state."""
        b = self.bank
        eps = b.eps
        r_max = b.curves.evaluate(eps, b.pressure_kpa)[:, b.curves.field("r_max_m")]
        return wall_force_n(self.config, eps, b.pressure_kpa, r_max)

    @cached_property
    def stroke_max_m(self) -> float:
        """eps_max(p_kpa_max) * h_max: the largest muscle stroke (m)."""
        c = self.bank.curves
        return float(c.eps_max(c.p_kpa_max)) * self.config.h_max_m


__all__ = [
    "DEFAULT_LIMIT_TIMECONST_S",
    "DEFAULT_TIMESTEP_S",
    "MODELS_DIR",
    "MUSCLE_TABLES",
    "Worm",
    "WormConfig",
    "build_spec",
    "model_spec",
    "pad_angles",
    "pad_target_curve",
    "wall_force_n",
    "worm_curves",
    "write_mjcf",
]
