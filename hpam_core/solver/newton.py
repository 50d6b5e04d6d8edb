"""The Newton method: a null-space SQP on the chain problem with the exact Hessian.

Every iteration measures the KKT conditions at the current point (:mod:`.kkt`) and then

1. if the Lagrangian Hessian W is certified positive definite on the tangent space (a Cholesky
   factor of W + rho J^T J), takes the Newton-KKT step of the augmented system
   (W + rho J^T J) d + J^T l = -grad g - rho J^T c,  J d = -c;
2. otherwise eigen-decomposes the reduced Hessian Z^T W Z, flips its negative curvature (so the
   iteration climbs to a maximum of f and steps off saddles) and caps each mode's step; from
   BANDED_INDEFINITE_MIN_N joints on (where that dense O(N^3) work dominated), it takes the
   banded shifted step instead while stationarity is above SHIFTED_STEP_MIN_STAT: the
   Newton-KKT step of W + tau I, tau twice the most negative tangent curvature's size, found by
   band Cholesky factors (O(N));
3. globalises the step by a line search on the l1 merit g + mu |c|_1 with a second-order
   correction (against the Maratos effect); inside the region of quadratic convergence a
   certified step is taken whole.

Azimuth bounds (16) that a step leaves are held as equalities from the next iteration on and
released when their multiplier has the wrong sign (an active set). The thresholds are named, with
their reasons, in :mod:`.options`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..model.energy import objective
from .banded import BandedLinalg, dense
from .kkt import DenseLinalg, FirstOrder, KKTPoint, stationarity_floor
from .options import (
    ACTIVE_CHANGES_PER_JOINT,
    ARMIJO,
    BANDED_INDEFINITE_MIN_N,
    BOUND_MULTIPLIER_TOL,
    CURVATURE_FLOOR,
    EAGER_HESSIAN_STAT,
    FULL_STEP_CRES,
    FULL_STEP_STAT,
    LIGHT_CHECK_STAT,
    LINE_SEARCH_STEPS,
    MAX_SADDLE_ESCAPES,
    MERIT_DECREASE,
    MERIT_FLOOR,
    MERIT_MULTIPLIER_FACTOR,
    NEGATIVE_MODE_STEP_L,
    ROUNDOFF_ACCEPT,
    SADDLE_STEPS_L,
    SHIFTED_STEP_MIN_STAT,
    STALL_RATIO,
    STEP_CAP_L,
    TRUST_GROWTH,
    TRUST_MIN,
    SolverOptions,
)
from .problem import ChainProblem
from .status import Status


@dataclass(frozen=True, eq=False)
class NewtonOutcome:
    """Where the iteration stopped: free variables x (n,), why, after how many iterations, and
    the KKT quantities of the last measured point (None if none was measured)."""

    x: np.ndarray
    status: Status
    nit: int
    point: KKTPoint | None


@dataclass(frozen=True, eq=False)
class _CertifiedStep:
    """A certified Newton step taken whole: its start's stationarity and Hessian W, which the
    next iteration may reuse (light check) instead of recomputing the second derivatives."""

    stat: float
    W: np.ndarray


def _bound_to_release(prob: ChainProblem, fo: FirstOrder) -> int | None:
    """Index in ``prob.active`` of the held bound whose multiplier has the wrong sign (the
    largest positive one beyond BOUND_MULTIPLIER_TOL), or None."""
    lam_b = fo.lam[prob.N - 1 :]
    if lam_b.size == 0:
        return None
    j = int(np.argmax(lam_b))
    return j if lam_b[j] > BOUND_MULTIPLIER_TOL * fo.gscale else None


def _tangent_eigen(J: np.ndarray, W: np.ndarray, m: int):
    """Range basis Y, null basis Z, triangular R1 (J^T = Y R1) and the eigenpairs (w, V) of
    Z^T W Z, ascending, with the largest |w| (1e-300 at least)."""
    Q, R = np.linalg.qr(J.T, mode="complete")
    Y, Z, R1 = Q[:, :m], Q[:, m:], R[:m]
    w, V = np.linalg.eigh(Z.T @ W @ Z)
    ws = max(np.max(np.abs(w)), 1e-300)
    return Y, Z, R1, w, V, ws


def _flipped_curvature_step(prob, fo, Gx, W, Y, Z, R1, w, V, ws, curv_tol,
                            trust: float = 1.0) -> np.ndarray:
    """Normal step onto the constraints plus a tangent Newton step with |curvature|, each mode
    capped so that it moves no coordinate by more than STEP_CAP_L links; a negative mode moves
    at least NEGATIVE_MODE_STEP_L links.

    The caps are on each mode's largest coordinate displacement, not on its coefficient: a
    smooth mode of the chain spreads over all n variables (its unit vector has entries of
    about 1/sqrt(n)), so a coefficient cap would shrink its steps like L / sqrt(n) and the
    iteration count would grow with N (the symmetry-breaking designs of issue 13 hit the
    iteration limit at N = 60-120 that way). ``trust`` (0, 1] scales both caps: it shrinks
    when the line search cut the previous flipped step, and grows back on whole steps."""
    dn = -Y @ sla.solve_triangular(R1, fo.c, trans="T")
    wmod = np.maximum(np.abs(w), CURVATURE_FLOOR * ws)
    gr = Z.T @ (Gx + W @ dn)
    modes = Z @ V
    peak = np.maximum(np.max(np.abs(modes), axis=0), 1e-300)  # per unit coefficient
    cap = trust * STEP_CAP_L * prob.L / peak
    comp = np.clip(-(V.T @ gr) / wmod, -cap, cap)
    least = trust * NEGATIVE_MODE_STEP_L * prob.L / peak[0]
    if w[0] < -curv_tol * ws and abs(comp[0]) < least:
        # near a saddle the gradient has no grip on the negative mode: step along it
        comp[0] = math.copysign(least, comp[0] if comp[0] != 0 else 1.0)
    return dn + modes @ comp


def _descent_penalty(c: np.ndarray, Gx: np.ndarray, d: np.ndarray, W) -> float:
    """The l1 penalty weight mu above which the step d is a descent direction of g + mu |c|_1
    with a margin (Nocedal & Wright, Numerical Optimization, eq. 18.36, rho = 1/2):
    mu >= (grad g . d + max(d^T W d, 0) / 2) / ((1 - rho) |c|_1); 0 on the constraints."""
    csum = float(np.sum(np.abs(c)))
    if csum <= 0.0:
        return 0.0
    Wd = W.matvec(d) if hasattr(W, "matvec") else W @ d
    return max(float(Gx @ d + 0.5 * max(float(d @ Wd), 0.0)) / (0.5 * csum), 0.0)


def _escape_saddle(prob: ChainProblem, x: np.ndarray, f: float, Z, V) -> np.ndarray | None:
    """A point along the direction of negative curvature (both signs, shrinking steps) that
    lowers g = -f, or the best finite one tried; None if every trial was non-finite."""
    v = Z @ V[:, 0]
    v = v / np.max(np.abs(v))
    best = None
    for step in SADDLE_STEPS_L:
        for sgn in (1.0, -1.0):
            xt = x + sgn * step * prob.L * v
            gt = prob.value(xt)
            if np.isfinite(gt) and (best is None or gt < best[0]):
                best = (gt, xt)
        if best is not None and best[0] < -f:
            break
    return None if best is None else best[1]


@dataclass(frozen=True, eq=False)
class _Evaluation:
    """The objective f (N mm), its gradient (N, 3) and Hessian (band or dense) at the free
    variables x: a line search's trial point evaluated for the next iteration."""

    x: np.ndarray
    f: float
    grad: np.ndarray
    hess: np.ndarray


