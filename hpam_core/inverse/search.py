"""Inverse design: a coarse map narrows the space, exact-gradient refinement polishes, a direct
solve verifies.

1. Coarse: a Latin-hypercube sample of the continuous variables (r, h_max, alpha, t, fiber
   diameter within the limits) for each fiber count of the limits, evaluated as a design map
   (:func:`hpam_core.maps.build_map`, any executor, cached). Each design is scored by its worst
   target margin (the smallest; >= 0 means every target is met), designs outside the radius
   limit below all inside it (:func:`hpam_core.inverse.margins.score`).
2. Refine: for each fiber count (an integer, so enumerated), the best coarse design starts a
   maximisation of the worst target margin over the continuous variables scaled to [0, 1]:
   ``max s  subject to  m_i(x) >= s (targets), m_r(x) >= 0 (radius limit)``, SLSQP with the
   exact gradients of :func:`hpam_core.inverse.margins.margins`. The limits are hard; the
   result meets the targets with the most room or, if none can, misses them by the least.
3. Verify: each refined design is evaluated again as a map entry (the sweep recipe), and its
   margins from that direct solve are the ones reported and ranked.

:func:`nelder_mead` runs the gradient-free comparison on the same objective from the same
start, counting solves.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize as sopt

from ..infra.blas import single_thread_blas
from ..infra.executors import open_executor
from ..maps import MapSpec, build_map, evaluate_design, sample
from ..maps.space import MAX_DESIGNS
from ..model.design import MuscleDesign, _check_int
from .margins import Margins, margins, margins_from_map_entry, score, within_limit
from .problem import DesignProblem

DEFAULT_COARSE = 48  # designs per fiber count in the coarse map
REFINE_MAXITER = 40  # SLSQP iterations
REFINE_FTOL = 1e-7  # SLSQP's stop on the change of the worst margin


def map_spec(problem: DesignProblem) -> MapSpec:
    """The map spec of a problem: its pressures and its force targets' contractions."""
    eps = sorted({t.eps for t in problem.forces}) or [0.05]
    return MapSpec(p_kpa=problem.pressures, eps=tuple(eps))


@dataclass(frozen=True)
class Candidate:
    """A reported design: its verified margins and values (order of ``problem.labels``), how it
    was found, and what it cost (solves of its refinement; the coarse map is counted once in
    :class:`DesignSearch`)."""

    design: MuscleDesign
    margins: np.ndarray
    values: np.ndarray
    start: MuscleDesign
    start_margin: float
    refined_margin: float
    solves: int
    sensitivities: int
    iterations: int
    message: str

    @property
    def worst(self) -> float:
        """The smallest margin on the targets."""
        return float(np.min(self.margins[:-1]))

    @property
    def within_limits(self) -> bool:
        return within_limit(self.margins[-1])

    @property
    def score(self) -> float:
        return score(self.margins)

    @property
    def meets(self) -> bool:
        return bool(np.all(np.isfinite(self.margins)) and self.within_limits
                    and self.worst >= 0.0)


@dataclass(frozen=True)
class DesignSearch:
    """Ranked candidates (best worst-margin first), the coarse map's size and cost, the total
    solves, and the refinement trajectory of the winner (worst margin against solves)."""

    problem: DesignProblem
    candidates: tuple[Candidate, ...]
    coarse_designs: int
    coarse_solves: int
    coarse_best: float
    solves: int
    seconds: float
    trajectory: tuple[tuple[int, float], ...] = field(default=())

    @property
    def best(self) -> Candidate:
        return self.candidates[0]

    @property
    def met(self) -> bool:
        return self.best.meets


