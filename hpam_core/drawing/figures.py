"""The paper's simulated figures, recomputed: Figs. 10, 11, 12 (r = 10 mm, t = 0) and the simulated
curves of Figs. 15-16 (the Table 1 prototype, r = 25, h_max = 50, t = 1 mm).

Data functions return plain numpy arrays and need only hpam_core; ``plot_*`` functions need
matplotlib (``pip install '.[plot]'`` from a checkout), imported only when a figure is drawn (the Agg canvas,
no pyplot state, so this works headless and inside other programs).

- Fig. 10: maximum contraction eps_max against the offset angle alpha, one curve per h/r.
- Fig. 11: expansion ratio (r_max - r) / r at maximum contraction against alpha, per h/r.
- Fig. 12: contraction force F against eps at p = 1 kPa, (a) per h/r at one alpha, (b) per alpha
  at one h/r.
- Figs. 15, 16: F against eps of the prototype (alpha = 60, 90 deg) at several pressures up to
  50 kPa; the paper's measured 50 kPa values (184 N initial force, 15.1 % contraction, for
  alpha = 60 deg) are drawn as markers.

The r = 10 mm designs are :func:`hpam_core.model.design.paper_design` (t = 0, N = 30) with fiber
bending off (``FIG_DESIGN_KW``): the paper gives no pressure for Figs. 10-11, i.e. their shapes do
not depend on p, which holds for t = 0 only without bending; with the default fibers on, bending
dominates at 1 kPa for r = 10 mm muscles (e.g. eps_max 0.9 % instead of ~13 % at h/r = 1,
alpha = 0). Pass ``fiber_bending=True`` to the data functions to see that.

The prototype of Figs. 15-16 (t = 1 mm, so the rubber counts) is computed with the paper's own
meridional stretch, eq. (12) (``PROTOTYPE_STRETCH = "paper"``), as the paper computed it; the
library's default arc-length measure gives eps_max 0.2258 instead of 0.2217 at 50 kPa.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..continuation.sweep import sweep
from ..infra.atomic import save_figure
from ..infra.text import format_table
from ..model.design import MuscleDesign, paper_design, preset
from ..solver import ConvergenceError, solve

H_OVER_R = (1.0, 2.0, 3.0, 4.0, 5.0)
ALPHAS_DEG = tuple(float(a) for a in range(0, 166, 15))
FIG12_P_KPA = 1.0
FIG12_ALPHA_DEG = 60.0
FIG12_H_OVER_R = 3.0
FIG12_ALPHAS_DEG = (0.0, 30.0, 60.0, 90.0, 120.0, 150.0)
PROTOTYPE_PRESSURES_KPA = (10.0, 20.0, 30.0, 40.0, 50.0)
# the paper's measurements of the alpha = 60 deg prototype at 50 kPa (section IV-A)
MEASURED_A60_50KPA = {"initial_force_n": 184.0, "eps_max": 0.151, "ratio_to_simulated": 0.75}

FIG_DESIGN_KW = {"fiber_bending": False}

FIGURES = ("fig10", "fig11", "fig12", "fig15", "fig16")
MATPLOTLIB_HINT = ("the figures need matplotlib: pip install '.[plot]' from a checkout (or pip "
                   "install matplotlib)")


def _mpl():
    """matplotlib's Figure class (lazy import, with an install hint)."""
    try:
        from matplotlib.figure import Figure
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError(MATPLOTLIB_HINT) from None
    return Figure


def _fractions(n: int) -> np.ndarray:
    """n fractions of eps_max, dense near 0 where F changes fast: (i / n)^2."""
    return (np.arange(1, n + 1) / n) ** 2


# ---------------------------------------------------------------------------------------------
# Data
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ContractionMap:
    """Maximum contraction over (h/r, alpha): arrays (n_h, n_alpha), NaN where the solve failed."""

    h_over_r: np.ndarray
    alpha_deg: np.ndarray
    eps_max: np.ndarray
    expansion: np.ndarray
    r_max_mm: np.ndarray
    p_kpa: float
    failures: tuple[str, ...]


def _max_contraction(args):
    h, a, r_mm, p_kpa, kw = args
    d = paper_design(h, a, r_mm=r_mm, **{**FIG_DESIGN_KW, **kw})
    res = solve(d, p_kpa)
    if not res.success:
        return None, f"h/r={h:g} alpha={a:g}: {res.message}"
    return (res.eps, res.expansion, res.r_max_mm), None


