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
    ``axial_damping_ns_per_m``;
  * the bending stiffness ``bending_stiffness_nm_per_rad`` of each hinge. It stands for the
    bending stiffness of the three unpressurised muscles about the segment's neutral axis. The
    paper's Fig. 18 shows braided straight-fiber muscles bend easily when unpressurised, so the
    default is small: a bend is set by the balance of the three muscle forces (and the tendon
    limits of slack muscles), not by this spring. Damping ``bending_damping_nms_per_rad``.

  When all three muscles of a segment carry the same pressure, their forces balance about the
  axis and the segment only shortens (to where 3 F(eps, p) equals the axial spring plus the weight
  below). With unequal pressures the stronger muscle wins and the segment bends towards it.
- The tip site ``tip`` is at the centre of the tip plate's outer face.
- Nothing collides (the muscles may visually overlap at large bends).

Units: SI (m, kg, s, N, rad); muscle designs in mm (hpam_core); pressures in kPa.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from .._validate import check_range as _check
from ..actuation.bank import CurveResolution, ForceLookup, MuscleCurves
from ._spec import SOLIMP, new_spec, write_spec
from .base import MuscleRobot, RobotConfig

ARM_TIMESTEP_S = 1e-4
"""Default physics timestep (s); see the timestep study in benchmarks/bench_arm.py."""

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"

N_PER_SEGMENT = 3
"""Muscles per segment."""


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
    axial_damping_ns_per_m       axial damping of a segment, in [0, 1e4]
    bending_stiffness_nm_per_rad unpressurised bending stiffness of a segment about each of its
                                 two bending axes (stands for the muscles' own bending stiffness,
                                 small: Fig. 18 of the paper), in [0, 1e4]
    bending_damping_nms_per_rad  bending damping of a segment, in [0, 100]
    timestep_s                   physics timestep, in (0, 0.01]
    limit_timeconst_s            solref time constant of the tendon limits; 0 means 2 * timestep
                                 (the stiffest MuJoCo allows); else in [2 timestep, 1]
    gravity                      (3,) m/s^2 in the world frame (the arm hangs along -z)
    """

    n_segments: int = 4
    muscle_offset_m: float = 0.040
    plate_radius_m: float = 0.065
    plate_thickness_m: float = 0.005
    plate_mass_kg: float = 0.040
    axial_stiffness_n_per_m: float = 20_000.0
    axial_preload_n: float = 10.0
    axial_damping_ns_per_m: float = 40.0
    bending_stiffness_nm_per_rad: float = 0.5
    bending_damping_nms_per_rad: float = 0.2
    timestep_s: float = ARM_TIMESTEP_S

    def __post_init__(self) -> None:
        super().__post_init__()
        r = self.r_m
        _check("n_segments", self.n_segments, 1, 16, integer=True)
        _check("muscle_offset_m", self.muscle_offset_m, r, 4 * r)
        _check("plate_radius_m", self.plate_radius_m, self.muscle_offset_m, 0.5)
        _check("plate_thickness_m", self.plate_thickness_m, 0.0, 0.1, lo_open=True)
        _check("plate_mass_kg", self.plate_mass_kg, 0.0, 10.0, lo_open=True)
        _check("axial_stiffness_n_per_m", self.axial_stiffness_n_per_m, 0.0, 1e6)
        _check("axial_preload_n", self.axial_preload_n, 0.0, 1e4)
        _check("axial_damping_ns_per_m", self.axial_damping_ns_per_m, 0.0, 1e4)
        _check("bending_stiffness_nm_per_rad", self.bending_stiffness_nm_per_rad, 0.0, 1e4)
        _check("bending_damping_nms_per_rad", self.bending_damping_nms_per_rad, 0.0, 100.0)

    # ---- derived (SI) ------------------------------------------------------------------------
    @property
    def n_muscles(self) -> int:
        """3 n_segments."""
        return N_PER_SEGMENT * self.n_segments

    @property
    def pitch_m(self) -> float:
        """Relaxed distance between neighbouring plate centres (m)."""
        return self.h_max_m + self.plate_thickness_m

    @property
    def length_m(self) -> float:
        """Relaxed length from the base plate's centre to the tip site (m)."""
        return self.n_segments * self.pitch_m + 0.5 * self.plate_thickness_m