def _merit(prob: ChainProblem, x: np.ndarray, mu: float, hessian_banded: bool | None = None):
    """(l1 merit g + mu |c|_1 at x, the constraints c there (None where g is not finite), the
    evaluation with the Hessian when ``hessian_banded`` is not None, else None)."""
    ev = None
    if hessian_banded is None:
        g = prob.value(x)
    else:
        prob.nfev += 1
        f, Gp, Hp = objective(prob.joints(x), prob.d, prob.p_mpa, 2, banded=hessian_banded)
        ev = _Evaluation(x, f, Gp, Hp)
        g = -float(f)
    if not np.isfinite(g):
        return g, None, ev
    c = prob.cons_values(prob.joints(x))
    return g + mu * np.sum(np.abs(c)), c, ev


def _line_search(prob, la, x, d, f, Gx, fo: FirstOrder, mu: float, eager: bool):
    """Backtracking on the l1 merit with a second-order correction at the first trial.
    Returns (accepted point, step length, its _Evaluation or None) or None. ``eager``: the first
    trial point is evaluated with its Hessian (see EAGER_HESSIAN_STAT)."""
    csum = np.sum(np.abs(fo.c))
    phi0 = -f + mu * csum
    dphi = min(Gx @ d - mu * csum, 0.0)
    alpha = 1.0
    for ls in range(LINE_SEARCH_STEPS):
        xt = x + alpha * d
        phi, ct, ev = _merit(prob, xt, mu, la.banded if (eager and ls == 0) else None)
        if ct is not None:
            if phi <= phi0 + ARMIJO * alpha * dphi:
                return xt, alpha, ev
            if ls == 0:
                xs = xt - la.correction(prob, fo, ct)
                phis, cs, _ = _merit(prob, xs, mu)
                if cs is not None and phis <= phi0 + ARMIJO * dphi:
                    return xs, alpha, None
        alpha *= 0.5
    return None


