"""Running a gait on a worm, the recorded trajectory, and what it says about locomotion.

:func:`simulate` drives a :class:`~hpam_robot.robots.worm.Worm` with a gait (any object with
``command_kpa(t_s, n)``), holding each command for one control period, and samples the state into
a :class:`Trajectory`. Speed is measured on the centroid of the lids. Slip compares the advance
with a no-slip reference built from the muscles' actual strain history: if the waist of every
anchored muscle (wall force above a threshold) stayed put, the body would move by

    d X_ref = - sum_a N_a d w_a / sum_a N_a      (w_a: waist position in the body frame,
                                                  N_a: wall normal force of anchored muscle a)

(the anchors' mean weighted by their grip: when anchors disagree, the stronger holds), and the
centroid stays put while nothing is anchored (a free body does not move its centre). The
reference advance is the sum of d X_ref plus the change of the centroid in the body frame;
slip = 1 - advance / reference advance.

Units: s, m (mm in printed summaries), N, kPa.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .. import units
from ..robots.worm import Worm


@dataclass(frozen=True)
class Trajectory:
    """Sampled state of a worm run (arrays over samples; tail-to-head order).

    t_s (T,), lid_x_m (T, n+1), eps (T, n), pressure_kpa (T, n), command_kpa (T, n),
    force_n (T, n) muscle forces, wall_force_n (T, n) wall normal force per muscle,
    energy_j (T,), momentum_kg_m_s (T,); ``meta``: run parameters (JSON-able).
    """

    t_s: NDArray
    lid_x_m: NDArray
    eps: NDArray
    pressure_kpa: NDArray
    command_kpa: NDArray
    force_n: NDArray
    wall_force_n: NDArray
    energy_j: NDArray
    momentum_kg_m_s: NDArray
    meta: dict = field(default_factory=dict)

    @property
    def centroid_x_m(self) -> NDArray:
        return self.lid_x_m.mean(axis=1)

    def advance_m(self) -> float:
        """Centroid displacement over the run (m)."""
        c = self.centroid_x_m
        return float(c[-1] - c[0])

    def save(self, path: str | Path) -> Path:
        """Write the arrays (and ``meta`` as JSON) to an .npz file, atomically."""
        import json

        from hpam_core.infra.atomic import atomic_write

        path = Path(path)
        arrays = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "meta"}
        with atomic_write(path) as f:  # never a half-written file
            np.savez_compressed(f, meta_json=np.array(json.dumps(self.meta)), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        import json

        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
        meta = json.loads(str(d.pop("meta_json")))
        return cls(meta=meta, **d)


def simulate(
    worm: Worm,
    gait,
    duration_s: float,
    *,
    control_dt_s: float = 0.01,
    sample_every: int = 1,
    recorder=None,
) -> Trajectory:
    """Run ``gait`` on ``worm`` from its current state for ``duration_s`` (s).

    The command ``gait.command_kpa(t, n)`` is updated every ``control_dt_s`` (s, a whole number of
    physics steps) and the state is sampled every ``sample_every`` control periods.
    ``recorder``: an optional :class:`hpam_robot.recording.SimRecorder`, offered a frame after
    every control period (it logs at its own frame rate).
    """
    dt = worm.model.opt.timestep
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s must be > 0 s, got {duration_s!r}")
    nsub = round(control_dt_s / dt)
    if nsub < 1 or abs(nsub * dt - control_dt_s) > 1e-9 * max(1.0, control_dt_s):
        raise ValueError(
            f"control_dt_s must be a positive multiple of the timestep {dt:g} s, got {control_dt_s}"
        )
    n_ctrl = round(duration_s / control_dt_s)
    n = worm.n
    bank = worm.bank
    rows: dict[str, list] = {k: [] for k in ("t", "x", "e", "p", "c", "f", "w", "E", "P")}

    def sample():
        rows["t"].append(worm.time_s)
        rows["x"].append(worm.lid_x())
        rows["e"].append(bank.eps)
        rows["p"].append(bank.pressure_kpa.copy())
        rows["c"].append(bank.command_kpa.copy())
        rows["f"].append(bank.force_n)
        rows["w"].append(worm.wall_force_n())
        rows["E"].append(worm.energy_j())
        rows["P"].append(worm.momentum_x())

    t0 = worm.time_s
    sample()
    if recorder is not None:
        recorder.maybe_frame(bank.command_kpa)
    for i in range(n_ctrl):
        bank.set_command(np.minimum(gait.command_kpa(worm.time_s - t0, n), bank.curves.p_kpa_max))
        bank.step(nsub)
        if (i + 1) % sample_every == 0:
            sample()
        if recorder is not None:
            recorder.maybe_frame(bank.command_kpa)
    meta = {
        "duration_s": duration_s,
        "control_dt_s": control_dt_s,
        "timestep_s": dt,
        "gait": {k: getattr(gait, k) for k in getattr(gait, "__dataclass_fields__", {})},
        "n_muscles": n,
        "h_max_m": worm.config.h_max_m,
        "lid_thickness_m": worm.config.lid_thickness_m,
        "body_length_m": worm.config.body_length_m,
        "pipe_radius_m": worm.config.pipe_radius_m,
        "friction": worm.config.friction,
        "stroke_max_m": worm.stroke_max_m,
    }
    return Trajectory(
        t_s=np.asarray(rows["t"]),
        lid_x_m=np.asarray(rows["x"]),
        eps=np.asarray(rows["e"]),
        pressure_kpa=np.asarray(rows["p"]),
        command_kpa=np.asarray(rows["c"]),
        force_n=np.asarray(rows["f"]),
        wall_force_n=np.asarray(rows["w"]),
        energy_j=np.asarray(rows["E"]),
        momentum_kg_m_s=np.asarray(rows["P"]),
        meta=meta,
    )


def no_slip_advance_m(traj: Trajectory, *, anchor_threshold_n: float = 1.0) -> float:
    """Centroid advance (m) the muscles' strain history would give without slip (module doc)."""
    h = traj.meta["h_max_m"]
    t_lid = traj.meta["lid_thickness_m"]
    L = (1.0 - traj.eps) * h  # (T, n)
    n = L.shape[1]
    # body frame: lid 0 centre at 0
    lid_rel = np.concatenate([np.zeros((L.shape[0], 1)), np.cumsum(L + t_lid, axis=1)], axis=1)
    waist_rel = lid_rel[:, :n] + 0.5 * t_lid + 0.5 * L
    cen_rel = lid_rel.mean(axis=1)
    grip = np.minimum(traj.wall_force_n[1:], traj.wall_force_n[:-1])  # (T-1, n)
    grip = np.where(grip > anchor_threshold_n, grip, 0.0)
    dw = np.diff(waist_rel, axis=0)
    dc = np.diff(cen_rel)
    wsum = grip.sum(axis=1)
    anchored = wsum > 0.0
    d_origin = np.where(anchored, -(grip * dw).sum(axis=1) / np.where(anchored, wsum, 1.0), -dc)
    return float(np.sum(d_origin + dc))


