"""Tip stiffness of the arm against pressure: settled deflections, the static linearisation and
the force table's slope, with the plot ``hpam plot stiffness``.

Three routes to the same stiffness, for a lateral tip force on the straight arm at a common
pressure p in every muscle:

- **settled**: :meth:`hpam_robot.robots.arm.Arm.tip_deflection` (the arm run to rest with the
  force on, then F / deflection): the reference, valid for any load;
- **linearised**: :func:`tip_compliance_linear`, the static stiffness matrix K = -dQ/dq of the
  generalized forces (springs, muscles at their current chamber pressures, gravity) by central
  differences at the settled unloaded state, and the tip compliance J K^-1 J^T. Valid for small
  loads when no constraint is active (pressurised: every muscle shorter than h_max);
- **table slope**: :func:`antagonistic_bending_nm_per_rad`: where the pressurised stiffness comes
  from. Each muscle is a spring k = -dF/deps / h_max (the force table's slope at its contraction),
  three at 120 deg give a segment 1.5 k rho^2 (rho: ``muscle_offset_m``), and the hinge springs add
  to it; :func:`chain_compliance_estimate` puts the segments in series with their levers to the
  tip (no gravity, no geometric terms: an estimate).

Vented, the muscles carry no force and the settled route is the only one: the arm is held
straight by its weight up to a small yield moment, then pivots about its taut convex-side
muscles against the axial spring (:mod:`hpam_robot.robots.arm`).

Units: SI (N, m, N/m, N m/rad), pressures in kPa.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from hpam_core.infra.atomic import save_figure

from ..robots.arm import Arm, ArmConfig, TipDeflection

FD_STEP = 1e-7
"""Central-difference step of :func:`static_stiffness_matrix` (m or rad): the muscle curves are
bilinear in eps (cells of about 1e-3 in eps, 5e-5 m), so the step stays inside one cell."""

DIRECTIONS = {"+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0)}
"""Lateral tip-force directions of the tables (world frame): +x pulls the tip towards muscle 0
(the segments pivot about muscles 1 and 2, lever muscle_offset / 2: the softest vented
direction), -x away from it (pivot about muscle 0, lever muscle_offset: the stiffest), +y
between."""


def _static_q(arm: Arm) -> NDArray:
    """Generalized forces at qvel = 0: passive + actuator - bias (gravity), (nv,)."""
    mujoco.mj_forward(arm.model, arm.data)  # tendon lengths at the new pose
    arm.bank.apply()  # muscle forces from them (the numpy bank writes the controls)
    mujoco.mj_forward(arm.model, arm.data)
    d = arm.data
    return d.qfrc_passive + d.qfrc_actuator - d.qfrc_bias


def static_stiffness_matrix(arm: Arm, step: float = FD_STEP) -> NDArray:
    """K = -dQ/dq (nv, nv) of the arm's static generalized forces at its current pose, pressures
    held (central differences of ``step``). ValueError if a constraint (a muscle at its fiber
    limit) is active, or the arm is moving: the linearisation would not hold."""
    m, d = arm.model, arm.data
    if np.max(np.abs(d.qvel)) > 1e-4:
        raise ValueError("static_stiffness_matrix: the arm is moving (settle it first)")
    q0, v0 = d.qpos.copy(), d.qvel.copy()
    mujoco.mj_forward(m, d)
    if d.nefc:
        raise ValueError(f"static_stiffness_matrix: {d.nefc} constraint rows are active (a muscle "
                         f"at its fiber limit): settle at a pressure where every muscle contracts")
    K = np.empty((m.nv, m.nv))
    d.qvel[:] = 0.0
    for j in range(m.nv):
        d.qpos[:] = q0
        d.qpos[j] += step
        qp = _static_q(arm)
        d.qpos[j] -= 2 * step
        qm = _static_q(arm)
        K[:, j] = -(qp - qm) / (2 * step)
    d.qpos[:], d.qvel[:] = q0, v0
    _static_q(arm)
    return 0.5 * (K + K.T)


def tip_compliance_linear(arm: Arm) -> NDArray:
    """Tip compliance (m/N), (3, 3), world frame: J K^-1 J^T with K from
    :func:`static_stiffness_matrix` and J the tip site's translational Jacobian."""
    K = static_stiffness_matrix(arm)
    jac = np.zeros((3, arm.model.nv))
    mujoco.mj_jacSite(arm.model, arm.data, jac, None, arm.tip_site_id)
    return jac @ np.linalg.solve(K, jac.T)