def contraction_map(
    h_over_r: Sequence[float] = H_OVER_R,
    alpha_deg: Sequence[float] = ALPHAS_DEG,
    *,
    r_mm: float = 10.0,
    p_kpa: float = FIG12_P_KPA,
    executor=None,
    **design_kw,
) -> ContractionMap:
    """Data of Figs. 10 and 11: eps_max and (r_max - r)/r at maximum contraction of
    ``paper_design(h/r, alpha, r_mm)``. ``executor``: optional concurrent.futures.Executor."""
    h = np.asarray(h_over_r, dtype=float)
    a = np.asarray(alpha_deg, dtype=float)
    jobs = [(float(hh), float(aa), r_mm, p_kpa, design_kw) for hh in h for aa in a]
    results = list(executor.map(_max_contraction, jobs)) if executor else map(_max_contraction, jobs)
    eps = np.full(len(jobs), np.nan)
    exp = np.full(len(jobs), np.nan)
    rmax = np.full(len(jobs), np.nan)
    failures = []
    for k, (val, err) in enumerate(results):
        if val is None:
            failures.append(err)
        else:
            eps[k], exp[k], rmax[k] = val
    shape = (h.size, a.size)
    return ContractionMap(h, a, eps.reshape(shape), exp.reshape(shape), rmax.reshape(shape),
                          float(p_kpa), tuple(failures))


@dataclass(frozen=True)
class ForceCurve:
    """F(eps) of one design at one pressure: eps (n,), force_n (n,), r_max_mm (n,)."""

    label: str
    design: MuscleDesign
    p_kpa: float
    eps: np.ndarray
    force_n: np.ndarray
    r_max_mm: np.ndarray
    eps_max: float


def _curve(args):
    label, design, p_kpa, n = args
    try:
        s = sweep(design, p_kpa, fractions=_fractions(n))
    except ConvergenceError as exc:
        return None, f"{label}: {exc}"
    return ForceCurve(label, design, p_kpa, s.eps, s.force_n, s.r_max_mm, s.eps_max), None


def force_curves(cases: Sequence[tuple[str, MuscleDesign, float]], n: int = 40, executor=None):
    """Sweeps for (label, design, p_kpa) cases. Returns (curves, failures)."""
    jobs = [(lab, d, p, n) for lab, d, p in cases]
    results = list(executor.map(_curve, jobs)) if executor else [_curve(j) for j in jobs]
    curves = [c for c, _ in results if c is not None]
    failures = tuple(e for _, e in results if e is not None)
    return curves, failures


def fig12_cases(p_kpa: float = FIG12_P_KPA, r_mm: float = 10.0, **design_kw):
    """(panel a) h/r = 1..5 at alpha = 60 deg; (panel b) alpha = 0..150 deg at h/r = 3."""
    kw = {**FIG_DESIGN_KW, **design_kw}
    a = [(f"h/r = {h:g}", paper_design(h, FIG12_ALPHA_DEG, r_mm=r_mm, **kw), p_kpa)
         for h in H_OVER_R]
    b = [(f"alpha = {al:g} deg", paper_design(FIG12_H_OVER_R, al, r_mm=r_mm, **kw), p_kpa)
         for al in FIG12_ALPHAS_DEG]
    return a, b


PROTOTYPE_STRETCH = "paper"


def prototype_design(alpha_deg: float, stretch: str = PROTOTYPE_STRETCH):
    """The Table 1 prototype (r = 25, h_max = 50, t = 1, N = 30) with the paper's eq. (12)."""
    return preset("table1-a60").with_(alpha_deg=float(alpha_deg), stretch=stretch)


def prototype_cases(alpha_deg: float, pressures: Sequence[float] = PROTOTYPE_PRESSURES_KPA):
    """The Table 1 prototype (r = 25, h_max = 50, t = 1, N = 30) at several pressures."""
    d = prototype_design(alpha_deg)
    return [(f"{p:g} kPa", d, float(p)) for p in pressures]


def prototype_comparison(alphas_deg: Sequence[float] = (60.0, 90.0), p_kpa: float = 50.0,
                         eps_initial: Sequence[float] = (0.005, 0.01, 0.02)) -> list[dict]:
    """Simulated eps_max and 'initial' force (F at small eps: the model's F is infinite at
    eps = 0) of the prototype at ``p_kpa``, beside the paper's measurements (alpha = 60 deg)."""
    rows = []
    for a in alphas_deg:
        d = prototype_design(a)
        em = solve(d, p_kpa)
        F = {e: solve(d, p_kpa, eps=e).force_n for e in eps_initial}
        row = {"alpha_deg": float(a), "p_kpa": p_kpa, "eps_max": em.eps, "r_max_mm": em.r_max_mm,
               "force_n": F}
        if a == 60.0 and p_kpa == 50.0:
            m = MEASURED_A60_50KPA
            row["measured_eps_max"] = m["eps_max"]
            row["measured_initial_force_n"] = m["initial_force_n"]
            row["measured_over_simulated_eps"] = m["eps_max"] / em.eps
        rows.append(row)
    return rows


