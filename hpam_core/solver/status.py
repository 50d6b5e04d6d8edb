"""Why a solve stopped: one code per outcome, one message per code (scipy's ``status``/``message``)."""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """Outcome of :func:`hpam_core.solve`. ``CONVERGED`` (0) is the solver's only success;
    ``NO_CONTRACTION`` (8) is the other successful outcome of a maximum contraction
    (:func:`hpam_core.max_contraction`: pressure cannot overcome the rubber and the fiber
    bending, eps_max is below the solver's resolution and is reported as 0). The values are
    stable (they are stored in tables' metadata and compared as integers)."""

    CONVERGED = 0
    MAX_ITER = 1
    LINE_SEARCH_FAILED = 2
    SADDLE = 3
    NON_FINITE = 4
    BASELINE_FAILED = 5
    AZIMUTH_BOUNDS_VIOLATED = 6
    BASELINE_NOT_STATIONARY = 7
    NO_CONTRACTION = 8
    NOT_FROM_REST = 9

    @property
    def message(self) -> str:
        return STATUS_MESSAGES[self]


STATUS_MESSAGES: dict[Status, str] = {
    Status.CONVERGED: (
        "converged to a strict local maximum of f (first- and second-order conditions hold)"
    ),
    Status.MAX_ITER: "iteration limit reached before convergence",
    Status.LINE_SEARCH_FAILED: "line search failed: no step improves the merit function",
    Status.SADDLE: "converged to a stationary point that is not a local maximum (saddle)",
    Status.NON_FINITE: "non-finite values met during the solve",
    Status.BASELINE_FAILED: "baseline optimizer reported failure",
    Status.AZIMUTH_BOUNDS_VIOLATED: (
        "converged, but the result violates the azimuth bounds (16) of the paper"
    ),
    Status.BASELINE_NOT_STATIONARY: (
        "baseline optimizer stopped, but first-order conditions do not hold to the tolerance"
    ),
    Status.NO_CONTRACTION: (
        "no measurable contraction: pressure cannot overcome the rubber and fiber bending "
        "(F <= 0 already at eps = 1e-6 on the branch from rest); eps_max reported as 0, "
        "relaxed shape, F = 0"
    ),
    Status.NOT_FROM_REST: (
        "converged to a maximum of f at free height that is not on the branch from rest "
        "(f <= p V_relaxed); hpam_core.max_contraction follows that branch"
    ),
}