def muscle_stiffness_n_per_m(arm: Arm) -> NDArray:
    """Each muscle's axial stiffness k = -dF/dL = -dF/deps / h_max (N/m), (n_muscles,), from the
    curves' slope at its current contraction and chamber pressure (central differences)."""
    cv, eps, p = arm.bank.curves, arm.bank.eps, arm.bank.pressure_kpa
    de = 1e-4
    slope = (cv.force_n(eps + de, p) - cv.force_n(eps - de, p)) / (2 * de)
    return -slope / arm.config.h_max_m


def antagonistic_bending_nm_per_rad(arm: Arm) -> NDArray:
    """Bending stiffness of each segment (N m/rad), (n_segments,): the three muscles' springs
    about the axis, sum k_i rho^2 cos^2(phi_i) = 1.5 k rho^2 for equal k, plus the hinge (the
    vented muscles' own bending and the backbone's)."""
    k = muscle_stiffness_n_per_m(arm).reshape(arm.n_segments, 3)
    rho = arm.config.muscle_offset_m
    return 0.5 * rho**2 * k.sum(axis=1) + arm.config.hinge_total_nm_per_rad


def chain_compliance_estimate(arm: Arm) -> float:
    """Lateral tip compliance (m/N) of the straight arm from :func:`antagonistic_bending_nm_per_rad`:
    sum over segments of lever^2 / K, the lever from a segment's hinge to the tip."""
    K = antagonistic_bending_nm_per_rad(arm)
    m, d = arm.model, arm.data
    tip = d.site_xpos[arm.tip_site_id]
    lever = np.empty(arm.n_segments)
    for k in range(arm.n_segments):
        jid = m.joint(f"seg{k}_rx").id
        lever[k] = np.linalg.norm(tip - d.xanchor[jid])
    return float(np.sum(lever**2 / K))


def component_forces(arm: Arm) -> dict[str, NDArray]:
    """The generalized forces (nv,) of each stated component of the arm at its current state
    (after a step or ``mj_forward``; qvel ~ 0 for a static reading):

    - ``axial spring (assumed)`` and ``backbone axial``: the slide joints' springs, split in
      proportion to ``axial_stiffness_n_per_m`` and the backbone's rate (both linear springs on
      the same joint);
    - ``muscles' own bending`` and ``backbone bending``: the hinge springs, split likewise;
    - ``muscles (pull)``: the muscle forces (the actuators);
    - ``gravity``: -qfrc_bias (gravity alone at rest);
    - ``fiber limits`` and ``contact stops``: the tendon limits at h_max and the neighbour
      contact (the pairs' contact tendons, or the per-muscle stop at
      :attr:`~hpam_robot.robots.arm.ArmConfig.min_length_m`), from their constraint rows;
    - ``damping``: the joint dampers (0 at rest; the settle's residual).

    Their sum is M qacc (0 at rest)."""
    m, d, c = arm.model, arm.data, arm.config
    slide = np.zeros(m.nv, dtype=bool)
    for j in range(m.njnt):
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
            slide[m.jnt_dofadr[j]] = True
    k_ax, k_bb = c.axial_stiffness_n_per_m, c.axial_spring_n_per_m - c.axial_stiffness_n_per_m
    h_mu, h_bb = c.hinge_stiffness_nm_per_rad, c.backbone_bending_nm_per_rad
    spring = d.qfrc_spring.copy()
    out: dict[str, NDArray] = {}
    ax = np.where(slide, spring, 0.0)
    hi = np.where(slide, 0.0, spring)
    out["axial spring (assumed)"] = ax * (k_ax / (k_ax + k_bb) if k_ax + k_bb > 0 else 0.0)
    out["backbone axial"] = ax - out["axial spring (assumed)"]
    out["muscles' own bending"] = hi * (h_mu / (h_mu + h_bb) if h_mu + h_bb > 0 else 0.0)
    out["backbone bending"] = hi - out["muscles' own bending"]
    out["muscles (pull)"] = d.qfrc_actuator.copy()
    out["gravity"] = -d.qfrc_bias.copy()
    lower = np.zeros(d.nefc)
    upper = np.zeros(d.nefc)
    lmin = c.min_length_m
    muscles = {int(t) for t in arm.bank.tendon_ids}
    for r in range(d.nefc):
        if d.efc_type[r] != mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON:
            continue
        t = int(d.efc_id[r])
        # a pair's contact tendon, or a muscle at the contact stop: contact; else its fibers
        short = t not in muscles or (lmin > 0.0 and d.ten_length[t] < 0.5 * (lmin + c.h_max_m))
        (lower if short else upper)[r] = d.efc_force[r]
    for name, f in (("fiber limits", upper), ("contact stops", lower)):
        q = np.zeros(m.nv)
        if d.nefc:
            mujoco.mj_mulJacTVec(m, d, q, f)
        out[name] = q
    out["damping"] = d.qfrc_damper.copy()
    return out