def format_prototype_comparison(rows: list[dict]) -> str:
    eps_keys = sorted(rows[0]["force_n"])
    headers = ["alpha_deg", "eps_max_sim", "eps_max_meas", "meas/sim"]
    headers += [f"F(eps={e:g})_N" for e in eps_keys] + ["F0_meas_N"]
    body = []
    for r in rows:
        body.append([r["alpha_deg"], r["eps_max"], r.get("measured_eps_max", "-"),
                     r.get("measured_over_simulated_eps", "-")]
                    + [r["force_n"][e] for e in eps_keys] + [r.get("measured_initial_force_n", "-")])
    p = rows[0]["p_kpa"]
    note = (f"prototype r = 25, h_max = 50, t = 1 mm, N = 30 at {p:g} kPa. The model's force is "
            "infinite at eps = 0, so the 'initial force' is shown at small eps. The paper: "
            "measured 184 N and 15.1 %, 'about 75 % of the simulated contraction'.")
    return note + "\n" + format_table(headers, body)


# ---------------------------------------------------------------------------------------------
# Plots
# ---------------------------------------------------------------------------------------------

_MARKERS = "osD^vP*X"


def _save(fig, path) -> Path:
    return save_figure(fig, path, dpi=150, bbox_inches="tight")


def plot_fig10(m: ContractionMap, path) -> Path:
    Figure = _mpl()
    fig = Figure(figsize=(5.5, 4.2))
    ax = fig.subplots()
    for k, h in enumerate(m.h_over_r):
        ax.plot(m.alpha_deg, 100 * m.eps_max[k], marker=_MARKERS[k % 8], ms=4,
                label=f"h/r = {h:g}")
    ax.axhline(54.3, color="0.5", ls="--", lw=0.8)
    ax.text(m.alpha_deg[0], 54.3, " 54.3 % (straight-fiber limit)", va="bottom", fontsize=8,
            color="0.35")
    ax.set_xlabel(r"offset angle $\alpha$ (deg)")
    ax.set_ylabel(r"contraction ratio $\epsilon_{max}$ (%)")
    ax.set_xlim(m.alpha_deg.min() - 5, m.alpha_deg.max() + 5)
    ax.set_ylim(0, 60)
    ax.set_xticks(np.arange(0, 181, 30))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(r"Fig. 10: $\alpha$ vs contraction ratio (r = 10 mm, t = 0, N = 30)",
                 fontsize=9)
    return _save(fig, path)


def plot_fig11(m: ContractionMap, path) -> Path:
    Figure = _mpl()
    fig = Figure(figsize=(5.5, 4.2))
    ax = fig.subplots()
    for k, h in enumerate(m.h_over_r):
        ax.plot(m.alpha_deg, m.expansion[k], marker=_MARKERS[k % 8], ms=4, label=f"h/r = {h:g}")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel(r"offset angle $\alpha$ (deg)")
    ax.set_ylabel(r"expansion ratio $(r_{max} - r)/r$")
    ax.set_xlim(m.alpha_deg.min() - 5, m.alpha_deg.max() + 5)
    ax.set_xticks(np.arange(0, 181, 30))
    ax.set_ylim(bottom=-0.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(r"Fig. 11: $\alpha$ vs expansion ratio (r = 10 mm, t = 0, N = 30)",
                 fontsize=9)
    return _save(fig, path)


def _ylim_for(curves, frac=0.1):
    """An upper F limit that shows the curves' shape: 1.3 x the largest F at ``frac`` eps_max
    (F is unbounded at eps -> 0)."""
    tops = [np.interp(frac * c.eps_max, c.eps, c.force_n) for c in curves]
    return 1.3 * max(tops) if tops else None


def _plot_curves(ax, curves, styles="-"):
    for c in curves:
        ax.plot(100 * c.eps, c.force_n, styles, lw=1.5, label=c.label)


def plot_fig12(panel_a, panel_b, path) -> Path:
    Figure = _mpl()
    fig = Figure(figsize=(10, 4.2))
    axs = fig.subplots(1, 2, sharey=True)
    for ax, curves, title in (
        (axs[0], panel_a, rf"(a) $\alpha$ = {FIG12_ALPHA_DEG:g} deg, h/r = 1..5"),
        (axs[1], panel_b, rf"(b) h/r = {FIG12_H_OVER_R:g}, $\alpha$ = 0..150 deg"),
    ):
        _plot_curves(ax, curves)
        ax.set_xlabel(r"contraction ratio $\epsilon$ (%)")
        ax.set_xlim(0, None)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(title, fontsize=9)
    top = _ylim_for(list(panel_a) + list(panel_b))
    axs[0].set_ylim(0, top)
    axs[0].set_ylabel("contraction force F (N)")
    p = (panel_a or panel_b)[0].p_kpa
    fig.suptitle(rf"Fig. 12: $\epsilon$ vs F (r = 10 mm, t = 0, N = 30, p = {p:g} kPa)",
                 fontsize=10)
    return _save(fig, path)


def plot_prototype(curves, alpha_deg: float, path, fig_no: int) -> Path:
    Figure = _mpl()
    fig = Figure(figsize=(5.8, 4.4))
    ax = fig.subplots()
    _plot_curves(ax, curves, "--")
    if alpha_deg == 60.0:
        m = MEASURED_A60_50KPA
        ax.plot([0.0], [m["initial_force_n"]], "k*", ms=10, clip_on=False,
                label="measured 50 kPa: 184 N (initial force)")
        ax.plot([100 * m["eps_max"]], [0.0], "kX", ms=9, clip_on=False,
                label="measured 50 kPa: 15.1 % (max contraction)")
    ax.set_xlabel(r"contraction ratio $\epsilon$ (%)")
    ax.set_ylabel("contraction force F (N)")
    ax.set_xlim(0, None)
    ax.set_ylim(0, max(_ylim_for(curves, 0.15), 250.0))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="simulated (dashed)", title_fontsize=8)
    ax.set_title(rf"Fig. {fig_no}: $\epsilon$ vs F, r = 25, $h_{{max}}$ = 50 mm, "
                 rf"$\alpha$ = {alpha_deg:g} deg, t = 1 mm, N = 30", fontsize=9)
    return _save(fig, path)