# linear algebra of the iteration, by options linalg
LINALG = {"banded": BandedLinalg(), "dense": DenseLinalg()}


def newton(prob: ChainProblem, x0: np.ndarray, opts: SolverOptions) -> NewtonOutcome:
    """Maximise f on ``prob`` from the free variables ``x0`` (n,)."""
    la = LINALG[opts.linalg]
    tol, ctol = opts.tol, opts.ctol
    max_changes = ACTIVE_CHANGES_PER_JOINT * prob.N
    x = x0.copy()
    mu = 0.0
    status = Status.MAX_ITER
    nit = 0
    perturbed = 0
    changes = 0
    point = None
    light_ok = opts.light_check and not opts.eig
    trust = 1.0  # scale of the flipped-curvature step's caps
    prev: _CertifiedStep | None = None  # the previous iterate, when its certified step was whole
    ahead: _Evaluation | None = None  # the accepted point, evaluated by the line search
    for nit in range(1, opts.maxiter + 1):
        P = prob.joints(x)
        light = light_ok and prev is not None and prev.stat <= LIGHT_CHECK_STAT
        if ahead is not None and ahead.x is x:
            f, Gp, Hp = ahead.f, ahead.grad, ahead.hess
        else:
            f, Gp, Hp = objective(P, prob.d, prob.p_mpa, 1 if light else 2, banded=la.banded)
            prob.nfev += 1
        ahead = None
        if not np.isfinite(f):
            status = Status.NON_FINITE
            break
        G = -Gp.ravel()
        fo = la.first_order(prob, P, G)
        if fo is None:  # links of length L are never parallel in a valid chain
            status = Status.NON_FINITE
            break
        if light:
            if fo.stat <= tol and fo.cres <= ctol and _bound_to_release(prob, fo) is None:
                point = KKTPoint(P, G, fo.lam, fo.stat, fo.cres, f, prev.W, fo.J, True)
                status = Status.CONVERGED
                break
            if Hp is None:  # not yet: a full iteration
                f, Gp, Hp = objective(P, prob.d, prob.p_mpa, 2, banded=la.banded)
        # a whole certified Newton step that did not halve the stationarity, from a point
        # already at round-off level: the floor of the arithmetic, either within
        # ROUNDOFF_ACCEPT of the tolerances or below the stationarity that one ulp of the
        # coordinates moves (kkt.stationarity_floor); the result is judged the same way
        stalled = (prev is not None and fo.stat > STALL_RATIO * prev.stat
                   and fo.cres <= ROUNDOFF_ACCEPT * ctol)
        prev = None
        Gx = G[prob.cols]
        W = la.lagrangian_hessian(prob, -Hp, fo.lam)
        floor = stationarity_floor(W, x, fo.gscale) if stalled else 0.0
        at_floor = stalled and fo.stat <= max(ROUNDOFF_ACCEPT * tol, floor)
        cert = la.certify(prob, W, fo)
        point = KKTPoint(P, G, fo.lam, fo.stat, fo.cres, f, W, fo.J, cert is not None, floor)
        converged = (fo.stat <= tol and fo.cres <= ctol) or at_floor
        if converged and prob.active and changes < max_changes:
            # an active bound whose multiplier has the wrong sign is released (active set)
            j = _bound_to_release(prob, fo)
            if j is not None:
                del prob.active[j]
                changes += 1
                mu = 0.0
                continue
        m = prob.m
        if cert is not None:
            if converged:
                status = Status.CONVERGED
                break
            dl = la.newton_step(prob, cert, fo, Gx)
            if dl is None:
                status = Status.NON_FINITE
                break
            d = dl[0]
            step = _CertifiedStep(fo.stat, W)
        else:
            # indefinite on the tangent space (far from a maximum): long banded chains take the
            # shifted step (O(N)); short ones, and the saddle test of a converged point, the
            # dense eigen-decomposition
            shifted = (la.banded and prob.N >= BANDED_INDEFINITE_MIN_N
                       and fo.stat > SHIFTED_STEP_MIN_STAT)
            if converged or not shifted:
                W, J = dense(W), dense(fo.J)
                Y, Z, R1, w, V, ws = _tangent_eigen(J, W, m)
            if converged:
                if w[0] / ws >= -opts.curv_tol:
                    status = Status.CONVERGED  # positive semi-definite within tolerance
                    break
                if perturbed >= MAX_SADDLE_ESCAPES:
                    status = Status.SADDLE
                    break
                # a saddle: step along the direction of negative curvature
                xe = _escape_saddle(prob, x, f, Z, V)
                if xe is None:
                    status = Status.NON_FINITE
                    break
                perturbed += 1
                mu = 0.0
                x = xe
                continue
            if shifted:
                d = la.shifted_step(prob, W, fo, Gx, trust)
                if d is None:
                    status = Status.NON_FINITE
                    break
            else:
                d = _flipped_curvature_step(prob, fo, Gx, W, Y, Z, R1, w, V, ws,
                                            opts.curv_tol, trust)
            step = None
        need = MERIT_MULTIPLIER_FACTOR * np.max(np.abs(fo.lam)) + MERIT_FLOOR
        if step is not None:
            # and at least what makes the certified step a descent direction of the merit
            # (Nocedal & Wright eq. 18.36): near the straight fiber the gradient is almost
            # normal to every link, the least-squares multipliers are ~0, and a penalty from
            # them alone rejects every step back onto the constraints
            need = max(need, _descent_penalty(fo.c, Gx, d, W))
        # mu grows to what the multipliers need and comes back down when it exceeds that by
        # MERIT_DECREASE (the multipliers of a far start can be 1e6 times the final ones; a
        # penalty kept at their size makes any move along the curved constraints look worse
        # than the objective can gain, and the line search cuts every step to nothing)
        mu = need if (mu < need or mu > MERIT_DECREASE * need) else mu
        if step is not None and fo.stat <= FULL_STEP_STAT and fo.cres <= FULL_STEP_CRES:
            # inside the region of quadratic convergence a certified Newton step is taken whole;
            # the next iteration's check verifies it (and falls back to full iterations)
            found = (x + d, 1.0, None)
        else:
            eager = step is not None and fo.stat <= EAGER_HESSIAN_STAT
            found = _line_search(prob, la, x, d, f, Gx, fo, mu, eager)
        if found is None:
            # at round-off level no merit decrease is measurable: accept if already tiny
            if fo.stat < ROUNDOFF_ACCEPT * tol and fo.cres < ROUNDOFF_ACCEPT * ctol:
                found = (x + d, 0.0, None)
            else:
                status = Status.LINE_SEARCH_FAILED
                break
        x, alpha, ahead = found
        if step is None and alpha > 0.0:
            # the flipped step's box: shrink to what the line search accepted (near the
            # straight relaxed chain the constraints curve on a scale far below a link), and
            # regrow on whole steps
            grow = TRUST_GROWTH if alpha == 1.0 else max(alpha, TRUST_MIN)
            trust = min(1.0, grow * trust)
        prev = step if alpha == 1.0 else None
        if changes < max_changes and prob.update_active(prob.joints(x)):
            changes += 1  # bounds held as equalities from the next iteration on
            mu = 0.0
    return NewtonOutcome(x, status, nit, point)
