"""Steady-state maps of the arm: commanded pressures -> tip position, and the workspace figure.

The reduced control used here gives every segment the same pressure triple ``u = (p0, p1, p2)``
(kPa; muscle i of every segment gets p_i), which bends the arm into a near-constant-curvature arc.
A steady state is reached by holding the pressures for ``settle_s`` seconds (ideal valves are
recommended for maps: ``Arm(valve_tau_s=0)``); successive grid points start from the previous
state, which is harmless because the arm has no friction and no hysteresis.

Units: pressures in kPa, positions in m (figures in mm).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hpam_core.infra.atomic import save_figure

from .. import units
from ..actuation.bank import MuscleCurves
from ..robots.arm import N_PER_SEGMENT, Arm, ArmConfig

DEFAULT_SETTLE_S = 0.3


def shared_pressures(arm: Arm, u_kpa) -> NDArray:
    """The (n, 3) pressure array (kPa) that gives every segment the triple ``u_kpa`` (3,)."""
    u = np.asarray(u_kpa, dtype=float)
    if u.shape != (N_PER_SEGMENT,):
        raise ValueError(f"u_kpa must have shape (3,), got {u.shape}")
    return np.tile(u, (arm.n_segments, 1))


def pressure_grid(n_levels: int, p_kpa_max: float) -> NDArray:
    """All triples of ``n_levels`` equally spaced pressures in [0, p_kpa_max] (kPa),
    shape (n_levels^3, 3)."""
    if isinstance(n_levels, bool) or not isinstance(n_levels, (int, np.integer)) \
            or not 2 <= n_levels <= 30:
        raise ValueError(f"n_levels must be an integer in [2, 30], got {n_levels!r}")
    lv = np.linspace(0.0, p_kpa_max, n_levels)
    return np.array(list(itertools.product(lv, repeat=N_PER_SEGMENT)))


def steady_tips(arm: Arm, u_kpa, settle_s: float = DEFAULT_SETTLE_S, *,
                full: bool = False) -> NDArray:
    """Steady tip positions (m), shape (N, 3), for pressure rows ``u_kpa``.

    Rows of shape (3,) are shared triples (see :func:`shared_pressures`); rows of shape (3 n,)
    are full per-muscle commands (set ``full=True``). The arm is reset first.
    """
    u = np.atleast_2d(np.asarray(u_kpa, dtype=float))
    arm.reset()
    out = np.empty((u.shape[0], 3))
    for j, row in enumerate(u):
        p = row if full else shared_pressures(arm, row)
        out[j] = arm.settle(p, settle_s)
    return out


def plot_workspace(
    out_png: str | Path,
    config: ArmConfig | None = None,
    *,
    curves: MuscleCurves | None = None,
    n_levels: int = 6,
    settle_s: float = DEFAULT_SETTLE_S,
    single_segment_levels: int = 11,
) -> dict:
    """Draw the tip workspace of the arm (PNG) from a grid of steady pressures.

    Left: top view (world x, y) of the steady tips for every shared triple of ``n_levels``
    pressures per muscle (colour: the common pressure min(u), the antagonistic co-contraction).
    Right: side view (x, z), with the tips of the arm when only segment 0 is driven (one
    muscle's pressure swept over ``single_segment_levels`` values) for scale. Returns the data
    (``u_kpa``, ``tips_m``, ``path``).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover
        raise ImportError("plot_workspace needs matplotlib: pip install '.[plot]' from a checkout") from e
    cfg = config or ArmConfig()
    arm = Arm(cfg, curves=curves, valve_tau_s=0.0)
    u = pressure_grid(n_levels, arm.p_kpa_max)
    tips = steady_tips(arm, u, settle_s)
    mm = units.m_to_mm(tips)
    # segment 0 alone, one muscle at a time
    seg = []
    for i in range(N_PER_SEGMENT):
        rows = []
        for p in np.linspace(0.0, arm.p_kpa_max, single_segment_levels):
            P = np.zeros((cfg.n_segments, N_PER_SEGMENT))
            P[0, i] = p
            rows.append(P.reshape(-1))
        seg.append(units.m_to_mm(steady_tips(arm, np.array(rows), settle_s, full=True)))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5.2), layout="constrained",
                                 width_ratios=[1, 1.3])
    c = u.min(axis=1)
    sc = a1.scatter(mm[:, 0], mm[:, 1], c=c, s=14, cmap="viridis")
    a2.scatter(mm[:, 0], mm[:, 2], c=c, s=14, cmap="viridis")
    dirs = arm.muscle_directions()
    reach = float(np.hypot(mm[:, 0], mm[:, 1]).max())
    for i in range(N_PER_SEGMENT):
        a1.plot(*(seg[i][:, :2].T), "r.-", lw=0.8, ms=3, label="segment 0 only" if i == 0 else None)
        a2.plot(seg[i][:, 0], seg[i][:, 2], "r.-", lw=0.8, ms=3)
        a1.annotate(f"muscle {i}", xy=1.15 * reach * dirs[i, :2], ha="center", va="center",
                    fontsize=8, color="r")
    a1.set_aspect("equal")
    a1.set_xlim(-1.3 * reach, 1.3 * reach)
    a1.set_ylim(-1.3 * reach, 1.3 * reach)
    a1.set_xlabel("x (mm)")
    a1.set_ylabel("y (mm)")
    a1.set_title("top view")
    a1.legend(loc="lower left", fontsize=8)
    a2.set_aspect("equal", adjustable="datalim")
    a2.set_xlabel("x (mm)")
    a2.set_ylabel("z (mm)")
    a2.set_title("side view (base at z = 0)")
    fig.colorbar(sc, ax=[a1, a2], label="common pressure min(p0, p1, p2) (kPa)", shrink=0.7)
    fig.suptitle(
        f"h-PAM arm, {cfg.n_segments} segments: steady tip workspace, "
        f"{n_levels}^3 shared pressure triples in [0, {arm.p_kpa_max:g}] kPa"
    )
    out_png = save_figure(fig, out_png, dpi=120)
    plt.close(fig)
    return {"u_kpa": u, "tips_m": tips, "path": out_png}


__all__ = ["DEFAULT_SETTLE_S", "plot_workspace", "pressure_grid", "shared_pressures",
           "steady_tips"]


def plot_workspace_cli(out_dir: Path) -> Path:
    """``hpam plot workspace``: the default arm's workspace as ``out_dir/workspace.png``."""
    out = Path(out_dir) / "workspace.png"
    plot_workspace(out)
    return out