def muscle_angles() -> NDArray:
    """Azimuths (rad) of a segment's three muscles about its axis, from the local x axis."""
    return 2.0 * np.pi * np.arange(N_PER_SEGMENT) / N_PER_SEGMENT


def muscle_name(segment: int, i: int) -> str:
    """Name of muscle i of a segment (its tendon and its actuator)."""
    return f"muscle{segment}_{i}"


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
            _set_scalar_or_list(jz, "stiffness", c.axial_stiffness_n_per_m)
            if c.axial_stiffness_n_per_m > 0:
                jz.springref = c.axial_preload_n / c.axial_stiffness_n_per_m
            _set_scalar_or_list(jz, "damping", c.axial_damping_ns_per_m)
            for ax, name in (([1, 0, 0], "rx"), ([0, 1, 0], "ry")):
                jh = plate.add_joint(name=f"seg{s}_{name}", type=mujoco.mjtJoint.mjJNT_HINGE,
                                     axis=ax, pos=[0, 0, -0.5 * c.pitch_m])
                _set_scalar_or_list(jh, "stiffness", c.bending_stiffness_nm_per_rad)
                _set_scalar_or_list(jh, "damping", c.bending_damping_nms_per_rad)
        plate.add_geom(name=f"plate{k}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                       size=[R, 0.5 * t, 0], mass=c.plate_mass_kg, contype=0, conaffinity=0,
                       rgba=[0.2, 0.4, 0.8, 1] if k else [0.3, 0.3, 0.3, 1])
        for i, (x, y) in enumerate(sites):
            if k > 0:
                plate.add_site(name=f"plate{k}_in{i}", pos=[x, y, -0.5 * t])
            if k < n:
                plate.add_site(name=f"plate{k}_out{i}", pos=[x, y, 0.5 * t])
        if k == n:
            plate.add_site(name="tip", pos=[0, 0, 0.5 * t], size=[0.004, 0, 0],
                           rgba=[1, 0.1, 0.1, 1])
        parent = plate
    for k in range(n):
        for i in range(N_PER_SEGMENT):
            ten = spec.add_tendon(name=muscle_name(k, i), limited=True, range=[0.0, h],
                                  solref_limit=[tc, 1.0], solimp_limit=SOLIMP,
                                  rgba=[0.9, 0.5, 0.2, 0.6], width=0.6 * c.r_m)
            ten.wrap_site(f"plate{k}_out{i}")
            ten.wrap_site(f"plate{k + 1}_in{i}")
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

    build_spec = staticmethod(build_spec)
    make_curves = staticmethod(arm_curves)

    @classmethod
    def muscle_names_of(cls, config: ArmConfig) -> list[str]:
        return [muscle_name(k, i) for k in range(config.n_segments) for i in range(N_PER_SEGMENT)]

    def _bind(self) -> None:
        m, n = self.model, self.config.n_segments
        self.plate_body_ids = np.array([m.body(f"plate{k}").id for k in range(n + 1)])
        self.tip_site_id = m.site("tip").id
        self.joint_qpos_adr = np.array(
            [[m.joint(f"seg{k}_{j}").qposadr[0] for j in ("z", "rx", "ry")] for k in range(n)]
        )
        self._base_site_ids = np.array([m.site(f"plate0_out{i}").id
                                        for i in range(N_PER_SEGMENT)])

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

    def muscle_directions(self) -> NDArray:
        """Unit horizontal vectors (3, 3), world frame, from the arm's axis towards muscles 0, 1, 2
        (the base is fixed, so these are constant): a segment whose muscle i pulls hardest bends
        its tip this way."""
        d = self.data.site_xpos[self._base_site_ids].copy()
        d[:, 2] = 0.0
        return d / np.linalg.norm(d, axis=1, keepdims=True)


__all__ = [
    "ARM_TIMESTEP_S",
    "N_PER_SEGMENT",
    "Arm",
    "ArmConfig",
    "arm_curves",
    "build_spec",
    "model_spec",
    "muscle_angles",
    "muscle_name",
    "write_mjcf",
]