@dataclass(frozen=True)
class StiffnessShares:
    """A tip deflection split into what each component carries (:func:`stiffness_shares`).

    result      the settled :class:`TipDeflection`
    work_j      {component: -dQ_i . dq} (J): the work each component's force change does against
                the deflection dq (joint coordinates, loaded - unloaded); positive: it resists
    load_work_j Q_ext . dq (J), the load's (J^T F at the loaded state)
    """

    result: TipDeflection
    work_j: dict
    load_work_j: float

    @property
    def shares(self) -> dict:
        """{component: fraction of the tip stiffness}; they sum to 1 when the two states are at
        rest (force balance), up to the deflection's second order."""
        return {k: v / self.load_work_j for k, v in self.work_j.items()}

    @property
    def stiffness_n_per_m(self) -> dict:
        """{component: share x the secant tip stiffness (N/m)}."""
        k = self.result.stiffness_n_per_m
        return {n: s * k for n, s in self.shares.items()}


def stiffness_shares(arm: Arm, f_n, *, p_kpa=0.0, max_s: float = 5.0) -> StiffnessShares:
    """Settle ``arm`` at ``p_kpa`` unloaded, then loaded by the tip force ``f_n`` (N, as
    :meth:`~hpam_robot.robots.arm.Arm.tip_deflection`), and split the secant stiffness among the
    components of :func:`component_forces`: each component's change of generalized force between
    the two rest states, dotted with the joint displacement, against the load's work. At rest
    sum_i Q_i = 0 unloaded and sum_i Q_i + J^T F = 0 loaded, so the shares sum to 1 (to the
    deflection's second order: J is taken at the loaded state)."""
    arm.reset(pressure_kpa=p_kpa)
    arm.apply_tip_force(0.0)
    free = arm.settle_static(max_s=max_s)
    q0 = arm.data.qpos.copy()
    c0 = component_forces(arm)
    arm.apply_tip_force(f_n)
    loaded = arm.settle_static(max_s=max_s)
    mujoco.mj_forward(arm.model, arm.data)
    dq = arm.data.qpos - q0
    c1 = component_forces(arm)
    jac = np.zeros((3, arm.model.nv))
    mujoco.mj_jacSite(arm.model, arm.data, jac, None, arm.tip_site_id)
    load_work = float((jac.T @ arm.tip_force_n()) @ dq)
    work = {k: float(-(c1[k] - c0[k]) @ dq) for k in c0}
    ok = free.converged and loaded.converged
    res = TipDeflection(force_n=arm.tip_force_n(), p_kpa=arm.bank.command_kpa.copy(),
                        tip_free_m=free.tip_m, tip_loaded_m=loaded.tip_m, converged=ok,
                        message="settled" if ok else f"not at rest after {max_s:g} s",
                        settle_s=free.settle_s + loaded.settle_s)
    return StiffnessShares(res, work, load_work)


