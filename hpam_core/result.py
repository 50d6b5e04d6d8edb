"""The result of one equilibrium solve, in the manner of scipy's OptimizeResult."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

STATUS_MESSAGES = {
    0: "converged to a strict local maximum of f (first- and second-order conditions hold)",
    1: "iteration limit reached before convergence",
    2: "line search failed: no step improves the merit function",
    3: "converged to a stationary point that is not a local maximum (saddle)",
    4: "non-finite values met during the solve",
    5: "baseline optimizer reported failure",
    6: "converged, but the result violates the azimuth bounds (16) of the paper",
    7: "baseline optimizer stopped, but first-order conditions do not hold to the tolerance",
}


class ConvergenceError(RuntimeError):
    """Raised when a solve that must succeed (e.g. inside a sweep or a table build) does not."""

    def __init__(self, message: str, result: SolveResult | None = None):
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class SolveResult:
    """Equilibrium of one muscle at one height (or at maximum contraction).

    Units: mm, N, N mm, kPa. ``joints`` has shape (N, 3). ``force_n`` is F = -df*/dh from the
    Lagrange multiplier of the height constraint (0 at maximum contraction by definition);
    it is the model's force and may be negative beyond the maximum contraction.
    ``tangent_max_eig`` is the largest eigenvalue of the Hessian of the Lagrangian of f on the
    constraints' tangent space, relative to the largest magnitude: negative means a strict local
    maximum.
    """

    joints: np.ndarray
    h_mm: float
    eps: float
    p_kpa: float
    f: float
    volume_mm3: float
    e_rubber: float
    e_fiber: float
    force_n: float
    r_max_mm: float
    expansion: float
    success: bool
    status: int
    message: str
    nit: int
    nfev: int
    constraint_residual: float  # max |link length - L| / L
    stationarity: float  # max |grad of Lagrangian| / max |grad f|
    tangent_max_eig: float | None  # None when not computed (options eig=False)
    second_order: bool  # second-order sufficient conditions for a strict maximum hold
    max_contraction: bool
    method: str
    multipliers: np.ndarray = field(repr=False)

    def __repr__(self) -> str:  # short, readable
        return (
            f"SolveResult(success={self.success}, status={self.status}, method={self.method!r}, "
            f"eps={self.eps:.6f}, force_n={self.force_n:.6g}, r_max_mm={self.r_max_mm:.4f}, "
            f"nit={self.nit}, message={self.message!r})"
        )
