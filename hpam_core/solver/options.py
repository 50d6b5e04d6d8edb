"""Solver options (what a caller may set) and the solver's internal tolerances (what it may not),
each with the reason for its value.

Relative quantities: stationarity is max |grad of the Lagrangian| / max |grad f| on the free
variables, the link residual max |c_k| / L, curvatures are eigenvalues relative to the largest
magnitude, step lengths are in units of the link length L.
"""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass, fields

import numpy as np

DEFAULT_OPTIONS = {
    "tol": 1e-9,  # stationarity, relative to max |grad f|
    "ctol": 1e-9,  # link length residual, relative to L (2e-9 mm on a 2 mm link)
    "maxiter": 200,
    "curv_tol": 1e-9,  # tangent-space eigenvalue (relative) above which a point is a saddle
    "eig": False,  # report the tangent-space eigenvalue (costs one eigen-decomposition)
}

# options that only some methods read (they are not in DEFAULT_OPTIONS, whose content is recorded
# in the metadata of force tables)
EXTRA_OPTIONS = ("light_check", "linalg", "jac", "ftol")
# each method's own options (scipy-style): an option of another method is refused by name; the
# model (fiber law, pipe) is not an option at all (hpam_core.model.spec.ModelSpec)
METHOD_OPTIONS = {
    "newton": (*DEFAULT_OPTIONS, "light_check", "linalg"),
    "slsqp": (*DEFAULT_OPTIONS, "jac", "ftol"),
}
LINALG = ("banded", "dense")
JAC = ("2-point", "exact")

# ---- Newton: convergence and certification -------------------------------------------------
# After a full Newton step from a point already this close (stationarity) and certified, the next
# check needs the gradient only: the Hessian moved by O(1e-5) relative, far inside the certified
# curvature margin (~1e-3), so the previous certificate stands.
LIGHT_CHECK_STAT = 1e-5
# Inside this region (stationarity, link residual) Newton converges quadratically: a certified
# step is taken whole, without a line search; the next iteration's check verifies it.
FULL_STEP_STAT = 1e-4
FULL_STEP_CRES = 1e-6
# An azimuth bound held as an equality is released when its multiplier is positive beyond this
# (relative to max |grad f|): at a maximum of f the multipliers of active bounds are <= 0.
BOUND_MULTIPLIER_TOL = 1e-7
# Active-set changes allowed per joint before the set is frozen (guards against cycling).
ACTIVE_CHANGES_PER_JOINT = 4
# Penalty weights rho / max|diag W| tried for the Cholesky certificate of W + rho J^T J
# (Finsler's lemma: some rho > 0 works iff W is positive definite on null(J)).
CERTIFICATE_RHOS = (1.0, 1e2, 1e4)

