"""Accurate mode: Richardson extrapolation over the joint count N.

The bending-free model's discretisation error is a clean series in the link count n = N - 1,
e(n) = e* + C n^-2 + D n^-4 + ... (measured in benchmarks/bench_solver.py), so two solves at n
and 2n give e* to O(n^-4): (4 e(2n) - e(n)) / 3. With fiber bending on the error does not
converge in N (the clamped-end kink, see the notes), so this mode refuses bending designs.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model.design import MuscleDesign
from . import ConvergenceError, solve
from .problem import resample_chain


@dataclass(frozen=True)
class ExtrapolatedResult:
    """Extrapolated eps (contraction), force_n (N) and volume_mm3 (mm^3), with the single-N
    values they came from and an error estimate (|extrapolated - finest|, an upper bound on
    the finest solve's error)."""

    eps: float
    force_n: float
    volume_mm3: float
    n_joints: tuple[int, ...]
    eps_by_n: tuple[float, ...]
    force_by_n: tuple[float, ...]
    error_estimate_eps: float
    max_contraction: bool


def _richardson(values, links):
    (a, na), (b, nb) = zip(values, links)
    w = (nb / na) ** 2
    return (w * b - a) / (w - 1.0)


def richardson(
    design: MuscleDesign,
    p_kpa: float,
    h_mm: float | None = None,
    *,
    eps: float | None = None,
    n_joints: tuple[int, int] = (31, 61),
    options: dict | None = None,
) -> ExtrapolatedResult:
    """Maximum contraction (no height given) or the force at a height, extrapolated in N.

    ``n_joints``: two joint counts (the second about twice the first in links is best); the
    finer solve starts from the coarser solution, resampled. ``options``: solver options.
    Raises ValueError for designs with fiber bending, ConvergenceError if a solve fails.
    """
    if design.has_bending:
        raise ValueError(
            "richardson needs a bending-free design (fiber_bending=False or n_fibers=0): "
            "with bending the discretisation error does not converge in N"
        )
    if len(n_joints) != 2 or n_joints[0] >= n_joints[1] or n_joints[0] < 3:
        raise ValueError(f"n_joints must be two increasing counts >= 3, got {n_joints}")
    res = []
    for n in n_joints:
        x0 = resample_chain(res[-1].joints, n) if res else None
        r = solve(design.with_(n_joints=n), p_kpa, h_mm, eps=eps, x0=x0, options=options)
        if not r.success:
            raise ConvergenceError(f"richardson: solve at N={n} failed: {r.message}", r)
        res.append(r)
    links = [n - 1 for n in n_joints]
    e = _richardson([r.eps for r in res], links)
    F = _richardson([r.force_n for r in res], links)
    V = _richardson([r.volume_mm3 for r in res], links)
    return ExtrapolatedResult(
        eps=e,
        force_n=F,
        volume_mm3=V,
        n_joints=tuple(n_joints),
        eps_by_n=tuple(r.eps for r in res),
        force_by_n=tuple(r.force_n for r in res),
        error_estimate_eps=abs(e - res[-1].eps),
        max_contraction=h_mm is None and eps is None,
    )