@dataclass(frozen=True)
class StiffnessRow:
    """One row of :func:`tip_stiffness_table`: pressure (kPa, every muscle), force (N), direction
    name (:data:`DIRECTIONS`) and the settled :class:`TipDeflection`."""

    p_kpa: float
    force_n: float
    direction: str
    result: TipDeflection

    @property
    def deflection_mm(self) -> float:
        """Deflection along the force (mm)."""
        return 1e3 * self.result.along_force_m

    @property
    def stiffness_n_per_mm(self) -> float:
        """Secant stiffness F / deflection (N/mm)."""
        return 1e-3 * self.result.stiffness_n_per_m


def tip_stiffness_table(arm: Arm, pressures_kpa, forces_n, directions=("+x",)
                        ) -> list[StiffnessRow]:
    """Settled lateral tip deflections for every (pressure, force, direction): a list of
    :class:`StiffnessRow`. Raises RuntimeError if a settle does not reach rest."""
    rows = []
    for p in pressures_kpa:
        for name in directions:
            if name not in DIRECTIONS:
                raise ValueError(f"directions: {name!r} is not one of {list(DIRECTIONS)}")
            for f in forces_n:
                r = arm.tip_deflection(float(f) * np.asarray(DIRECTIONS[name]), p_kpa=float(p))
                if not r.converged:
                    raise RuntimeError(f"tip_deflection at {p} kPa, {f} N {name}: {r.message}")
                rows.append(StiffnessRow(float(p), float(f), name, r))
    return rows


def plot_tip_stiffness(out_png: str | Path, config: ArmConfig | None = None, *,
                       pressures_kpa=None, forces_n=(1.0, 5.0),
                       directions=("+x", "-x")) -> dict:
    """Tip stiffness (F / deflection, N/mm) against the common pressure for each force and
    direction, and the deflection itself (PNG). Returns the rows and the path."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover
        raise ImportError("plot_tip_stiffness needs matplotlib: pip install '.[plot]' from a checkout") from e
    arm = Arm(config or ArmConfig())
    ps = np.linspace(0.0, arm.p_kpa_max, 11) if pressures_kpa is None else pressures_kpa
    rows = tip_stiffness_table(arm, ps, forces_n, directions)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
    for name in directions:
        for f in forces_n:
            sel = [r for r in rows if r.direction == name and r.force_n == f]
            x = [r.p_kpa for r in sel]
            a1.plot(x, [r.stiffness_n_per_mm for r in sel], "o-", ms=3, label=f"{f:g} N, {name}")
            a2.plot(x, [r.deflection_mm for r in sel], "o-", ms=3, label=f"{f:g} N, {name}")
    a1.set_xlabel("pressure in every muscle (kPa)")
    a1.set_ylabel("tip stiffness F / deflection (N/mm)")
    a1.set_title("lateral tip stiffness")
    a2.set_xlabel("pressure in every muscle (kPa)")
    a2.set_ylabel("tip deflection along F (mm)")
    a2.set_yscale("log")
    a2.set_title("settled tip deflection")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    c = arm.config
    fig.suptitle(f"h-PAM arm, {c.n_segments} segments: vented soft, pressurised stiffer "
                 f"(axial spring {c.axial_stiffness_n_per_m:g} N/m, preload "
                 f"{c.axial_preload_n:g} N)")
    out_png = save_figure(fig, out_png, dpi=120)
    plt.close(fig)
    return {"rows": rows, "path": out_png}


def plot_tip_stiffness_cli(out_dir: Path) -> Path:
    """``hpam plot stiffness``: the default arm's tip stiffness as ``out_dir/stiffness.png``."""
    out = Path(out_dir) / "stiffness.png"
    plot_tip_stiffness(out)
    return out


__all__ = [
    "DIRECTIONS",
    "FD_STEP",
    "StiffnessRow",
    "StiffnessShares",
    "antagonistic_bending_nm_per_rad",
    "chain_compliance_estimate",
    "component_forces",
    "muscle_stiffness_n_per_m",
    "plot_tip_stiffness",
    "plot_tip_stiffness_cli",
    "static_stiffness_matrix",
    "stiffness_shares",
    "tip_compliance_linear",
    "tip_stiffness_table",
]
