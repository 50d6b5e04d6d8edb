"""A soft manipulator: n segments of three h-PAMs in parallel, in series, hanging from a fixed base.

Model (built with :class:`mujoco.MjSpec`, SI units; lengths converted once by :mod:`.units`)
--------------------------------------------------------------------------------------------
- The arm hangs from the world origin along -z (gravity on, pulling along the arm). Its frames are
  built in a local frame whose +z is the arm's axis (the base body ``plate0`` is turned half a turn
  about world x, so local (x, y, z) = world (x, -y, -z)).
- Plates ``plate0`` (the base, welded to the world) .. ``plate{n}`` (the tip) are rigid cylinders of
  radius ``plate_radius_m``, thickness ``plate_thickness_m`` and mass ``plate_mass_kg`` (which
  stands for a plate and half of each adjoining muscle). Segment k spans plate k -> plate k+1.
- Segment k joins plate k+1 to plate k with three joints in ``plate{k+1}``:
  ``seg{k}_z``, a slide along the segment axis whose coordinate is the extension beyond the
  relaxed length (<= 0 when shortened), then ``seg{k}_rx`` and ``seg{k}_ry``, hinges about the
  plate's x and y axes through the segment's midpoint (a two-hinge approximation of the
  constant-curvature bend of a short soft segment).
- Muscle i of segment k (i = 0, 1, 2 at azimuth ``phi_i = 2 pi i / 3`` from local x) is the spatial
  tendon ``muscle{k}_{i}`` between sites at radius ``muscle_offset_m`` on the facing plate faces,
  driven by the actuator of the same name: in-engine (the ``hpam.muscle`` plugin; ctrl =
  commanded pressure in kPa, activation = chamber pressure), or in the bare spec a motor whose
  ctrl (the tendon force) a :class:`MuscleBank` writes each step. The
  tendon length is limited to [0, h_max]: the braided fibers are inextensible, so an
  unpressurised muscle cannot be stretched past h_max (``solreflimit`` stiff: 2 timesteps).
- Passive elements of a segment (joint springs and dampers, integrated implicitly by MuJoCo's
  Euler integrator):

  * the axial return spring ``axial_stiffness_n_per_m`` with ``axial_preload_n`` at the relaxed
    length (the muscles only pull; this re-extends the segment), damped by
    ``axial_damping_ns_per_m``. The default preload is 0: a preload holds every vented muscle
    taut at its fiber limit, and a taut segment is rigid until a bending moment of about
    preload x ``muscle_offset_m`` / 2 slackens its concave side (with 10 N, the v0 default, a
    1 N lateral tip force moved the vented tip by 0.001 mm);
  * the bending stiffness ``bending_stiffness_nm_per_rad`` of each hinge: the three vented
    muscles' own bending stiffness, derived from their fibers and rubber by
    :func:`hpam_core.model.vented.vented_stiffness` (3 x 5.1 N mm/rad for Table 1: the rubber tube as a
    thin-walled beam plus the fibers bent one by one) unless set. Damping
    ``bending_damping_nms_per_rad``.

  Stiffness of a segment against a bend (what a tip force meets; ``Arm.tip_deflection`` and
  ``benchmarks/bench_arm_stiffness.py`` measure it):

  * vented: the muscles carry no force (F(eps, 0) = 0) and cannot be stretched past h_max, so the
    segment pivots about its convex-side muscles and shortens; the axial spring resists that
    shortening, which gives a bending stiffness of about k_axial (c muscle_offset)^2 with c in
    [1/2, 1] by direction, plus the hinge springs. The arm's own weight below a segment keeps
    its muscles taut up to a bending moment of about weight x c muscle_offset (a few hundredths
    of N m): below it the vented arm is held straight by its weight, above it is soft;
  * pressurised: each muscle is a spring k = |dF/deps| / h_max of its force table's slope at its
    contraction, and three of them at 120 deg about the axis give an isotropic bending stiffness
    1.5 k muscle_offset^2 (plus the hinges). The muscles are lines between the plates: a
    pressurised muscle's own bending stiffness (about k r^2 / 2 per muscle, r its end radius) is
    not modelled, so the pressurised arm is somewhat softer here than a real one would be.

  So the vented arm is softer than the pressurised one at 50 kPa in every direction (about 6 times
  towards a muscle, +x; 1.2 to 1.7 times away from one, -x), but a lightly pressurised arm bends
  about its centre line, which leaves the axial spring alone: away from a muscle it is softer
  than the vented arm up to 25 kPa (5 N) or 45 kPa (1 N).

  When all three muscles of a segment carry the same pressure, their forces balance about the
  axis and the segment only shortens (to where 3 F(eps, p) equals the axial spring plus the weight
  below). With unequal pressures the stronger muscle wins and the segment bends towards it.
- The tip site ``tip`` is at the centre of the tip plate's outer face; the massless body
  ``tip_load`` (welded to the tip plate, its origin on the tip site) carries the tip load
  (``Arm.apply_tip_force``, ``Arm.apply_payload``) in ``data.xfrc_applied``.
- Nothing collides (the muscles may visually overlap at large bends).

Units: SI (m, kg, s, N, rad); muscle designs in mm (hpam_core); pressures in kPa.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from hpam_core.model.vented import vented_stiffness

from .. import units
from .._validate import check_range as _check
from ..actuation.bank import CurveResolution, ForceLookup, MuscleCurves
from ..actuation.chamber import ChamberModel
from ..actuation.fibers import FiberStress, fiber_strength_mpa
from ..actuation.pneumatics import GasConfig
from ..actuation.stability import (
    Element,
    constraint_element,
    fastest_mode_rad_s,
    muscle_element,
    rate_element,
    spring_limit_s,
)
from ..params import quantity
from ._spec import SOLIMP, new_spec, write_spec
from .arm_parts import (
    CENTRAL_SPRING,
    ONYX,
    SQRT3,
    HelicalSpring,
    Material,
    contact_eps,
    contact_radius_m,
    muscle_mass_kg,
    v2_gas,
)
from .arm_parts import plate_mass_kg as disc_mass_kg
from .base import MuscleRobot, RobotConfig

ARM_TIMESTEP_S = 1e-4
"""Default physics timestep (s): the largest within 2 % of a converged reference on the tip's
trajectory for both 50 ms and ideal valves (benchmarks/bench_arm_frontier.py)."""

ARM_GAS_SPRING_SAFETY = 1.5
"""The arm guard's margin on the trapped gas's spring (issue 22, ``benchmarks/bench_arm_frontier.py``
Arm-v2 grid: at 1.35 x its limit the tip is 0.37 % (default gas) and 1.7 % (C x 4) off, at
1.69 x 0.87 % and 5.2 %)."""

ARM_IMPLICIT_SAFETY = 1.5
"""The arm guard's margin on the muscle curve and the trapped gas's spring when the muscles'
stiffness is integrated implicitly (``implicit_stiffness`` > 0 with the gas model), from
``benchmarks/bench_arm_frontier.py`` (alpha 1, against the same model at 1e-5 s): at 1.35 x the
gas spring's limit (5e-4 s) the gas line is 1.5 % off and 4x its conductance 4.4 %, at 1.69 x
1.7 % and 5.7 %: the same margin as explicit (:data:`ARM_GAS_SPRING_SAFETY`); the implicit
stiffness gains the arm no timestep."""

ARM_SAFETY = 1.0
"""The arm's stability guard accepts a timestep up to the explicit stability limit of its
stiffest element itself (the worm's guard keeps 0.2 of it,
:data:`hpam_robot.actuation.stability.SAFETY`). Measured in benchmarks/bench_stability.py (dt x
valve grid, tip position against the same valve at dt = 1e-5 s): at 0.68 x the ideal valve's
muscle limit the tip is 0.94 % off, at 0.84 x the 5 ms valve's 2.3 %, and every configuration
up to 1 x is within 2.3 %; past it the errors grow (3.2 % at 1.7 x, 5.4 % at 3.4 x, 13.5 % at
6.8 x; the default gas at 4.5 x its gas-spring limit: 59 %). The arm tolerates more than the
worm because its steepest springs act only transiently and on a tip position, not on a gait
speed integrated over strokes: the curve's steepest slope only while a muscle is within
eps_floor of rest, the axial mode heavily damped (damping ratio about 0.7 for one plate on its
spring)."""

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"

N_PER_SEGMENT = 3
"""Muscles per segment."""
_NEXT = np.array([1, 2, 0])  # muscle j+1 mod 3 of a segment (np.roll(-1), without its cost)
_PREV = np.array([2, 0, 1])  # muscle j-1 mod 3 (np.roll(1))

NEIGHBOUR_CONTACT = ("off", "stop", "pairs")
"""What the arm does where neighbouring bulges meet (:attr:`ArmConfig.neighbour_contact`)."""

ARM_V0_CHANGES = {"axial_preload_n": 10.0, "bending_stiffness_nm_per_rad": 0.5}
"""The ArmConfig fields whose defaults changed after ``hpam/Arm-v0`` (which keeps them): a 10 N
preload held every vented muscle taut (a rigid vented arm) and the hinges had an assumed
0.5 N m/rad."""


ARM_V2_CHANGES = {"axial_stiffness_n_per_m": 0.0, "backbone": CENTRAL_SPRING,
                  "plate_mass_kg": None, "plate_material": ONYX, "neighbour_contact": "pairs",
                  "gas": v2_gas(), "timestep_s": 5e-4, "limit_timeconst_s": 2e-3}
"""The ArmConfig fields ``hpam/Arm-v2`` sets: the assumed 20 kN/m axial spring replaced by a
modelled backbone (:data:`.arm_parts.CENTRAL_SPRING`, a music-wire helical spring with its
axial and bending rates), the plates' masses from their material and size (Onyx, the paper's
lid material) plus the muscles' and spring's own, neighbouring muscles held where their
bulges meet (:attr:`ArmConfig.neighbour_contact` 'pairs'), and the gas model through the named valve
and tube (:func:`.arm_parts.v2_gas`: CKD M3GA1, 1 m of 2.5 mm bore). Timestep 5e-4 s with
the constraints' time constant fixed at 2e-3 s (it no longer follows dt), chosen on
``benchmarks/bench_arm_frontier.py`` (issue 22): the tip within 0.4 % of the same model at dt
1e-5 s with the default gas model; 1e-3 s is 3.1 % off (the trapped gas's spring). The
implicit stiffness (``implicit_stiffness``) brings 1e-3 s to 1.4 % on the random-command trace
(alpha 0.5; 1.8 % at 0.75) but is not the default: at 1e-3 s a muscle held against its contact
stop keeps vibrating (0.1-0.6 m/s after 0.6 s, alpha 0.5-1; MuJoCo's constraint solve does not
see the implicit damping), where the explicit 5e-4 s settles."""


@dataclass(frozen=True)
class ArmConfig(RobotConfig):
    """Parameters of the arm (SI units; the muscle design in mm).

    design                       the muscle: a hpam_core.MuscleDesign (default preset
                                 "table1-a60") or a force lookup with its geometry (:mod:`.base`)
    n_segments                   segments in series, in [1, 16]
    muscle_offset_m              radius of the circle the muscle axes lie on, in [r, 4 r]
                                 (r: the muscle's end radius; default 1.6 r = 40 mm)
    plate_radius_m               radius of a plate, in [muscle_offset_m, 0.5]
    plate_thickness_m            axial thickness of a plate, in (0, 0.1]
    plate_mass_kg                mass of a plate with half of the adjoining muscles, in (0, 10]
    axial_stiffness_n_per_m      return spring of a segment along its axis, in [0, 1e6]
    axial_preload_n              return-spring force at the relaxed length, in [0, 1e4]
                                 (default 0: a preload makes the vented arm rigid, see the
                                 module docstring; Arm-v0 keeps its 10 N: :data:`ARM_V0_CHANGES`)
    axial_damping_ns_per_m       axial damping of a segment, in [0, 1e4]
    bending_stiffness_nm_per_rad bending stiffness of a segment about each of its two bending
                                 axes (the three vented muscles' own), in [0, 1e4]; None
                                 (default): derived from the muscle design
                                 (:attr:`hinge_stiffness_nm_per_rad`)
    bending_damping_nms_per_rad  bending damping of a segment, in [0, 100]
    timestep_s                   physics timestep, in (0, 0.01]
    limit_timeconst_s            solref time constant of the tendon limits; 0 means 2 * timestep
                                 (the stiffest MuJoCo allows); else in [2 timestep, 1]
    gravity                      (3,) m/s^2 in the world frame (the arm hangs along -z)
    backbone                     a :class:`~.arm_parts.HelicalSpring` on each segment's axis
                                 (None, default: none): its axial rate adds to
                                 ``axial_stiffness_n_per_m``, its bending rate to the hinges,
                                 its mass to the plates (with ``plate_material``); its outer
                                 radius must fit the free centre between three touching bulges,
                                 muscle_offset_m (1 - sqrt(3)/2), and its solid length h_max
    plate_material               a :class:`~.arm_parts.Material` (None, default): the plates'
                                 masses from density x pi R^2 t plus half of each adjoining
                                 segment's muscles (rubber and fibers) and backbone
                                 (:attr:`plate_masses_kg`); exactly one of ``plate_mass_kg`` and
                                 ``plate_material`` is given (the other None)
    neighbour_contact            where neighbouring bulges meet (:attr:`contact_eps`: a bulge
                                 radius r_c = sqrt(3)/2 muscle_offset, beyond which the model of
                                 a free membrane does not hold): "off" (default, v0/v1: overlap
                                 unchecked); "pairs" (v2): each neighbouring pair i, j of a
                                 segment is held to L_i + L_j >= 2 h_max (1 - contact_eps), a
                                 tendon over both muscles' paths (a pulley) with a lower limit,
                                 whose constraint force is the pair's contact force along the
                                 muscles; since r(eps) is concave where that limit binds (both
                                 eps >= 2 contact_eps - eps_max), eps_i + eps_j <= 2 contact_eps
                                 implies r_i + r_j <= 2 r_c: the bulges at most touch (checked on
                                 the Table 1 table: at least 1e-5 mm apart on the limit), and a
                                 muscle beside less contracted neighbours may contract further;
                                 "stop": each muscle alone stopped at contact_eps (sufficient
                                 whatever the neighbours do, stricter). With "pairs" or "stop"
                                 ``muscle_offset_m`` must keep the lids apart (>= 2 r / sqrt(3))

    ``hpam/Arm-v2`` sets :data:`ARM_V2_CHANGES`; every quantity of the parts carries its unit,
    range and source (:mod:`.arm_parts`).
    """

    n_segments: int = quantity(4, unit="1", range=(1, 16), integer=True, source="design choice")
    muscle_offset_m: float = quantity(
        0.040, unit="m", range=(0.0, 1.0), lo_open=True,
        source="design choice: 1.6 r (checked in [r, 4 r]; the bulges meet at contact_eps)")
    plate_radius_m: float = quantity(
        0.065, unit="m", range=(0.0, 0.5), lo_open=True,
        source="design: muscle_offset_m + r, the lids fit (checked >= muscle_offset_m)")
    plate_thickness_m: float = quantity(0.005, unit="m", range=(0.0, 0.1), lo_open=True,
                                        source="assumed: design choice")
    plate_mass_kg: float | None = 0.040
    """assumed (v0/v1: a plate with half of the adjoining muscles); None with plate_material"""
    axial_stiffness_n_per_m: float = quantity(
        20_000.0, unit="N/m", range=(0.0, 1e6),
        source="assumed (v0/v1; not in the paper; v2: 0, replaced by the backbone)")
    axial_preload_n: float = quantity(0.0, unit="N", range=(0.0, 1e4), source="assumed")
    axial_damping_ns_per_m: float = quantity(
        40.0, unit="N s/m", range=(0.0, 1e4),
        source="assumed: about 0.7 of critical for one plate on the axial spring")
    bending_stiffness_nm_per_rad: float | None = None
    """None: derived (the vented muscles' own, hpam_core.model.vented); else assumed"""
    bending_damping_nms_per_rad: float = quantity(0.2, unit="N m s/rad", range=(0.0, 100.0),
                                                  source="assumed")
    timestep_s: float = quantity(ARM_TIMESTEP_S, unit="s", range=(0.0, 0.01), lo_open=True,
                                 source="numerical (benchmarks/bench_arm_frontier.py)")
    backbone: HelicalSpring | None = None
    plate_material: Material | None = None
    neighbour_contact: str = "off"

    def __post_init__(self) -> None:
        super().__post_init__()
        r = self.r_m
        _check("muscle_offset_m", self.muscle_offset_m, r, 4 * r)
        _check("plate_radius_m", self.plate_radius_m, self.muscle_offset_m, 0.5)
        if (self.plate_mass_kg is None) == (self.plate_material is None):
            raise ValueError("give exactly one of plate_mass_kg (kg, in (0, 10]) and "
                             "plate_material (a Material: the plates' masses from density x "
                             f"volume), got {self.plate_mass_kg!r} and {self.plate_material!r}")
        if self.plate_mass_kg is not None:
            _check("plate_mass_kg", self.plate_mass_kg, 0.0, 10.0, lo_open=True)
        elif not isinstance(self.plate_material, Material):
            raise ValueError(f"plate_material must be a Material, got {self.plate_material!r}")
        if self.neighbour_contact not in NEIGHBOUR_CONTACT:
            raise ValueError(f"neighbour_contact must be one of {NEIGHBOUR_CONTACT}, got "
                             f"{self.neighbour_contact!r}")
        if self.neighbour_contact != "off" and SQRT3 * self.muscle_offset_m < 2.0 * r:
            raise ValueError(
                f"muscle_offset_m must be >= 2 r / sqrt(3) = {2 * r / SQRT3:.4g} m with "
                f"neighbour_contact {self.neighbour_contact!r} (neighbouring lids overlap "
                f"below it), got "
                f"{self.muscle_offset_m!r}")
        if self.backbone is not None:
            if not isinstance(self.backbone, HelicalSpring):
                raise ValueError(f"backbone must be a HelicalSpring or None, got "
                                 f"{self.backbone!r}")
            free = self.muscle_offset_m - contact_radius_m(self.muscle_offset_m)
            if self.backbone.outer_radius_m > free:
                raise ValueError(
                    f"backbone: outer radius {self.backbone.outer_radius_m:.4g} m must be <= "
                    f"{free:.4g} m, the free centre between three touching bulges "
                    f"(muscle_offset_m (1 - sqrt(3)/2))")
            if self.backbone.solid_length_m >= self.h_max_m:
                raise ValueError(f"backbone: solid length {self.backbone.solid_length_m:.4g} m "
                                 f"must be in (0, {self.h_max_m:.4g}) m (h_max: the spring "
                                 f"spans the muscles' relaxed length)")
        if self.bending_stiffness_nm_per_rad is not None:
            _check("bending_stiffness_nm_per_rad", self.bending_stiffness_nm_per_rad, 0.0, 1e4)

    # ---- derived (SI) ------------------------------------------------------------------------
    @property
    def n_muscles(self) -> int:
        """3 n_segments."""
        return N_PER_SEGMENT * self.n_segments

    @property
    def hinge_stiffness_nm_per_rad(self) -> float:
        """Bending stiffness of each hinge (N m/rad): ``bending_stiffness_nm_per_rad``, or when
        None the three vented muscles' own (:func:`hpam_core.model.vented.vented_stiffness`, rubber
        and fibers; 0 for a force lookup without a MuscleDesign)."""
        if self.bending_stiffness_nm_per_rad is not None:
            return float(self.bending_stiffness_nm_per_rad)
        d = self.muscle_design
        if d is None:
            return 0.0
        # N mm/rad -> N m/rad is the mm -> m factor
        return N_PER_SEGMENT * units.mm_to_m(vented_stiffness(d).bending_nmm_per_rad)

    @property
    def pitch_m(self) -> float:
        """Relaxed distance between neighbouring plate centres (m)."""
        return self.h_max_m + self.plate_thickness_m

    @property
    def length_m(self) -> float:
        """Relaxed length from the base plate's centre to the tip site (m)."""
        return self.n_segments * self.pitch_m + 0.5 * self.plate_thickness_m

    # ---- the modelled parts (v2) ---------------------------------------------------------------
    @property
    def axial_spring_n_per_m(self) -> float:
        """Axial stiffness of a segment's slide (N/m): ``axial_stiffness_n_per_m`` plus the
        backbone's rate."""
        b = 0.0 if self.backbone is None else self.backbone.axial_stiffness_n_per_m
        return self.axial_stiffness_n_per_m + b

    @property
    def backbone_bending_nm_per_rad(self) -> float:
        """The backbone's bending stiffness (N m/rad, about each hinge axis); 0 without one."""
        return 0.0 if self.backbone is None else self.backbone.bending_stiffness_nm_per_rad

    @property
    def hinge_total_nm_per_rad(self) -> float:
        """Stiffness of each hinge (N m/rad): the muscles' own plus the backbone's."""
        return self.hinge_stiffness_nm_per_rad + self.backbone_bending_nm_per_rad

    @property
    def segment_parts_mass_kg(self) -> float:
        """Mass of one segment's own parts, three muscles and the backbone (kg): 0 when
        ``plate_mass_kg`` is given (it stands for them)."""
        if self.plate_mass_kg is not None:
            return 0.0
        d = self.muscle_design
        m = 0.0 if d is None else N_PER_SEGMENT * muscle_mass_kg(d)
        return m + (0.0 if self.backbone is None else self.backbone.mass_kg)

    @property
    def plate_masses_kg(self) -> tuple[float, ...]:
        """Mass of each plate body, base first (n + 1,) (kg): ``plate_mass_kg`` each, or the
        plate (``plate_material`` density x pi R^2 t) plus half of each adjoining segment's
        parts (:attr:`segment_parts_mass_kg`)."""
        n = self.n_segments
        if self.plate_mass_kg is not None:
            return (float(self.plate_mass_kg),) * (n + 1)
        disc = disc_mass_kg(self.plate_material, self.plate_radius_m, self.plate_thickness_m)
        half = 0.5 * self.segment_parts_mass_kg
        return tuple(disc + half * ((k > 0) + (k < n)) for k in range(n + 1))

    @property
    def contact_eps(self) -> float:
        """The contraction at which neighbouring bulges touch (:func:`.arm_parts.contact_eps`
        of the muscle's table at its largest pressure; inf if they never do)."""
        got = self.__dict__.get("_contact_eps")
        if got is None:
            got = contact_eps(self.force_lookup(), self.muscle_offset_m)
            object.__setattr__(self, "_contact_eps", got)
        return got

    @property
    def pair_min_length_m(self) -> float:
        """Shortest sum of two neighbouring muscles' lengths (m) with ``neighbour_contact``
        'pairs': 2 h_max (1 - contact_eps); 0 otherwise (or when the bulges never meet)."""
        if self.neighbour_contact != "pairs" or not math.isfinite(self.contact_eps):
            return 0.0
        return 2.0 * self.h_max_m * (1.0 - self.contact_eps)

    @property
    def min_length_m(self) -> float:
        """Shortest muscle length the model allows (m): h_max (1 - contact_eps) with
        ``neighbour_contact`` 'stop', else 0."""
        if self.neighbour_contact != "stop" or not math.isfinite(self.contact_eps):
            return 0.0
        return self.h_max_m * (1.0 - self.contact_eps)




def muscle_angles() -> NDArray:
    """Azimuths (rad) of a segment's three muscles about its axis, from the local x axis."""
    return 2.0 * np.pi * np.arange(N_PER_SEGMENT) / N_PER_SEGMENT


def muscle_name(segment: int, i: int) -> str:
    """Name of muscle i of a segment (its tendon and its actuator)."""
    return f"muscle{segment}_{i}"


def contact_name(segment: int, i: int) -> str:
    """Name of the contact tendon of muscles i and i + 1 (mod 3) of a segment
    (``neighbour_contact`` 'pairs')."""
    return f"contact{segment}_{i}"


def arm_curves(table: ForceLookup, config: ArmConfig | None = None,
               resolution: CurveResolution | None = None) -> MuscleCurves:
    """The resampled force curves an arm's bank needs (share them between arms of one design)."""
    h = (config or ArmConfig()).h_max_mm
    return MuscleCurves(table, resolution=resolution or CurveResolution(), h_max_mm=h)


def _set_scalar_or_list(obj, attr: str, value: float) -> None:
    cur = getattr(obj, attr)
    if hasattr(cur, "__len__"):
        v = [0.0] * len(cur)
        v[0] = value
        setattr(obj, attr, v)
    else:
        setattr(obj, attr, value)


def _prm(*vals) -> list[float]:
    p = [0.0] * 10
    p[: len(vals)] = vals
    return p


def build_spec(config: ArmConfig = ArmConfig()) -> mujoco.MjSpec:
    """The arm as an MjSpec (see the module docstring for the model)."""
    c = config
    n, h, t = c.n_segments, c.h_max_m, c.plate_thickness_m
    rho, R = c.muscle_offset_m, c.plate_radius_m
    tc = c.solref_timeconst_s
    masses = c.plate_masses_kg
    l_min = c.min_length_m
    spec = new_spec(f"hpam_arm_{n}", c.timestep_s, c.gravity)

    world = spec.worldbody
    world.add_light(pos=[0.3, -0.3, 0.5], dir=[-0.5, 0.5, -1])
    world.add_geom(name="mount", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.005],
                   pos=[0, 0, 0.5 * t + 0.005], contype=0, conaffinity=0,
                   rgba=[0.5, 0.5, 0.5, 1])
    ang = muscle_angles()
    sites = [[rho * math.cos(a), rho * math.sin(a)] for a in ang]
    parent = world
    for k in range(n + 1):
        if k == 0:
            plate = world.add_body(name="plate0", pos=[0, 0, 0], quat=[0, 1, 0, 0])
        else:
            plate = parent.add_body(name=f"plate{k}", pos=[0, 0, c.pitch_m])
            s = k - 1
            jz = plate.add_joint(name=f"seg{s}_z", type=mujoco.mjtJoint.mjJNT_SLIDE,
                                 axis=[0, 0, 1])
            k_ax = c.axial_spring_n_per_m
            _set_scalar_or_list(jz, "stiffness", k_ax)
            if k_ax > 0:
                jz.springref = c.axial_preload_n / k_ax
            _set_scalar_or_list(jz, "damping", c.axial_damping_ns_per_m)
            for ax, name in (([1, 0, 0], "rx"), ([0, 1, 0], "ry")):
                jh = plate.add_joint(name=f"seg{s}_{name}", type=mujoco.mjtJoint.mjJNT_HINGE,
                                     axis=ax, pos=[0, 0, -0.5 * c.pitch_m])
                _set_scalar_or_list(jh, "stiffness", c.hinge_total_nm_per_rad)
                _set_scalar_or_list(jh, "damping", c.bending_damping_nms_per_rad)
        plate.add_geom(name=f"plate{k}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                       size=[R, 0.5 * t, 0], mass=masses[k], contype=0, conaffinity=0,
                       rgba=[0.2, 0.4, 0.8, 1] if k else [0.3, 0.3, 0.3, 1])
        for i, (x, y) in enumerate(sites):
            if k > 0:
                plate.add_site(name=f"plate{k}_in{i}", pos=[x, y, -0.5 * t])
            if k < n:
                plate.add_site(name=f"plate{k}_out{i}", pos=[x, y, 0.5 * t])
        if k == n:
            plate.add_site(name="tip", pos=[0, 0, 0.5 * t], size=[0.004, 0, 0],
                           rgba=[1, 0.1, 0.1, 1])
            # massless, its inertial frame on its origin (the tip site) stated explicitly, else
            # the compiler puts it elsewhere and xfrc_applied gains a lever
            plate.add_body(name="tip_load", pos=[0, 0, 0.5 * t], explicitinertial=True,
                           mass=0.0, ipos=[0, 0, 0], inertia=[0, 0, 0])
        parent = plate
    for k in range(n):
        for i in range(N_PER_SEGMENT):
            ten = spec.add_tendon(name=muscle_name(k, i), limited=True, range=[l_min, h],
                                  solref_limit=[tc, 1.0], solimp_limit=SOLIMP,
                                  rgba=[0.9, 0.5, 0.2, 0.6], width=0.6 * c.r_m)
            ten.wrap_site(f"plate{k}_out{i}")
            ten.wrap_site(f"plate{k + 1}_in{i}")
    if c.pair_min_length_m > 0.0:
        # neighbour contact: L_i + L_j >= 2 h (1 - contact_eps) for each pair of a segment, a
        # tendon over both paths (the pulley adds the second branch's length), invisible
        for k in range(n):
            for i in range(N_PER_SEGMENT):
                j = (i + 1) % N_PER_SEGMENT
                ten = spec.add_tendon(name=contact_name(k, i), limited=True,
                                      range=[c.pair_min_length_m, 2.5 * h],
                                      solref_limit=[tc, 1.0], solimp_limit=SOLIMP,
                                      rgba=[0, 0, 0, 0], width=1e-4)
                ten.wrap_site(f"plate{k}_out{i}")
                ten.wrap_site(f"plate{k + 1}_in{i}")
                ten.wrap_pulley(1.0)
                ten.wrap_site(f"plate{k}_out{j}")
                ten.wrap_site(f"plate{k + 1}_in{j}")
    for k in range(n):
        for i in range(N_PER_SEGMENT):
            act = spec.add_actuator(name=muscle_name(k, i), target=muscle_name(k, i),
                                    trntype=mujoco.mjtTrn.mjTRN_TENDON)
            act.gainprm = _prm(1.0)
            act.ctrllimited = False
    L = c.length_m
    world.add_camera(name="side", pos=[0.9 * L + 0.3, -1.2 * L - 0.3, -0.4 * L],
                     xyaxes=[0.8, 0.6, 0, 0, 0, 1])
    return spec


def model_spec(config: ArmConfig = ArmConfig(), *, table: ForceLookup | None = None,
               valve_tau_s: float = 0.05) -> mujoco.MjSpec:
    """The arm's MjSpec with its in-engine muscles (:meth:`Arm.engine_spec`): what
    ``models/arm.xml`` holds. ``table``: default ``config.force_lookup()``."""
    curves = arm_curves(table if table is not None else config.force_lookup(), config)
    return Arm.engine_spec(config, curves, valve_tau_s)


def write_mjcf(config: ArmConfig = ArmConfig(), path: str | Path | None = None, *,
               table: ForceLookup | None = None, valve_tau_s: float = 0.05) -> Path:
    """Write :func:`model_spec` as MJCF (default path ``models/arm.xml``). It loads with
    ``mujoco.MjModel.from_xml_path`` once ``hpam_robot`` is imported (which registers the
    plugin); the curves are inside the file."""
    return write_spec(model_spec(config, table=table, valve_tau_s=valve_tau_s),
                      path if path is not None else MODELS_DIR / "arm.xml")


MAX_TIP_FORCE_N = 1e3
"""Largest tip-force component accepted (N)."""

SETTLE_MAX_S = 5.0
"""Default longest settle (s) of :meth:`Arm.settle_static`."""

SETTLE_QVEL_TOL = 1e-6
"""Default rest criterion (m/s or rad/s): every joint speed below it. At the default arm's
post-yield vented stiffness the remaining motion moves the tip by far less than 1 um."""

SETTLE_WINDOW_S = 0.02
"""Settle check interval (s)."""

P_TOL_KPA = 1e-6
"""Chamber pressures within this of their commands (kPa) count as settled."""


@dataclass(frozen=True)
class StaticSettle:
    """The end of :meth:`Arm.settle_static`: ``converged`` (at rest), ``settle_s`` (s run),
    ``qvel_max`` (largest joint speed at the end, m/s or rad/s), ``tip_m`` (tip position, (3,) m)."""

    converged: bool
    settle_s: float
    qvel_max: float
    tip_m: NDArray


@dataclass(frozen=True)
class TipDeflection:
    """A static tip deflection (:meth:`Arm.tip_deflection`), world frame, SI.

    force_n       (3,) N, the tip load
    p_kpa         (n_muscles,) kPa, the commanded (= chamber) pressures
    tip_free_m    (3,) m, the settled tip without the load
    tip_loaded_m  (3,) m, the settled tip with it
    converged     both settles reached rest; ``message`` says otherwise
    settle_s      simulated seconds of both settles
    """

    force_n: NDArray
    p_kpa: NDArray
    tip_free_m: NDArray
    tip_loaded_m: NDArray
    converged: bool
    message: str
    settle_s: float

    @property
    def deflection_m(self) -> NDArray:
        """Tip displacement caused by the load (m), (3,)."""
        return self.tip_loaded_m - self.tip_free_m

    @property
    def along_force_m(self) -> float:
        """Deflection along the load's direction (m); 0 without a load."""
        f = float(np.linalg.norm(self.force_n))
        return 0.0 if f == 0.0 else float(self.deflection_m @ self.force_n) / f

    @property
    def stiffness_n_per_m(self) -> float:
        """Secant tip stiffness |F| / deflection along F (N/m); inf if it did not move."""
        d = self.along_force_m
        return math.inf if d <= 0.0 else float(np.linalg.norm(self.force_n)) / d


def _quat_to_mat(q: NDArray) -> NDArray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, q)
    return out.reshape(3, 3)


class Arm(MuscleRobot):
    """A compiled arm with its muscle bank: the physics controllers, examples and envs drive
    (:class:`~.base.MuscleRobot`: ``Arm(config, table, *, curves, valve_tau_s, actuation)``;
    ``curves``: precomputed :func:`arm_curves`).

    Muscles are numbered ``3 k + i`` (segment k, muscle i at azimuth ``2 pi i / 3``); pressures
    are accepted as shape (3 n,) or (n, 3) arrays in kPa. ``reset(qpos_noise, rng,
    pressure_kpa)``: ``qpos_noise`` in [0, 0.5] adds uniform noise to the joint coordinates:
    slide in [-noise, 0] m times h_max, hinges in [-noise, noise] rad.
    """

    config_class = ArmConfig
    stability_safety = ARM_SAFETY

    build_spec = staticmethod(build_spec)
    make_curves = staticmethod(arm_curves)

    @classmethod
    def muscle_names_of(cls, config: ArmConfig) -> list[str]:
        return [muscle_name(k, i) for k in range(config.n_segments) for i in range(N_PER_SEGMENT)]

    def _bind(self) -> None:
        m, n = self.model, self.config.n_segments
        self.plate_body_ids = np.array([m.body(f"plate{k}").id for k in range(n + 1)])
        self.tip_site_id = m.site("tip").id
        self.tip_load_body_id = m.body("tip_load").id
        self.joint_qpos_adr = np.array(
            [[m.joint(f"seg{k}_{j}").qposadr[0] for j in ("z", "rx", "ry")] for k in range(n)]
        )
        self._base_site_ids = np.array([m.site(f"plate0_out{i}").id
                                        for i in range(N_PER_SEGMENT)])

    # ---- the stability guard -------------------------------------------------------------------
    def _linearised(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """At the relaxed pose (qpos0): the joint-space mass matrix M (nv, nv), the tendons'
        length Jacobians J (n_muscles, nv) (straight tendons between two sites:
        u^T (J_b - J_a), u the unit vector a -> b), and the joint springs' stiffness diagonal
        split into slides and hinges (nv,) each (N/m, N m/rad)."""
        m = self.model
        d = mujoco.MjData(m)  # a scratch copy: the robot's own data stay untouched
        mujoco.mj_forward(m, d)
        nv = m.nv
        M = np.zeros((nv, nv))
        mujoco.mj_fullM(m, d, M)
        J = np.zeros((self.n_muscles, nv))
        ja, jb = np.zeros((3, nv)), np.zeros((3, nv))
        for row, name in enumerate(self.muscle_names):
            k, i = (int(x) for x in name.removeprefix("muscle").split("_"))
            a, b = m.site(f"plate{k}_out{i}").id, m.site(f"plate{k + 1}_in{i}").id
            mujoco.mj_jacSite(m, d, ja, None, a)
            mujoco.mj_jacSite(m, d, jb, None, b)
            u = d.site_xpos[b] - d.site_xpos[a]
            J[row] = (u / np.linalg.norm(u)) @ (jb - ja)
        k_slide, k_hinge = np.zeros(nv), np.zeros(nv)
        for j in range(m.njnt):
            dof = m.jnt_dofadr[j]
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                k_slide[dof] = m.jnt_stiffness[j]
            elif m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                k_hinge[dof] = m.jnt_stiffness[j]
        return M, J, k_slide, k_hinge

    def stability_elements(self) -> list[Element]:
        """The arm's stiff elements (SI), each from the fastest mode of the linearised arm at its
        relaxed pose (:func:`~hpam_robot.actuation.stability.fastest_mode_rad_s`; plates'
        masses and inertias in M):

        - the muscle curve: every tendon a spring |dF/dL| = k_max (at eps_floor and p_max), as
          the valve lets a relaxed muscle feel it
          (:func:`~hpam_robot.actuation.stability.valve_limited_stiffness`) on the effective
          mass k_max / omega^2 of that mode (the segments' axial mode: three muscles in
          parallel on a chain of plates);
        - with the gas model, the trapped gas's spring n P (dF/dp)^2 / V on the same mass, in
          full (the motion compresses the gas at once; the valve does not slow that);
        - the axial return springs (slide joints) and the hinge springs (the vented muscles'
          bending stiffness), each alone;
        - with the gas model, its pressure ODE (explicit Euler: 2 / lambda).

        Joint damping is integrated implicitly and the fiber limits are soft constraints
        (solref, at least 2 timesteps): neither bounds the timestep. The first-order valve is
        integrated exactly (MuJoCo's filterexact): no bound of its own."""
        cv = self.bank.curves
        M, J, k_slide, k_hinge = self._linearised()
        JtJ = J.T @ J
        k = cv.max_stiffness_n_per_m()
        w = fastest_mode_rad_s(k * JtJ, M)
        m_eff = k / w**2
        # with the implicit stiffness (gas model) the muscle's springs are solved implicitly:
        # their elements keep their explicit limits and take the implicit margin
        implicit = self.config.implicit_stiffness > 0 and self.chamber is not None
        mus = muscle_element(k, m_eff, self.pressure_rise_kpa_s(), cv.p_kpa_max)
        out = [Element("muscle curve (implicit)", mus.limit_s, mus.detail,
                       safety=ARM_IMPLICIT_SAFETY) if implicit else mus]
        if self.chamber is not None:
            # the trapped gas is compressed by the motion at once, whatever the valve: not
            # valve-limited (measured: valve-limited, the default gas at 1e-3 s was accepted
            # at 0.78 x its muscle limit and was 59 % off; benchmarks/bench_stability.py)
            kg = self.chamber.gas_spring_n_per_m()
            out.append(Element("gas spring (implicit)" if implicit else "gas spring",
                               spring_limit_s(kg, m_eff),
                               f"trapped gas {kg:.3g} N/m on {m_eff:.3g} kg",
                               safety=ARM_IMPLICIT_SAFETY if implicit else
                               ARM_GAS_SPRING_SAFETY))
        for name, kd, unit in (("axial spring", k_slide, "N/m"),
                               ("hinge springs", k_hinge, "N m/rad")):
            w = fastest_mode_rad_s(np.diag(kd), M)
            if w > 0.0:
                out.append(Element(name, 2.0 / w, f"{float(kd.max()):.3g} {unit}, fastest mode "
                                                  f"{w:.3g} rad/s"))
        if self.chamber is not None:
            out.append(rate_element("gas (valve flow)", self.chamber.rate_bound_per_s()))
        if self.config.limit_timeconst_s:  # fixed: listed (the config refuses tc < 2 dt)
            out.append(constraint_element("constraints", self.config.limit_timeconst_s,
                                          "fiber limits and contact stops: solref "
                                          f"{self.config.limit_timeconst_s:.3g} s"))
        return out

    def _perturb(self, qpos_noise: float, rng: np.random.Generator) -> None:
        _check("qpos_noise", qpos_noise, 0.0, 0.5)
        a = self.joint_qpos_adr
        self.data.qpos[a[:, 0]] = -rng.uniform(0.0, qpos_noise, a.shape[0]) * \
            self.config.h_max_m
        self.data.qpos[a[:, 1:]] = rng.uniform(-qpos_noise, qpos_noise, a[:, 1:].shape)

    # ---- sizes -------------------------------------------------------------------------------
    @property
    def n_segments(self) -> int:
        return self.config.n_segments

    # ---- commands and stepping ---------------------------------------------------------------
    def _flat(self, p_kpa) -> NDArray:
        p = np.asarray(p_kpa, dtype=float)
        if p.shape == (self.n_segments, N_PER_SEGMENT):
            p = p.reshape(-1)
        if p.shape not in ((), (self.n_muscles,)):
            raise ValueError(
                f"p_kpa must have shape ({self.n_muscles},) or ({self.n_segments}, 3) or be a "
                f"scalar, got {p.shape}"
            )
        return p

    def settle(self, p_kpa, duration_s: float = 0.3) -> NDArray:
        """Command ``p_kpa``, run ``duration_s`` seconds, return the tip position (m)."""
        _check("duration_s", duration_s, 0.0, 1e4)
        self.set_pressures(p_kpa)
        self.step(max(1, round(duration_s / self.model.opt.timestep)))
        return self.tip_pos()

    # ---- tip loads and static deflection -----------------------------------------------------
    def apply_tip_force(self, f_n) -> None:
        """Hold a force ``f_n`` (N; (3,), world frame, or a scalar along world +x) at the tip site
        from now on (``apply_tip_force(0)`` removes it); it acts through ``data.xfrc_applied`` of
        the massless ``tip_load`` body, whose origin is the tip site, so it has no lever about
        the tip whatever the tip plate's orientation."""
        f = np.asarray(f_n, dtype=float)
        if f.shape == ():
            f = np.array([float(f), 0.0, 0.0])
        if f.shape != (3,) or not np.all(np.isfinite(f)) or np.any(np.abs(f) > MAX_TIP_FORCE_N):
            raise ValueError(f"f_n must be a finite (3,) force in N or a scalar, each component "
                             f"in [-{MAX_TIP_FORCE_N:g}, {MAX_TIP_FORCE_N:g}] N, got {f_n!r}")
        self.data.xfrc_applied[self.tip_load_body_id] = 0.0
        self.data.xfrc_applied[self.tip_load_body_id, :3] = f

    def apply_payload(self, mass_kg: float) -> None:
        """Hang a payload of ``mass_kg`` (kg, in [0, 10]) at the tip: its weight ``mass_kg *
        gravity`` as a tip force (:meth:`apply_tip_force`; replaces any tip force). Its inertia
        is not added: settled states are exact, transients are those of the bare arm."""
        _check("mass_kg", mass_kg, 0.0, 10.0)
        self.apply_tip_force(float(mass_kg) * np.asarray(self.model.opt.gravity, dtype=float))

    def tip_force_n(self) -> NDArray:
        """The tip force held by :meth:`apply_tip_force` (N), (3,), world frame."""
        return self.data.xfrc_applied[self.tip_load_body_id, :3].copy()

    def settle_static(self, *, max_s: float = SETTLE_MAX_S, qvel_tol: float = SETTLE_QVEL_TOL,
                      window_s: float = SETTLE_WINDOW_S) -> StaticSettle:
        """Run the arm (commands and loads as they are) until it is at rest: every joint speed
        below ``qvel_tol`` (m/s or rad/s) and the chamber pressures within ``P_TOL_KPA`` of their
        commands at the end of a ``window_s`` window, or ``max_s`` seconds have passed (then
        ``converged`` is False). Returns a :class:`StaticSettle`."""
        _check("max_s", max_s, 0.0, 1e3, lo_open=True)
        _check("qvel_tol", qvel_tol, 0.0, 1.0, lo_open=True)
        _check("window_s", window_s, 0.0, max_s, lo_open=True)
        n_win = max(1, round(window_s / self.model.opt.timestep))
        t0 = self.time_s
        while True:
            self.step(n_win)
            speed = float(np.max(np.abs(self.data.qvel)))
            dp = float(np.max(np.abs(self.bank.pressure_kpa - self.bank.command_kpa))) \
                if self.gas is None else 0.0
            done = speed < qvel_tol and dp < P_TOL_KPA
            if done or self.time_s - t0 >= max_s:
                return StaticSettle(converged=done, settle_s=self.time_s - t0,
                                    qvel_max=speed, tip_m=self.tip_pos())

    def tip_deflection(self, f_n=None, *, mass_kg: float | None = None, p_kpa=0.0,
                       max_s: float = SETTLE_MAX_S,
                       qvel_tol: float = SETTLE_QVEL_TOL) -> TipDeflection:
        """Static tip deflection under a tip force ``f_n`` (N, see :meth:`apply_tip_force`) or a
        payload ``mass_kg`` (kg, :meth:`apply_payload`) at pressures ``p_kpa`` (kPa, any shape
        :meth:`set_pressures` takes).

        The arm is reset to rest at ``p_kpa`` (chambers at their commands), settled unloaded
        (:meth:`settle_static`), loaded, and settled again; the arm is left loaded and at rest.
        ``converged`` is False (and ``message`` says which stage) if either settle ran out of
        ``max_s`` seconds.
        """
        if (f_n is None) == (mass_kg is None):
            raise ValueError("give exactly one of f_n (N) and mass_kg (kg)")
        self.reset(pressure_kpa=p_kpa)
        self.apply_tip_force(0.0)
        free = self.settle_static(max_s=max_s, qvel_tol=qvel_tol)
        if f_n is not None:
            self.apply_tip_force(f_n)
        else:
            self.apply_payload(mass_kg)
        loaded = self.settle_static(max_s=max_s, qvel_tol=qvel_tol)
        msg = "settled" if free.converged and loaded.converged else \
            f"not at rest after {max_s:g} s ({'unloaded' if not free.converged else 'loaded'})"
        return TipDeflection(force_n=self.tip_force_n(), p_kpa=self.bank.command_kpa.copy(),
                             tip_free_m=free.tip_m, tip_loaded_m=loaded.tip_m,
                             converged=free.converged and loaded.converged, message=msg,
                             settle_s=free.settle_s + loaded.settle_s)

    # ---- readouts (copies; fresh arrays every call) ---------------------------------------------
    def tip_pos(self) -> NDArray:
        """World position of the tip site (m), (3,)."""
        return self.data.site_xpos[self.tip_site_id].copy()

    def tip_vel(self) -> NDArray:
        """World linear velocity of the tip site (m/s), (3,)."""
        v = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE,
                                 self.tip_site_id, v, 0)
        return v[3:].copy()

    def plate_pos(self) -> NDArray:
        """World positions of the plate centres (m), (n + 1, 3), base first."""
        return self.data.xpos[self.plate_body_ids].copy()

    def plate_quat(self) -> NDArray:
        """World orientations of the plates (w, x, y, z quaternions), (n + 1, 4), base first."""
        return self.data.xquat[self.plate_body_ids].copy()

    def segment_coords(self) -> NDArray:
        """Per segment (extension beyond h_max in m, hinge x angle, hinge y angle in rad),
        (n, 3)."""
        return self.data.qpos[self.joint_qpos_adr].copy()

    def bend_angles_rad(self) -> NDArray:
        """Bending angle of each segment (rad), (n,): the angle between the axes of its plates."""
        xm = self.data.xmat[self.plate_body_ids].reshape(-1, 3, 3)
        z = xm[:, :, 2]
        cosang = np.clip(np.einsum("ij,ij->i", z[:-1], z[1:]), -1.0, 1.0)
        return np.arccos(cosang)

    def bend_direction_rad(self) -> NDArray:
        """Azimuth (rad, in the parent plate's frame, from its x axis) towards which each segment
        bends, (n,); meaningless for an unbent segment."""
        xm = self.data.xmat[self.plate_body_ids].reshape(-1, 3, 3)
        out = np.empty(self.n_segments)
        for k in range(self.n_segments):
            zc = xm[k].T @ xm[k + 1][:, 2]  # child axis in the parent frame
            out[k] = math.atan2(zc[1], zc[0])
        return out

    # ---- the muscles in the arm: bulges, neighbour contact, fibers, air -----------------------
    def bulge_radius_m(self) -> NDArray:
        """Each muscle's bulge radius r_max (m), (n_muscles,), from the curves at its current
        contraction and chamber pressure."""
        return self.bank.curves.evaluate_field(self.bank.eps, self.bank.pressure_kpa, "r_max_m")

    def neighbour_gap_m(self) -> NDArray:
        """Gap between neighbouring bulges of each segment (m), (n_segments, 3): pair j is muscles
        (j, j+1 mod 3), sqrt(3) muscle_offset - (r_j + r_j+1); < 0: the bulges overlap (the
        free-membrane model no longer holds; :attr:`ArmConfig.neighbour_contact`)."""
        r = self.bulge_radius_m().reshape(self.n_segments, N_PER_SEGMENT)
        return SQRT3 * self.config.muscle_offset_m - (r + r[:, _NEXT])

    def at_contact_stop(self, tol_m: float = 1e-5) -> NDArray:
        """Muscles held by the neighbour contact (bool, (n_muscles,)): with 'stop' a length within
        ``tol_m`` of :attr:`ArmConfig.min_length_m`; with 'pairs' a muscle of a pair whose
        length sum is within ``tol_m`` of :attr:`ArmConfig.pair_min_length_m`; all False
        without a contact model."""
        c = self.config
        if c.min_length_m > 0.0:
            return self.bank.lengths_m <= c.min_length_m + tol_m
        if c.pair_min_length_m > 0.0:
            L = self.bank.lengths_m.reshape(self.n_segments, N_PER_SEGMENT)
            held = (L + L[:, _NEXT]) <= c.pair_min_length_m + tol_m  # pair (i, i+1)
            return (held | held[:, _PREV]).reshape(-1)
        return np.zeros(self.n_muscles, dtype=bool)

    def fiber_stress_mpa(self) -> NDArray:
        """Each muscle's largest fiber stress (MPa), (n_muscles,), at its contraction, force and
        chamber pressure (:func:`hpam_robot.actuation.fibers.fiber_stress_mpa`: the table's own
        where it records them, the solver's; else the lid's force-balance estimate)."""
        b = self.bank
        return self._fiber_stress(b.eps, b.force_n, b.pressure_kpa)

    @cached_property
    def _fiber_stress(self) -> FiberStress:
        return FiberStress(self.bank.curves.table, self.config.muscle_design)

    @property
    def fiber_strength_mpa(self) -> float:
        """The fibers' strength (MPa): the table's fiber law's, else
        ``hpam_core.model.fiber.FIBER_STRENGTH_MPA`` (NiTi, SMC-017: 1068 MPa)."""
        return fiber_strength_mpa(self.bank.curves.table)

    def air_mass_kg(self, gas: GasConfig | None = None) -> NDArray:
        """Air in each muscle's chamber and its tube (kg), (n_muscles,): P V / (R_s T) with V the
        gas model's volume (muscle + tube) at the current contraction and chamber pressure (the
        isothermal chamber of :mod:`hpam_robot.actuation.pneumatics`). With the gas model its
        own GasConfig; with the first-order valve the volumes of ``gas`` (default
        ``GasConfig()``: its tube, atmosphere and temperature), which only meter the air."""
        ch = self.chamber
        if ch is None:
            key = gas or GasConfig()
            ch = self.__dict__.get("_meter")
            if ch is None or ch.gas != key:
                ch = ChamberModel(key, self.bank.curves)
                self._meter = ch
        return ch.air_mass_kg(self.bank.eps, self.bank.pressure_kpa)

    def muscle_directions(self) -> NDArray:
        """Unit horizontal vectors (3, 3), world frame, from the arm's axis towards muscles 0, 1, 2
        (the base is fixed, so these are constant): a segment whose muscle i pulls hardest bends
        its tip this way."""
        d = self.data.site_xpos[self._base_site_ids].copy()
        d[:, 2] = 0.0
        return d / np.linalg.norm(d, axis=1, keepdims=True)


__all__ = [
    "ARM_SAFETY",
    "ARM_TIMESTEP_S",
    "ARM_V0_CHANGES",
    "ARM_V2_CHANGES",
    "NEIGHBOUR_CONTACT",
    "N_PER_SEGMENT",
    "Arm",
    "ArmConfig",
    "StaticSettle",
    "TipDeflection",
    "arm_curves",
    "build_spec",
    "contact_name",
    "model_spec",
    "muscle_angles",
    "muscle_name",
    "write_mjcf",
]