class _Objective:
    """The worst-margin problem over u in [0, 1]^n: memoised margins (and gradients) per u,
    solves counted, warm starts carried from one u to the next."""

    def __init__(self, problem: DesignProblem, n_fibers: int, grad: bool):
        self.problem = problem
        self.n_fibers = n_fibers
        self.bounds = problem.variables()
        self.names = tuple(self.bounds)
        self.lo = np.array([b[0] for b in self.bounds.values()])
        self.span = np.array([b[1] - b[0] for b in self.bounds.values()])
        self.grad = grad
        self.warm: dict = {}
        self.cache: dict = {}
        self.solves = 0
        self.sensitivities = 0
        self.history: list[tuple[int, float]] = []  # (solves so far, best score so far)
        self.best = -np.inf
        self.best_u: tuple | None = None

    def design(self, u) -> MuscleDesign:
        x = self.lo + np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * self.span
        return self.problem.design(dict(zip(self.names, x.tolist())), self.n_fibers)

    def u_of(self, d: MuscleDesign) -> np.ndarray:
        x = np.array([getattr(d, n) for n in self.names], dtype=float)
        return np.clip((x - self.lo) / self.span, 0.0, 1.0)

    def __call__(self, u) -> Margins:
        key = tuple(np.round(np.clip(np.asarray(u, dtype=float), 0.0, 1.0), 15))
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        mg = margins(self.problem, self.design(key), grad=self.grad, names=self.names,
                     warm=self.warm)
        self.solves += mg.solves
        self.sensitivities += mg.sensitivities
        if mg.ok and mg.score > self.best:
            self.best, self.best_u = mg.score, key
        self.history.append((self.solves, self.best))
        self.cache = {key: mg}  # the optimisers ask for the last point again, never older ones
        return mg


def refine(problem: DesignProblem, start: MuscleDesign, *, maxiter: int = REFINE_MAXITER,
           ftol: float = REFINE_FTOL):
    """Maximise the worst margin from ``start`` by SLSQP with exact gradients (the fiber count
    of ``start`` fixed). Returns (design, objective, scipy result)."""
    obj = _Objective(problem, start.n_fibers, grad=True)
    n = len(obj.names)
    u0 = obj.u_of(start)
    m0 = obj(u0)
    if not m0.ok:
        raise ValueError(f"refinement start does not solve: {m0.message}")
    z0 = np.append(u0, m0.worst)  # s starts at the worst target margin
    nt = m0.margins.size

    def cons(z):  # targets: m_i - s >= 0; the radius limit: m_r >= 0 (hard)
        mg = obj(z[:n])
        if not mg.ok:
            return np.full(nt, -1e3)
        return np.append(mg.margins[:-1] - z[n], mg.margins[-1])

    def cons_jac(z):
        mg = obj(z[:n])
        J = np.zeros((nt, n + 1))
        if mg.ok:
            J[:, :n] = mg.grad * obj.span  # per unit of u
        J[:-1, n] = -1.0
        return J

    res = sopt.minimize(
        lambda z: -z[n], z0, jac=lambda z: np.append(np.zeros(n), -1.0), method="SLSQP",
        bounds=[(0.0, 1.0)] * n + [(None, None)],
        constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
        options={"maxiter": maxiter, "ftol": ftol})
    # the best point seen: SLSQP's last iterate may sit a hair outside a constraint, or be a
    # worse point where a line search gave up
    return obj.design(obj.best_u), obj, res


def nelder_mead(problem: DesignProblem, start: MuscleDesign, *, max_solves: int = 4000,
                xatol: float = 1e-6, fatol: float = 1e-7):
    """The gradient-free comparison: Nelder-Mead on -score (the worst target margin, designs
    outside the radius limit ranked below, :func:`~hpam_core.inverse.margins.score`) over the
    same scaled variables (bounded to [0, 1]) from ``start``. Returns the objective tracker
    (its ``history`` gives the best score against solves)."""
    obj = _Objective(problem, start.n_fibers, grad=False)
    u0 = obj.u_of(start)

    def f(u):
        mg = obj(u)
        return -mg.score if mg.ok else 1e3

    per_eval = max(1, obj(u0).solves)
    sopt.minimize(f, u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * len(u0),
                  options={"maxfev": max_solves // per_eval, "xatol": xatol, "fatol": fatol,
                           "initial_simplex": None})
    return obj


def solves_to_reach(history, target: float, tol: float) -> int | None:
    """Solves spent until the best score first came within ``tol`` of ``target``."""
    for solves, best in history:
        if best >= target - tol:
            return solves
    return None


def _verify(problem: DesignProblem, d: MuscleDesign):
    """Margins, values and solves of ``d`` from its map entry (direct solves, sweep recipe)."""
    rec = evaluate_design(d, map_spec(problem))
    m, v = margins_from_map_entry(problem, rec["rows"])
    return m, v, int(rec["solves"])


def score_map(problem: DesignProblem, m) -> np.ndarray:
    """The score of each design of a map (order of ``m.designs()``; -inf if a solve failed)."""
    rows: dict[int, list[dict]] = {}
    cols = m.columns
    keys = ("p_kpa", "point", "eps", "eps_max", "force_n", "r_max_mm", "ok")
    for k in range(len(m)):
        rows.setdefault(int(cols["design_index"][k]), []).append(
            {c: cols[c][k].item() if hasattr(cols[c][k], "item") else cols[c][k] for c in keys})
    return np.array([score(margins_from_map_entry(problem, rows[i])[0]) for i in sorted(rows)])