# ---------------------------------------------------------------------------------------------
# All together
# ---------------------------------------------------------------------------------------------


def make_figures(names: Sequence[str], out_dir, *, executor=None, n: int = 40,
                 h_over_r: Sequence[float] = H_OVER_R, alpha_deg: Sequence[float] = ALPHAS_DEG,
                 pressures: Sequence[float] = PROTOTYPE_PRESSURES_KPA, log=print) -> dict:
    """Compute and write the PNGs ``out_dir/<name>.png`` for ``names`` (subset of FIGURES).
    Returns {name: path}. ``log`` receives progress and the comparison table (text)."""
    bad = [x for x in names if x not in FIGURES]
    if bad:
        raise ValueError(f"unknown figures {bad}; valid: {list(FIGURES)}")
    out = Path(out_dir)
    _mpl()  # fail early, before the sweeps
    paths = {}
    if "fig10" in names or "fig11" in names:
        m = contraction_map(h_over_r, alpha_deg, executor=executor)
        for f in m.failures:
            log(f"  warning: {f}")
        if "fig10" in names:
            paths["fig10"] = plot_fig10(m, out / "fig10.png")
        if "fig11" in names:
            paths["fig11"] = plot_fig11(m, out / "fig11.png")
            log("eps_max (%) at maximum contraction, r = 10 mm, t = 0 (Fig. 10)")
        log(format_table(["h/r \\ alpha"] + [f"{a:g}" for a in m.alpha_deg],
                         [[f"{h:g}"] + list(100 * m.eps_max[k]) for k, h in enumerate(m.h_over_r)]))
        log("expansion ratio (r_max - r)/r (Fig. 11)")
        log(format_table(["h/r \\ alpha"] + [f"{a:g}" for a in m.alpha_deg],
                         [[f"{h:g}"] + list(m.expansion[k]) for k, h in enumerate(m.h_over_r)]))
    if "fig12" in names:
        a, b = fig12_cases()
        ca, fa = force_curves(a, n=n, executor=executor)
        cb, fb = force_curves(b, n=n, executor=executor)
        for f in fa + fb:
            log(f"  warning: {f}")
        paths["fig12"] = plot_fig12(ca, cb, out / "fig12.png")
    for name, alpha, no in (("fig15", 60.0, 15), ("fig16", 90.0, 16)):
        if name in names:
            curves, fails = force_curves(prototype_cases(alpha, pressures), n=n,
                                         executor=executor)
            for f in fails:
                log(f"  warning: {f}")
            paths[name] = plot_prototype(curves, alpha, out / f"{name}.png", no)
    if "fig15" in names or "fig16" in names:
        alphas = [a for nm, a in (("fig15", 60.0), ("fig16", 90.0)) if nm in names]
        log(format_prototype_comparison(prototype_comparison(alphas, max(pressures))))
    return paths