@dataclass(frozen=True)
class GaitSummary:
    """Locomotion figures of a run: speed (mm/s), advance per cycle (mm, strokes, body lengths),
    slip against the no-slip reference (fraction; nan if the reference is ~0)."""

    advance_mm: float
    speed_mm_s: float
    advance_per_cycle_mm: float
    strokes_per_cycle: float
    body_lengths_per_cycle: float
    reference_advance_mm: float
    slip: float


def summarize(traj: Trajectory, period_s: float) -> GaitSummary:
    """Figures of ``traj`` for a gait of period ``period_s`` (s)."""
    dur = float(traj.t_s[-1] - traj.t_s[0])
    adv = traj.advance_m()
    cyc = dur / period_s
    ref = no_slip_advance_m(traj)
    slip = 1.0 - adv / ref if abs(ref) > 1e-6 else float("nan")
    return GaitSummary(
        advance_mm=units.m_to_mm(adv),
        speed_mm_s=units.m_to_mm(adv / dur),
        advance_per_cycle_mm=units.m_to_mm(adv / cyc),
        strokes_per_cycle=adv / cyc / traj.meta["stroke_max_m"],
        body_lengths_per_cycle=adv / cyc / traj.meta["body_length_m"],
        reference_advance_mm=units.m_to_mm(ref),
        slip=slip,
    )


__all__ = ["GaitSummary", "Trajectory", "no_slip_advance_m", "simulate", "summarize"]