def refine_candidate(problem: DesignProblem, start: MuscleDesign, start_score: float,
                     maxiter: int = REFINE_MAXITER):
    """Refine ``start`` and verify the result by a direct solve: (Candidate, trajectory). One
    unit of work of :func:`design_search` (runs in a worker).

    Single-threaded BLAS throughout, as in a worker: SLSQP's and the margins' linear algebra
    between the solves ran on the caller's BLAS threads in this process (serial engine), and
    threaded BLAS sums in another order (the winner's alpha moved in its 9th digit, 101 against
    167 solves, between the serial engine and Dask or OMP_NUM_THREADS=1)."""
    with single_thread_blas():
        return _refine_candidate(problem, start, start_score, maxiter)


def _refine_candidate(problem, start, start_score, maxiter):
    if problem.variables():
        d, obj, res = refine(problem, start, maxiter=maxiter)
        solves, sens, nit, msg = obj.solves, obj.sensitivities, int(res.nit), str(res.message)
        refined, hist = obj.best, tuple(obj.history)
    else:
        d, solves, sens, nit, msg, refined, hist = (start, 0, 0, 0, "nothing to refine",
                                                    start_score, ())
    m, v, vs = _verify(problem, d)
    return Candidate(d, m, v, start, float(start_score), float(refined), solves + vs, sens, nit,
                     msg), hist


def _rank_key(result) -> tuple:
    """Best first: the score; equal scores (to 1e-9: designs that differ only in fiber count
    can reach the same worst margin, e.g. a stroke target the fibers do not change) by the
    larger radius margin (room left in the limit), then the fewer fibers (less to make)."""
    c = result[0]
    if not np.isfinite(c.score):
        return (np.inf, 0.0, c.design.n_fibers)
    return (-round(c.score, 9), -float(c.margins[-1]), c.design.n_fibers)


def design_search(problem: DesignProblem, *, coarse: int = DEFAULT_COARSE, seed: int = 0,
                  executor=None, engine: str = "auto", workers: int | None = None,
                  scheduler: str | None = None, cache_dir=None, progress=None,
                  maxiter: int = REFINE_MAXITER) -> DesignSearch:
    """Run the three steps of the module docstring; returns the ranked, verified candidates.

    The coarse map and the refinements (one per fiber count) run on ``executor`` (or one opened
    from ``engine``, ``workers``, ``scheduler``: see :func:`hpam_core.infra.executors.open_executor`).
    ``cache_dir`` is the coarse map's cache (:func:`hpam_core.maps.build_map`)."""
    t0 = time.perf_counter()
    _check_int("coarse", coarse, 1, MAX_DESIGNS)
    ranges = problem.variables()
    designs: list[MuscleDesign] = []
    for nf in problem.limits.n_fibers:
        base = problem.design({}, nf)
        designs += sample(base, ranges, int(coarse), seed=seed) if ranges else [base]
    spec = map_spec(problem)
    with contextlib.ExitStack() as stack:
        if executor is None:
            executor = stack.enter_context(
                open_executor(engine, workers=workers, scheduler=scheduler))
        cmap = build_map(designs, spec, executor=executor, cache_dir=cache_dir,
                         progress=progress)
        coarse_designs = cmap.designs()
        scores = score_map(problem, cmap)
        futures = []
        for nf in problem.limits.n_fibers:
            ok = [i for i, d in enumerate(coarse_designs)
                  if d.n_fibers == nf and np.isfinite(scores[i])]
            if ok:
                i0 = max(ok, key=lambda i: scores[i])
                futures.append(executor.submit(refine_candidate, problem, coarse_designs[i0],
                                               float(scores[i0]), maxiter))
        results = [f.result() for f in futures]
    if not results:
        raise ValueError("no coarse design could be solved; widen the limits")
    coarse_solves = int(cmap.meta["solves"])
    total = coarse_solves + sum(c.solves for c, _ in results)
    results.sort(key=_rank_key)
    return DesignSearch(problem, tuple(c for c, _ in results), len(coarse_designs),
                        coarse_solves, float(np.max(scores)), total, time.perf_counter() - t0,
                        results[0][1])


__all__ = ["Candidate", "DesignSearch", "design_search", "map_spec", "nelder_mead", "refine",
           "refine_candidate", "score_map", "solves_to_reach"]
