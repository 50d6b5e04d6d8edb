"""Pictures of a design map (matplotlib, ``pip install '.[plot]'``, imported when drawing).

- :func:`plot_plane`: a quantity over (alpha, h/r) as filled contours with labelled contour
  lines, one panel per value of a further axis (e.g. ``t_mm``): the paper's Figs. 10 (eps_max)
  and 11 (expansion) generalised to the whole plane and to t > 0, and the same for the force at
  a chosen contraction (Fig. 12's trend in h/r and alpha, over the plane). A sampled map (Latin
  hypercube: scattered designs) is contoured over its designs' triangulation, with the designs
  as dots; failed solves are crosses, cells no design was put in are not.
- :func:`plot_pareto`: stroke against force of every design, the ones within the size limits
  and their Pareto front.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..drawing.figures import _mpl
from ..infra.atomic import save_figure
from .analysis import plane, stroke_force
from .store import DesignMap

MAX_PANELS = 6  # more values of panel_by than this (a sampled axis): one panel of all designs
LABELS = {
    "eps_max": "maximum contraction eps_max",
    "force_n": "force F (N)",
    "r_max_mm": "r_max at eps_max (mm)",
    "expansion": "expansion (r_max - r) / r at eps_max",
    "volume_mm3": "volume at eps_max (mm^3)",
}


def plot_plane(m: DesignMap, path, quantity: str = "eps_max", *, p_kpa: float,
               eps: float | None = None, panel_by: str | None = "t_mm", levels: int = 12,
               **fixed) -> Path:
    """Write a PNG of ``quantity`` over (alpha, h/r), one panel per value of ``panel_by``
    (None, or more than MAX_PANELS values as in a sample: one panel). Returns the path."""
    Figure = _mpl()
    if panel_by is not None and panel_by not in m.columns:
        raise ValueError(f"panel_by must be a map column, got {panel_by!r}")
    values = [None] if panel_by is None else np.unique(m.columns[panel_by]).tolist()
    if len(values) > MAX_PANELS:  # a sampled axis: every design its own value, one panel
        values, panel_by = [None], None
    planes = [plane(m, quantity, p_kpa=p_kpa, eps=eps,
                    **fixed, **({} if v is None else {panel_by: v})) for v in values]
    fig = Figure(figsize=(4.6 * len(planes), 4.0), layout="constrained")
    axes = fig.subplots(1, len(planes), squeeze=False)[0]
    finite = np.concatenate([pl.z[np.isfinite(pl.z)] for pl in planes])
    if finite.size == 0:
        raise ValueError(f"no converged {quantity} in the map to draw")
    lv = np.linspace(finite.min(), finite.max(), levels + 1)
    cs = None
    for ax, pl in zip(axes, planes):
        cs = _draw_plane(ax, pl, lv) or cs
        ax.set_xlabel("offset angle alpha (deg)")
        ax.set_ylabel("h_max / r")
        ax.set_title(pl.label, fontsize=9)
    if cs is None:
        raise ValueError(f"too few converged {quantity} values to draw contours")
    fig.colorbar(cs, ax=list(axes), label=LABELS[quantity])
    return save_figure(fig, path, dpi=120, format="png")


def _draw_plane(ax, pl, lv):
    """One panel: filled contours with labelled lines over a grid, or over the scattered
    designs of a sample (a Delaunay triangulation, ``tricontourf``, with the designs as dots);
    red crosses only at designs whose solve failed, never at cells no design was put in.
    Returns the filled contour set (None if the panel has too few converged designs)."""
    failed = None
    if pl.is_grid:
        if pl.h_over_r.size < 2 or pl.alpha_deg.size < 2:
            raise ValueError("a contour map needs at least 2 values of h/r and of alpha")
        A, H = np.meshgrid(pl.alpha_deg, pl.h_over_r)
        z = np.ma.masked_invalid(pl.z)
        cs = ax.contourf(A, H, z, levels=lv, cmap="viridis")
        lines = ax.contour(A, H, z, levels=lv[::2], colors="k", linewidths=0.6)
        failed = (A[pl.failed], H[pl.failed])
    else:  # a sample: the designs where they are
        ok = np.isfinite(pl.points_z)
        a, h, z = pl.points_alpha_deg[ok], pl.points_h_over_r[ok], pl.points_z[ok]
        cs = lines = None
        if ok.sum() >= 3 and np.ptp(a) > 0 and np.ptp(h) > 0:
            cs = ax.tricontourf(a, h, z, levels=lv, cmap="viridis")
            lines = ax.tricontour(a, h, z, levels=lv[::2], colors="k", linewidths=0.6)
        ax.scatter(a, h, c=z, cmap="viridis", vmin=lv[0], vmax=lv[-1], s=14,
                   edgecolors="k", linewidths=0.3, label=f"designs ({int(ok.sum())})")
        failed = (pl.points_alpha_deg[~ok], pl.points_h_over_r[~ok])
    if lines is not None:
        ax.clabel(lines, fmt="%.3g", fontsize=7)
    if failed[0].size:
        ax.plot(*failed, "rx", ms=4, label=f"no converged solve ({failed[0].size})")
    if failed[0].size or not pl.is_grid:
        ax.legend(fontsize=7, loc="upper right")
    return cs


def plot_pareto(m: DesignMap, path, *, p_kpa: float, eps: float,
                r_max_limit_mm: float | None = None,
                h_max_limit_mm: float | None = None) -> Path:
    """Write a PNG of stroke (mm) against F at ``eps`` for every design at ``p_kpa``: designs
    outside the size limits faint, inside ones as dots, their Pareto front as a line."""
    Figure = _mpl()
    sf = stroke_force(m, p_kpa=p_kpa, eps=eps, r_max_limit_mm=r_max_limit_mm,
                      h_max_limit_mm=h_max_limit_mm)
    fig = Figure(figsize=(6.0, 4.4), layout="constrained")
    ax = fig.subplots()
    out = ~sf.inside & np.isfinite(sf.force_n)
    ax.plot(sf.stroke_mm[out], sf.force_n[out], ".", color="0.8", ms=3,
            label=f"outside the limits ({int(out.sum())})")
    ax.plot(sf.stroke_mm[sf.inside], sf.force_n[sf.inside], ".", color="tab:blue", ms=4,
            label=f"within the limits ({int(sf.inside.sum())})")
    if sf.front.size:
        ax.plot(sf.stroke_mm[sf.front], sf.force_n[sf.front], "o-", color="tab:red", ms=4,
                label=f"Pareto front ({sf.front.size})")
    lim = []
    if r_max_limit_mm is not None:
        lim.append(f"r_max <= {r_max_limit_mm:g} mm")
    if h_max_limit_mm is not None:
        lim.append(f"h_max <= {h_max_limit_mm:g} mm")
    ax.set_xlabel(f"stroke eps_max h_max at {p_kpa:g} kPa (mm)")
    ax.set_ylabel(f"force at eps = {eps:g}, {p_kpa:g} kPa (N)")
    ax.set_title("stroke against force" + (f" ({', '.join(lim)})" if lim else ""), fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save_figure(fig, path, dpi=120, format="png")


__all__ = ["plot_pareto", "plot_plane"]
