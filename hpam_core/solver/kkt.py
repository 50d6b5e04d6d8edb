"""The KKT system of the chain problem and its first- and second-order checks.

At a point P with g = -f and constraints c(P) = 0 (Jacobian J on the free variables), the
multipliers lam solve grad g + J^T lam = 0 in the least-squares sense; W is the Hessian of the
Lagrangian g + lam.c on the free variables. Second-order sufficiency for a strict maximum of f is
W positive definite on null(J), certified by a Cholesky factor of W + rho J^T J (Finsler's lemma).

These functions are the pieces other modules (sensitivities) assemble: :func:`kkt_point` gives
W, J, c, lam and the gradient of a problem at any point, e.g. a returned solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dpotrf as _potrf
from scipy.linalg.lapack import dpotrs as _potrs

from ..model.energy import objective
from .options import CERTIFICATE_RHOS
from .problem import ChainProblem


@dataclass(frozen=True, eq=False)
class FirstOrder:
    """First-order quantities at a point: c (m,) mm, J (m, n) (dense, or
    :class:`.banded.SparseRows`), the factor of J J^T (or of the banded projection system), the
    least-squares multipliers lam (m,), the relative stationarity and link residual, and the
    gradient scale max |grad g| on the free variables (N)."""

    c: np.ndarray
    J: np.ndarray
    jjt_factor: np.ndarray
    lam: np.ndarray
    stat: float
    cres: float
    gscale: float


@dataclass(frozen=True, eq=False)
class KKTPoint:
    """What a solve hands to its result: the joints P (N, 3), the full gradient G (3N,) of g = -f,
    multipliers lam (m,), stationarity and link residual (relative), f (N mm), the Lagrangian
    Hessian W (n, n) and constraint Jacobian J (m, n) on the free variables (dense from
    :func:`kkt_point`; :class:`.banded.SymBand` and :class:`.banded.SparseRows` from the banded
    Newton iteration, ``.dense()`` converts), and whether W is certified positive definite on
    null(J) (second-order sufficiency)."""

    P: np.ndarray
    G: np.ndarray
    lam: np.ndarray
    stat: float
    cres: float
    f: float
    W: np.ndarray
    J: np.ndarray
    certified: bool
    # the round-off floor of stat at P (see :func:`stationarity_floor`; 0: not measured)
    stat_floor: float = 0.0
    # the tangent eigenvalue when the method measured it itself (solver.extended: its J holds
    # the hard rows only, not those of the problem's pattern); None: measured by the caller
    tangent_max_eig: float | None = None


def stationarity_floor(W, x: np.ndarray, gscale: float) -> float:
    """The round-off floor of the relative stationarity at the free variables x (n,): the
    largest change of the Lagrangian gradient when every coordinate moves by one unit in its
    last place, eps_mach max_i sum_j |W_ij| |x_j|, relative to ``gscale`` (max |grad g|).

    No point stored in doubles is closer to stationarity than that. Near the straight fiber at
    very low pressure (1e-6 kPa, fiber bending on) it is ~1e-5: the bending stiffness
    (~1e2 N/mm) times the ulp of a 10 mm coordinate (2e-15 mm) is ~1e-13 N against a gradient
    of ~1e-8 N, so tol = 1e-9 cannot be met there by any representable point."""
    if hasattr(W, "abs_matvec"):
        s = W.abs_matvec(np.abs(x))
    else:
        s = np.abs(W) @ np.abs(x)
    return float(np.finfo(float).eps * np.max(s, initial=0.0) / max(gscale, 1e-300))


def chol(A: np.ndarray) -> np.ndarray | None:
    """Lower Cholesky factor (LAPACK potrf), or None when A is not positive definite."""
    c, info = _potrf(A, lower=1, clean=0)
    return c if info == 0 else None


def cho_solve(c: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve A x = b with the lower factor c of A (LAPACK potrs)."""
    x, info = _potrs(c, b, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs failed with info={info}")
    return x


def hessian_scale(W: np.ndarray) -> float:
    """max |diag W|: the scale of rho in the certificate."""
    return max(np.max(np.abs(np.diag(W))), 1e-300)


def certify(W: np.ndarray, J: np.ndarray, scale: float) -> tuple[np.ndarray | None, float]:
    """Cholesky of W + rho J^T J for growing rho: a factor proves W positive definite on the
    null space of J (Finsler's lemma), i.e. second-order sufficiency for the maximum of f.
    Returns (lower factor, rho), or (None, 0) when no rho of CERTIFICATE_RHOS works."""
    JtJ = J.T @ J
    for rho in CERTIFICATE_RHOS:
        Lc = chol(W + (rho * scale) * JtJ)
        if Lc is not None:
            return Lc, rho * scale
    return None, 0.0


def first_order(prob: ChainProblem, P: np.ndarray, G: np.ndarray) -> FirstOrder | None:
    """Constraints, Jacobian and least-squares multipliers at P (G: full gradient of g, (3N,));
    None if J J^T is singular (links of length L are never parallel in a valid chain)."""
    c, Jf = prob.cons(P)
    Gx = G[prob.cols]
    J = Jf[:, prob.cols]
    JJt = chol(J @ J.T)
    if JJt is None:
        return None
    lam = -cho_solve(JJt, J @ Gx)
    gscale = max(np.max(np.abs(Gx)), 1e-300)
    stat = np.max(np.abs(Gx + J.T @ lam)) / gscale
    return FirstOrder(c, J, JJt, lam, stat, np.max(np.abs(c)) / prob.L, gscale)


def tangent_max_eig(W, J) -> float:
    """Largest eigenvalue of the Hessian of the Lagrangian of f on null(J), relative to the
    largest magnitude (W is the Lagrangian Hessian of g = -f; dense, or banded/sparse)."""
    W = W.dense() if hasattr(W, "dense") else W
    J = J.dense() if hasattr(J, "dense") else J
    m = J.shape[0]
    Q, _ = np.linalg.qr(J.T, mode="complete")
    Z = Q[:, m:]
    if Z.shape[1] == 0:
        return -1.0  # no tangent directions: an isolated feasible point, a strict maximum
    w = np.linalg.eigvalsh(Z.T @ W @ Z)
    return float(-w[0] / max(np.max(np.abs(w)), 1e-300))


def kkt_point(prob: ChainProblem, P: np.ndarray) -> KKTPoint:
    """First- and second-order quantities at joints P (N, 3), whatever method found them (the
    multipliers by least squares, the link residual measured from the link lengths)."""
    f, Gp, Hp = objective(P, prob.d, prob.p_mpa, 2)
    G = -Gp.ravel()
    _, Jf = prob.cons(P)
    cols = prob.cols
    J = Jf[:, cols]
    lam = -np.linalg.lstsq(J.T, G[cols], rcond=None)[0]
    resid = G[cols] + J.T @ lam
    W = prob.lagrangian_hessian(-Hp, lam)
    Lc, _ = certify(W, J, hessian_scale(W))
    return KKTPoint(
        P=P,
        G=G,
        lam=lam,
        stat=float(np.max(np.abs(resid)) / max(np.max(np.abs(G[cols])), 1e-300)),
        cres=float(np.max(np.abs(np.linalg.norm(np.diff(P, axis=0), axis=1) - prob.L)) / prob.L),
        f=f,
        W=W,
        J=J,
        certified=Lc is not None,
        stat_floor=stationarity_floor(W, prob.pack(P), max(np.max(np.abs(G[cols])), 1e-300)),
    )


class DenseLinalg:
    """The dense backend of the Newton iteration (options ``linalg="dense"``): dense W and J,
    Cholesky of W + rho J^T J, the Newton-KKT step by its Schur complement; O(N^3) per
    iteration, kept as the reference for the banded backend (:mod:`.banded`)."""

    banded = False

    def first_order(self, prob, P, G):
        return first_order(prob, P, G)

    def lagrangian_hessian(self, prob, H, lam):
        return prob.lagrangian_hessian(H, lam)

    def certify(self, prob, W, fo):
        Lc, rho = certify(W, fo.J, hessian_scale(W))
        return None if Lc is None else (Lc, rho)

    def newton_step(self, prob, cert, fo, Gx):
        """(step d, its multipliers l): see :meth:`.banded.BandedLinalg.newton_step`."""
        Lc, rho = cert
        m = prob.m
        J, c = fo.J, fo.c
        X = cho_solve(Lc, np.column_stack([J.T, Gx + rho * (J.T @ c)]))
        XJ, Xr = X[:, :m], X[:, m]
        Sc = chol(J @ XJ)
        if Sc is None:
            return None
        lp = cho_solve(Sc, c - J @ Xr)
        return -(Xr + XJ @ lp), lp

    def correction(self, prob, fo, ct):
        return fo.J.T @ cho_solve(fo.jjt_factor, ct)