# ---- Newton: steps off saddles and on indefinite tangent Hessians ----------------------------
MAX_SADDLE_ESCAPES = 5  # perturbations along negative curvature before giving up (status SADDLE)
SADDLE_STEPS_L = (0.3, 0.1, 0.03, 0.01)  # trial step lengths along the negative mode, links
# Each eigen-mode of a flipped-curvature step moves no coordinate by more than this fraction of
# a link (a box trust region on each mode's largest displacement, independent of N): soft or
# negative modes cannot swamp the rest of the step.
STEP_CAP_L = 0.25
# Near a saddle the gradient has no grip on the negative mode: step at least this far along it.
NEGATIVE_MODE_STEP_L = 0.05
# The caps scale by a trust factor: times the accepted step length after a cut line search
# (at least TRUST_MIN of the previous factor), times TRUST_GROWTH after a whole step, at most 1.
TRUST_MIN = 1e-3
TRUST_GROWTH = 2.0
CURVATURE_FLOOR = 1e-8  # |eigenvalue| floor (relative) when curvature is flipped: no huge steps
# From this many joints on, the indefinite step is the banded shifted one (banded.BandedLinalg.
# shifted_step, O(N) per iteration) instead of the flipped-curvature step of a dense
# eigen-decomposition of Z^T W Z (O(N^3): 0.16 s per iteration at N = 500, alpha = 0, 0.5 s at
# alpha = 120, which made the N = 500 cases of bench_robustness take 35-135 s CPU). Below it
# the dense step is cheap and is the one the wide grid's N <= 30 part was validated with (0
# failures); it is also the threshold of the nested start (COARSE_START_MIN_N).
BANDED_INDEFINITE_MIN_N = 62
# ... while the point is this far from stationarity: closer, the dense step's per-mode floors,
# caps and its push along a negative mode take it to a certified maximum (the shifted step alone
# stalled at stationarity 1e-7-1e-4 on h/r = 0.2, alpha = 0, t = 1 at 1e-6 kPa, N = 100, and
# that sweep failed); far from it, where the long runs of indefinite steps were, it is O(N).
SHIFTED_STEP_MIN_STAT = 1e-3
# The shifted step: the smallest shift tau with W + tau I positive definite on null(J) (a band
# Cholesky of W + tau I + rho J^T J, rho the largest certificate weight) is bracketed from
# SHIFT_START (relative to max |diag W|, the curvature floor) by factors of SHIFT_GROWTH, then
# narrowed by bisection in log tau to a ratio SHIFT_RATIO (a few Cholesky factors of the band).
# The step uses SHIFT_FACTOR times the bracket's top: the most negative tangent curvature
# -tau_c becomes +tau_c (about 1 to 1.25 times it), as the dense step's flip makes it.
SHIFT_START = CURVATURE_FLOOR
SHIFT_GROWTH = 10.0
SHIFT_RATIO = 1.25
SHIFT_FACTOR = 2.0
SHIFT_MAX_TRIALS = 40  # growth steps before giving up (10^32 x the floor: never reached)

# From this stationarity on, the first trial point of a certified step's line search is evaluated
# with its Hessian, for the next iteration: such steps are almost always accepted whole (Table 1
# designs: every one), and a rejected one costs one Hessian more.
EAGER_HESSIAN_STAT = 1e-2

# ---- Newton: line search on the l1 merit function --------------------------------------------
ARMIJO = 1e-4  # sufficient decrease, a fraction of the predicted decrease
LINE_SEARCH_STEPS = 40  # halvings before the line search fails (2^-40: round-off)
# Penalty weight mu >= MERIT_MULTIPLIER_FACTOR * max |lambda| (exact-penalty condition > 1).
MERIT_MULTIPLIER_FACTOR = 2.0
MERIT_FLOOR = 1e-12
# ... and mu is brought back to that bound when it exceeds it by more than this factor.
MERIT_DECREASE = 1e2
# At round-off level no merit decrease is measurable: a step is accepted anyway when the point is
# already within this factor of the tolerances.
ROUNDOFF_ACCEPT = 1e3
# Likewise a whole certified Newton step that leaves the stationarity above this fraction of its
# start, from within ROUNDOFF_ACCEPT of the tolerances, has met the round-off floor: converged
# (ill-conditioned near-rest chains floor at ~2e-9 and used to spin to the iteration limit).
STALL_RATIO = 0.5

# ---- starts ----------------------------------------------------------------------------------
# Nested iteration: without a start (x0), a chain of at least COARSE_START_MIN_N joints starts from
# the COARSE_N-joint solution resampled (problem.resample_chain). Its error, O(1/COARSE_N^2) of
# the shape, is inside Newton's region of fast convergence, so the fine iteration count does not
# grow with N (from the generic start it did: 53 iterations at N = 241 for Table 1 alpha = 120).
# Below COARSE_START_MIN_N the generic start converges in 5-12 iterations and is kept.
COARSE_N = 31
COARSE_START_MIN_N = 62

# ---- results ---------------------------------------------------------------------------------
# A returned point counts as first-order stationary within this factor of tol and ctol (SLSQP's
# points are re-measured in the Cartesian form, which loses a little to round-off).
RESULT_SLACK = 10.0
AZIMUTH_TOL = 1e-9  # rad: a link outside the bounds (16) by more is held by the active set
AZIMUTH_RESULT_TOL = 1e-6  # rad: a returned link outside the bounds by more is a violation
VERTICAL_LINK = 1e-9  # horizontal length / L below which a link has no azimuth

