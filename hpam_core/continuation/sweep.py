"""Contraction sweeps: the paper's recipe of solving at decreasing height with warm starts.

The maximum contraction is solved first (height free), so the grid can be laid in eps up to
eps_max. Then the heights are solved from near h_max (small eps) downward, each starting from a
linear extrapolation of the two previous shapes (a secant predictor: the start is within
O(step^2) of the answer, so Newton needs two or three iterations).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..infra.blas import single_thread_blas
from ..model.design import MuscleDesign, _check_int
from ..model.spec import ModelSpec, as_spec
from ..solver import ConvergenceError, SolveResult, Status
from ..solver.api import check_p_kpa
from ..solver.options import options_dict
from .branch import extrapolate as _extrapolate
from .branch import max_contraction, rest_branch_max, solve_fixed

MAX_SWEEP_POINTS = 10_000
"""Most contraction points of one sweep (the default is 64; each point is a solve)."""

__all__ = ["SweepResult", "default_fractions", "max_contraction", "sweep", "sweep_pressures"]


@dataclass(frozen=True)
class SweepResult:
    """Equilibria of one design at one pressure along a contraction grid.

    Arrays have shape (n,) for n grid points, ordered by increasing eps (decreasing height);
    ``joints`` is (n, N, 3) when kept. Units: mm, N, mm^3, kPa.
    """

    design: MuscleDesign
    p_kpa: float
    eps: np.ndarray
    h_mm: np.ndarray
    force_n: np.ndarray
    r_max_mm: np.ndarray
    volume_mm3: np.ndarray
    nit: np.ndarray
    eps_max: float
    max_result: SolveResult = field(repr=False)
    joints: np.ndarray | None = field(default=None, repr=False)
    seconds: float = 0.0
    # per point: second-order sufficiency held (a Cholesky certificate of W + rho J^T J, or the
    # tangent eigenvalue), and that eigenvalue (relative; NaN unless options eig=True)
    second_order: np.ndarray | None = field(default=None, repr=False)
    tangent_max_eig: np.ndarray | None = field(default=None, repr=False)
    # per point: the pipe wall's normal force on the muscle (N; a spec's pipe_radius_mm), or None
    wall_force_n: np.ndarray | None = field(default=None, repr=False)
    # per point: the largest fiber stress T / A (MPa; every fiber law) and whether it exceeds
    # the law's strength; the model swept (hpam_core.model.spec.ModelSpec)
    fiber_stress_mpa: np.ndarray | None = field(default=None, repr=False)
    fiber_overstressed: np.ndarray | None = field(default=None, repr=False)
    model: ModelSpec | None = field(default=None, repr=False)

    @property
    def total_iterations(self) -> int:
        return int(self.nit.sum()) + self.max_result.nit


def default_fractions(n: int) -> np.ndarray:
    """n fractions of eps_max in (0, 1], evenly spaced, ending at 1."""
    return np.arange(1, n + 1) / n


def sweep(
    design: MuscleDesign,
    p_kpa: float,
    n: int = 64,
    *,
    fractions: np.ndarray | None = None,
    keep_joints: bool = False,
    method: str = "newton",
    options: dict | None = None,
    progress: Callable[[int, int], None] | None = None,
    max_x0: np.ndarray | None = None,
) -> SweepResult:
    """Solve ``design`` at ``p_kpa`` on a contraction grid eps = fractions * eps_max.

    ``fractions``: increasing values in (0, 1] (default: n evenly spaced); a fraction of 1 is the
    maximum contraction itself (F = 0). Raises :class:`ConvergenceError` with the failing
    result if any point does not converge (a sweep never returns an unconverged point).
    ``progress(n, n)`` is called when the sweep is done. ``max_x0``: a start (N, 3) for the
    maximum-contraction solve (a neighbouring pressure's shape).

    The maximum contraction is the first zero of F on the branch that starts at the relaxed
    state (:func:`hpam_core.continuation.branch.max_contraction`; if a free-height solve lands on another
    branch, the sweep corrects it, and it never returns F < 0 below eps_max). A design that
    pressure cannot contract measurably (status NO_CONTRACTION) gives eps = 0 and F = 0 at
    every point.
    """
    t0 = time.perf_counter()
    p_kpa = check_p_kpa(p_kpa)
    spec, options = as_spec(design, options)
    opts = {"eig": False, **options_dict(options)}
    if fractions is None:
        n = _check_int("n", n, 1, MAX_SWEEP_POINTS)
    fr = default_fractions(n) if fractions is None else np.asarray(fractions, dtype=float)
    if fr.size > MAX_SWEEP_POINTS:
        raise ValueError(f"fractions must have at most {MAX_SWEEP_POINTS} points, got {fr.size}")
    if fr.ndim != 1 or fr.size == 0 or not np.all(np.isfinite(fr)):
        raise ValueError(f"fractions must be a non-empty 1-D finite array, got shape {fr.shape}")
    if fr[0] <= 0.0 or fr[-1] > 1.0 or np.any(np.diff(fr) <= 0.0):
        raise ValueError("fractions must be strictly increasing in (0, 1]")
    with single_thread_blas():
        return _sweep(spec, p_kpa, fr, keep_joints, method, opts, progress, t0,
                      max_x0=max_x0)


def _march(design, p_kpa, heights, order, prev, method, opts, results):
    """Solve the heights in ``order`` with warm starts extrapolated from ``prev``. Returns the
    index that failed (warm and cold), or None."""
    for i in order:
        h = heights[i]
        x0 = _extrapolate(prev, h, design.design.h_max_mm)
        res = solve_fixed(design, p_kpa, h, x0, method=method, options=opts)
        if not res.success:
            return i, res
        results[i] = res
        prev[:] = (prev + [(h, res.joints)])[-3:]
    return None, None


def _sweep(spec, p_kpa, fr, keep_joints, method, opts, progress, t0, rmax=None,
           max_x0=None) -> SweepResult:
    design = spec
    retried = rmax is not None
    if rmax is None:
        rmax = max_contraction(design, p_kpa, method=method, options=opts, x0=max_x0,
                               check=False)  # the grid's F >= 0 check below is the sufficient one
    if rmax.status == Status.NO_CONTRACTION:
        return _no_contraction_sweep(design, p_kpa, fr, rmax, keep_joints, progress, t0)
    eps = fr * rmax.eps
    m = eps.size
    heights = spec.design.h_max_mm * (1.0 - eps)
    results: list[SolveResult | None] = [rmax if f == 1.0 else None for f in fr]
    todo = [i for i in range(m) if results[i] is None]
    # down from h_max as the paper does; if a point near the singular relaxed state fails,
    # the rest is reached from the other end, up from the maximum contraction
    bad, res = _march(design, p_kpa, heights, todo, [], method, opts, results)
    if bad is not None:
        rest = [i for i in reversed(todo) if results[i] is None]
        bad, res = _march(
            design, p_kpa, heights, rest, [(rmax.h_mm, rmax.joints)], method, opts, results
        )
        if bad is not None:
            raise ConvergenceError(
                f"sweep point eps={eps[bad]:.6f} (h={heights[bad]:.4f} mm) failed from both "
                f"ends: {res.message}",
                res,
            )
    F = np.array([r.force_n for r in results])
    neg = np.nonzero(F[:-1] < 0.0)[0] if fr[-1] == 1.0 else np.nonzero(F < 0.0)[0]
    if neg.size:
        # F < 0 before eps_max: the free-height solve found a maximum on another branch. The
        # muscle contracting from rest stops where F first reaches 0: follow the branch from
        # rest to that crossing, and lay the grid again.
        if not retried:
            r2 = rest_branch_max(design, p_kpa, method=method, options=opts)
            if r2.eps < rmax.eps:
                return _sweep(design, p_kpa, fr, keep_joints, method, opts, progress, t0,
                              rmax=r2)
        j = int(neg[0])
        raise ConvergenceError(
            f"F = {F[j]:.6g} N < 0 at eps = {eps[j]:.6g} below eps_max = {rmax.eps:.6g} on the "
            f"branch followed (a force the model does not give)", results[j]
        )
    if progress is not None:
        progress(m, m)
    stress = [r.fiber_stress_mpa for r in results]
    return SweepResult(
        design=spec.design,
        model=spec,
        fiber_stress_mpa=None if None in stress else np.array(stress, dtype=float),
        fiber_overstressed=np.array([r.fiber_overstressed for r in results]),
        p_kpa=float(p_kpa),
        eps=eps,
        h_mm=np.array([r.h_mm for r in results]),
        force_n=F,
        r_max_mm=np.array([r.r_max_mm for r in results]),
        volume_mm3=np.array([r.volume_mm3 for r in results]),
        nit=np.array([0 if r is rmax else r.nit for r in results]),
        second_order=np.array([r.second_order for r in results]),
        tangent_max_eig=np.array([np.nan if r.tangent_max_eig is None else r.tangent_max_eig
                                  for r in results]),
        eps_max=rmax.eps,
        max_result=rmax,
        joints=np.stack([r.joints for r in results]) if keep_joints else None,
        seconds=time.perf_counter() - t0,
        wall_force_n=(None if rmax.wall_force_n is None
                      else np.array([r.wall_force_n for r in results])),
    )


def _no_contraction_sweep(design, p_kpa, fr, rmax, keep_joints, progress, t0) -> SweepResult:
    """The sweep of a design pressure cannot contract (eps_max reported as 0): every grid point
    is the relaxed state with F = 0."""
    m = fr.size
    if progress is not None:
        progress(m, m)
    spec = design
    design = spec.design
    return SweepResult(
        design=design,
        model=spec,
        fiber_stress_mpa=(None if rmax.fiber_stress_mpa is None
                          else np.full(m, rmax.fiber_stress_mpa)),
        fiber_overstressed=np.full(m, rmax.fiber_overstressed),
        p_kpa=float(p_kpa),
        eps=np.zeros(m),
        h_mm=np.full(m, design.h_max_mm),
        force_n=np.zeros(m),
        r_max_mm=np.full(m, rmax.r_max_mm),
        volume_mm3=np.full(m, rmax.volume_mm3),
        nit=np.zeros(m, dtype=int),
        second_order=np.zeros(m, dtype=bool),
        tangent_max_eig=np.full(m, np.nan),
        eps_max=0.0,
        max_result=rmax,
        joints=np.repeat(rmax.joints[None], m, axis=0) if keep_joints else None,
        seconds=time.perf_counter() - t0,
        wall_force_n=None if rmax.wall_force_n is None else np.full(m, rmax.wall_force_n),
    )


def sweep_pressures(
    design: MuscleDesign,
    p_kpa: np.ndarray,
    fractions: np.ndarray,
    *,
    keep_joints: bool = False,
    options: dict | None = None,
) -> list[SweepResult]:
    """Sweeps of one design at several pressures (kPa) on the same fractions of eps_max(p),
    each maximum contraction warm-started from the previous pressure's (give them in order).

    The unit of work a table build distributes over processes. Returns one SweepResult per
    pressure, in order; raises :class:`ConvergenceError` if any point fails.
    """
    p = np.atleast_1d(np.asarray(p_kpa, dtype=float))
    design, options = as_spec(design, options)
    out: list[SweepResult] = []
    for pk in p:  # each maximum contraction starts from the previous pressure's
        start = out[-1].max_result.joints if out else None
        out.append(sweep(design, float(pk), fractions=fractions, keep_joints=keep_joints,
                         options=options, max_x0=start))
    return out
