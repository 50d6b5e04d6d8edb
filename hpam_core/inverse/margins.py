"""A design's margins on the targets, by direct solves, with exact gradients.

For each pressure of the problem: the maximum contraction (stroke targets, the radius), then a
fixed-contraction solve for each force target there. Beyond eps_max the model's force is
negative (the bladder resists being shortened further): the optimiser sees that smooth
continuation, F / F_min - 1 < -1, so it knows which way to go; a map (and the verification)
reports F = 0 there instead, and both say "not met".

Gradients (``grad=True``) are exact: :func:`hpam_core.derivatives.sensitivity.tangents` differentiates each
equilibrium by the implicit function theorem on its KKT system (no finite differences) with
respect to r, h_max, alpha, t and the fiber diameter; the force is held at its contraction eps
when h_max moves. The radius r_max = max_k |(x_k, y_k)| over the joints has the derivative of its
largest joint, (x dx + y dy) / r.

Counting: ``solves`` counts the equilibrium problems posed (a max-contraction call counts one,
whatever fallback it takes inside), ``sensitivities`` the KKT differentiations (each costs about
one Newton iteration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..continuation.sweep import max_contraction
from ..model.design import MuscleDesign
from ..solver import ConvergenceError, solve
from .problem import DesignProblem


@dataclass(frozen=True)
class Margins:
    """Margins (n_targets,) in the order of ``problem.labels`` (>= 0: met), the achieved values
    (eps_max, F in N, r_max in mm), gradients (n_targets, n_vars) over ``names`` per unit of
    each variable (None unless asked), and what it cost."""

    design: MuscleDesign
    margins: np.ndarray
    values: np.ndarray
    grad: np.ndarray | None
    names: tuple[str, ...]
    solves: int
    sensitivities: int
    ok: bool
    message: str = ""

    @property
    def worst(self) -> float:
        """The smallest margin on the targets (the radius limit aside)."""
        return float(np.min(self.margins[:-1])) if self.ok else -np.inf

    @property
    def score(self) -> float:
        """What the search maximises: see :func:`score`."""
        return score(self.margins) if self.ok else -np.inf


OUTSIDE_LIMITS = -10.0  # score of a design outside the radius limit, offset below any inside
LIMIT_TOL = 1e-6  # a radius over its limit by less (relative; 30 nm on 30 mm) is within it:
# the refinement ends on the limit when it binds, and the verifying solve (another path to the
# same equilibrium) may land 1e-10 over it


def within_limit(m_radius: float) -> bool:
    """The radius margin is within the limit (to LIMIT_TOL)."""
    return bool(np.isfinite(m_radius) and m_radius >= -LIMIT_TOL)


def score(m: np.ndarray) -> float:
    """The worst target margin of a design within the radius limit (``m[-1] >= 0``); a design
    outside it scores ``OUTSIDE_LIMITS + m[-1]``, below every design within it. -inf if a solve
    failed. The limits are hard, the targets are what is traded: the nearest design to
    unreachable targets still fits."""
    m = np.asarray(m, dtype=float)
    if not np.all(np.isfinite(m)):
        return -np.inf
    return float(np.min(m[:-1])) if within_limit(m[-1]) else OUTSIDE_LIMITS + float(m[-1])


def _tangent_rows(res, design: MuscleDesign, names, hold="eps"):
    from ..derivatives.sensitivity import tangents

    t = tangents(res, design, hold=hold)
    idx = [t.names.index(n) for n in names]
    return t.output[idx], t.joints[idx]


def _rmax_grad(P: np.ndarray, dP: np.ndarray) -> tuple[float, np.ndarray]:
    rad = np.hypot(P[:, 0], P[:, 1])
    k = int(np.argmax(rad))
    g = (P[k, 0] * dP[:, k, 0] + P[k, 1] * dP[:, k, 1]) / rad[k]
    return float(rad[k]), g


def margins(problem: DesignProblem, design: MuscleDesign, *, grad: bool = False,
            names: tuple[str, ...] | None = None, warm: dict | None = None) -> Margins:
    """The margins of ``design`` on ``problem`` (see the module docstring). ``names``: the
    variables of the gradient (default: the problem's free ones). ``warm``: a dict the call
    reads start shapes from and writes them to (keyed by pressure and contraction), for a
    sequence of nearby designs."""
    names = tuple(problem.variables()) if names is None else tuple(names)
    nv = len(names)
    strokes, forces = problem.strokes, problem.forces
    nt = len(strokes) + len(forces) + 1
    m = np.empty(nt)
    val = np.empty(nt)
    G = np.zeros((nt, nv)) if grad else None
    solves = sens = 0
    warm = {} if warm is None else warm
    rmax_best, rmax_g = -np.inf, np.zeros(nv)
    try:
        for p in problem.pressures:
            mc = max_contraction(design, p, x0=warm.get(("max", p)))
            solves += 1
            warm[("max", p)] = mc.joints
            if grad:
                deps, dP = _tangent_rows(mc, design, names)
                sens += 1
                r, g = _rmax_grad(mc.joints, dP)
            else:
                r, g = mc.r_max_mm, None
            if r > rmax_best:
                rmax_best, rmax_g = r, g
            for i, t in enumerate(strokes):
                if t.p_kpa == p:
                    val[i] = mc.eps
                    m[i] = mc.eps / t.eps_min - 1.0
                    if grad:
                        G[i] = deps / t.eps_min
            for j, t in enumerate(forces):
                if t.p_kpa != p:
                    continue
                k = len(strokes) + j
                x0 = warm.get(("eps", p, t.eps))
                res = solve(design, p, eps=t.eps, x0=x0)
                solves += 1
                if not res.success and x0 is not None:
                    res = solve(design, p, eps=t.eps)
                    solves += 1
                if not res.success:
                    raise ConvergenceError(
                        f"force solve at eps {t.eps:g}, {p:g} kPa: {res.message}", res)
                warm[("eps", p, t.eps)] = res.joints
                val[k] = res.force_n
                m[k] = res.force_n / t.force_n_min - 1.0
                if grad:
                    dF, _ = _tangent_rows(res, design, names)
                    sens += 1
                    G[k] = dF / t.force_n_min
    except (ConvergenceError, ValueError) as exc:
        return Margins(design, np.full(nt, -np.inf), np.full(nt, np.nan), None, names, solves,
                       sens, False, str(exc))
    R = problem.limits.r_max_mm
    val[-1] = rmax_best
    m[-1] = 1.0 - rmax_best / R
    if grad:
        G[-1] = -rmax_g / R
    return Margins(design, m, val, G, names, solves, sens, True)


def margins_from_map_entry(problem: DesignProblem, rows: list[dict]) -> tuple[np.ndarray,
                                                                               np.ndarray]:
    """Margins and values of one design from its map rows (:func:`hpam_core.maps.evaluate_design`
    with ``p_kpa = problem.pressures`` and the force targets' contractions): F = 0 where the
    contraction is not reached. A failed point gives -inf margins."""
    strokes, forces = problem.strokes, problem.forces
    nt = len(strokes) + len(forces) + 1
    m = np.full(nt, -np.inf)
    val = np.full(nt, np.nan)
    mx = {r["p_kpa"]: r for r in rows if r["point"] == "max"}
    at = {(r["p_kpa"], r["eps"]): r for r in rows if r["point"] == "eps"}
    for i, t in enumerate(strokes):
        r = mx[t.p_kpa]
        if r["ok"]:
            val[i], m[i] = r["eps_max"], r["eps_max"] / t.eps_min - 1.0
    for j, t in enumerate(forces):
        r = at[(t.p_kpa, t.eps)]
        if r["ok"]:
            val[len(strokes) + j] = r["force_n"]
            m[len(strokes) + j] = r["force_n"] / t.force_n_min - 1.0
    if all(r["ok"] for r in mx.values()):
        rm = max(r["r_max_mm"] for r in mx.values())
        val[-1], m[-1] = rm, 1.0 - rm / problem.limits.r_max_mm
    return m, val


__all__ = ["LIMIT_TOL", "OUTSIDE_LIMITS", "Margins", "margins", "margins_from_map_entry", "score",
           "within_limit"]