# ---- SLSQP baseline --------------------------------------------------------------------------
# SLSQP stops on its own ftol; its stationarity is judged at a tolerance it can reach with
# finite-difference gradients, unless the caller sets one.
SLSQP_TOL = 1e-6
SLSQP_CTOL = 1e-8
SLSQP_FTOL_FD = 1e-10  # finite-difference gradients: below this the noise decides
SLSQP_FTOL_EXACT = 1e-12
SLSQP_MAXITER = 10000
SLSQP_BOUND_MARGIN = 1e-9  # rad: start azimuths moved this far inside the bounds (16)


def options_dict(options) -> dict:
    """``options`` as given (``{}`` for None) when a dict, else ValueError naming it: a string
    or a list of pairs is not taken apart."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ValueError(f"options must be a dict (or None), got {type(options).__name__}")
    return options


@dataclass(frozen=True)
class SolverOptions:
    """The options of one solve, validated (see :func:`hpam_core.solve`)."""

    tol: float = DEFAULT_OPTIONS["tol"]
    ctol: float = DEFAULT_OPTIONS["ctol"]
    maxiter: int = DEFAULT_OPTIONS["maxiter"]
    curv_tol: float = DEFAULT_OPTIONS["curv_tol"]
    eig: bool = DEFAULT_OPTIONS["eig"]
    light_check: bool = True  # newton: gradient-only checks after a certified near step
    linalg: str = "banded"  # newton: "banded" (O(N) per iteration) or "dense" (the reference)
    jac: str = "2-point"  # slsqp: "2-point" (the paper's recipe) or "exact"
    ftol: float | None = None  # slsqp: None is SLSQP_FTOL_FD or SLSQP_FTOL_EXACT

    def __post_init__(self) -> None:
        """Each option's type and range, a ValueError naming it (``options tol must be ...``)."""
        def real(name, v, positive=True):
            if (isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v)
                    or (positive and v <= 0)):
                raise ValueError(f"options {name} must be a finite number > 0, got {v!r}")

        for name in ("tol", "ctol", "curv_tol"):
            real(name, getattr(self, name))
        if self.ftol is not None:
            real("ftol", self.ftol)
        if isinstance(self.maxiter, bool) or not isinstance(self.maxiter, numbers.Integral) \
                or self.maxiter < 1:
            raise ValueError(f"options maxiter must be an integer >= 1, got {self.maxiter!r}")
        for name in ("eig", "light_check"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"options {name} must be True or False, "
                                 f"got {getattr(self, name)!r}")
        for name, valid in (("linalg", LINALG), ("jac", JAC)):
            if getattr(self, name) not in valid:
                raise ValueError(f"options {name} must be one of {list(valid)}, "
                                 f"got {getattr(self, name)!r}")

    @classmethod
    def from_dict(cls, options: dict | None, method: str) -> SolverOptions:
        """Defaults overridden by ``options``; unknown keys warn and are ignored; an option of
        another method is a ValueError naming it (``jac`` is slsqp's, ``linalg`` newton's)."""
        known = {f.name for f in fields(cls)}
        own = METHOD_OPTIONS.get(method, tuple(known))
        given = {}
        for k, v in options_dict(options).items():
            if k in ("fiber_compliance", "pipe_radius_mm"):
                raise ValueError(f"options {k} is a model choice, not an option of method "
                                 f"{method!r}: pass a hpam_core.ModelSpec")
            if k not in known:
                warnings.warn(f"unknown solver option {k!r} ignored", stacklevel=3)
                continue
            if k not in own:
                raise ValueError(f"options {k} is not an option of method {method!r} "
                                 f"(its options: {list(own)})")
            given[k] = v
        if method == "slsqp":
            given.setdefault("tol", SLSQP_TOL)
            given.setdefault("ctol", SLSQP_CTOL)
        return cls(**given)
