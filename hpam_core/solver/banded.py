"""The chain's KKT system in banded form: O(N) storage and work per Newton iteration.

A link constraint touches two neighbouring joints, the Hessian of f couples a joint to its
neighbours' neighbours (:data:`hpam_core.model.energy.HESS_KD`). So, in the order of the free
variables,

- W (the Lagrangian Hessian) and W + rho J^T J are banded (half bandwidth ``kd``): their
  Cholesky factor (LAPACK pbtrf), the second-order certificate, has the same band;
- the KKT matrix [[H, J^T], [J, 0]] is banded once each link's constraint rows are put right
  after the variables of the link's second joint (an interleaved order): it is solved by a
  banded LU with partial pivoting (LAPACK gbtrf/gbtrs).

With H = I the same KKT matrix gives the least-squares multipliers (r + J^T lam = -grad g,
J r = 0: r is the stationarity residual) and the second-order correction of the line search
(the minimum-norm step back onto the constraints), so J J^T is never formed.

:class:`.pattern.KKTPattern` holds the index arrays of one problem and active set (built once,
in :mod:`.pattern`, below :mod:`.problem` which caches it; re-exported here);
:class:`SymBand` and :class:`SparseRows` are the banded W and the sparse J (both with
``dense()`` for the rare dense uses: the tangent eigen-decomposition, reports).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dpbtrf

from .kkt import FirstOrder
from .options import (
    CERTIFICATE_RHOS,
    SHIFT_FACTOR,
    SHIFT_GROWTH,
    SHIFT_MAX_TRIALS,
    SHIFT_RATIO,
    SHIFT_START,
    STEP_CAP_L,
)
from .pattern import KKTPattern, kkt_pattern

__all__ = [
    "BandedCertificate",
    "BandedLinalg",
    "KKTPattern",
    "SparseRows",
    "SymBand",
    "band_cholesky",
    "definite_shift",
    "dense",
    "kkt_pattern",
    "tangent_max_eig_banded",
]


@dataclass(frozen=True, eq=False)
class SymBand:
    """A symmetric (n, n) matrix in LAPACK lower band storage ab (kd + 1, n): ab[i - j, j]."""

    ab: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        n = self.ab.shape[1]
        return (n, n)

    def diag(self) -> np.ndarray:
        return self.ab[0]

    def matvec(self, v: np.ndarray) -> np.ndarray:
        """A v (n,): O(n kd)."""
        a = self.ab
        out = a[0] * v
        n = v.size
        for k in range(1, a.shape[0]):
            out[k:] += a[k, : n - k] * v[: n - k]
            out[: n - k] += a[k, : n - k] * v[k:]
        return out

    def abs_matvec(self, v: np.ndarray) -> np.ndarray:
        """|A| v (n,) for the elementwise absolute value of A: O(n kd)."""
        a = np.abs(self.ab)
        out = a[0] * v
        n = v.size
        for k in range(1, a.shape[0]):
            out[k:] += a[k, : n - k] * v[: n - k]  # below the diagonal: A[j + k, j]
            out[: n - k] += a[k, : n - k] * v[k:]  # above: A[j, j + k]
        return out

    def dense(self) -> np.ndarray:
        kd1, n = self.ab.shape
        A = np.zeros((n, n))
        for k in range(kd1):
            i = np.arange(k, n)
            A[i, i - k] = self.ab[k, : n - k]
            A[i - k, i] = self.ab[k, : n - k]
        return A


@dataclass(frozen=True, eq=False)
class SparseRows:
    """An (m, n) matrix from its nonzeros: rows (nnz,), cols (nnz,), vals (nnz,)."""

    rows: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    shape: tuple[int, int]

    def dot(self, x: np.ndarray) -> np.ndarray:
        return np.bincount(self.rows, self.vals * x[self.cols], minlength=self.shape[0])

    def tdot(self, y: np.ndarray) -> np.ndarray:
        return np.bincount(self.cols, self.vals * y[self.rows], minlength=self.shape[1])

    def dense(self) -> np.ndarray:
        A = np.zeros(self.shape)
        np.add.at(A, (self.rows, self.cols), self.vals)
        return A


def dense(A) -> np.ndarray:
    """A dense array from a SymBand, SparseRows or an array."""
    return A.dense() if hasattr(A, "dense") else A


def band_cholesky(ab: np.ndarray) -> np.ndarray | None:
    """Lower band Cholesky factor (LAPACK pbtrf) of a symmetric band ab (kd + 1, n), or None
    when the matrix is not positive definite."""
    c, info = dpbtrf(ab, lower=1)
    return c if info == 0 else None


# ---------------------------------------------------------------------------------------------
# The banded backend of the Newton iteration (the dense one is kkt.DenseLinalg)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BandedCertificate:
    """W + rho J^T J (free band) and rho: a Cholesky factor of it exists."""

    H: np.ndarray
    rho: float


class BandedLinalg:
    """First-order quantities, certificate, Newton-KKT step and second-order correction of the
    chain problem with banded and sparse matrices: O(N) work per call."""

    banded = True

    def first_order(self, prob, P: np.ndarray, G: np.ndarray):
        pat = prob.pattern()
        c, jv = prob.cons_sparse(P)
        fac = pat.factor_projection(jv)
        if fac is None:
            return None
        Gx = G[prob.cols]
        r, lam = pat.solve(fac, -Gx, np.zeros(pat.m))
        gscale = max(np.max(np.abs(Gx)), 1e-300)
        J = SparseRows(pat.jrows, pat.jcols, jv, (pat.m, pat.n))
        return FirstOrder(c, J, fac, lam, np.max(np.abs(r)) / gscale, np.max(np.abs(c)) / prob.L,
                          gscale)

    def lagrangian_hessian(self, prob, Hband: np.ndarray, lam: np.ndarray) -> SymBand:
        return SymBand(prob.pattern().free_band(prob.lagrangian_band(Hband, lam)))

    def certify(self, prob, W: SymBand, fo):
        pat = prob.pattern()
        scale = max(np.max(np.abs(W.ab[0])), 1e-300)
        JtJ = pat.jtj_band(fo.J.vals)
        for rho in CERTIFICATE_RHOS:
            H = W.ab + (rho * scale) * JtJ
            if band_cholesky(H) is not None:
                return BandedCertificate(H, rho * scale)
        return None

    def newton_step(self, prob, cert: BandedCertificate, fo, Gx: np.ndarray):
        """(step d (n,), its multipliers l (m,)) of the augmented Newton-KKT system
        (W + rho J^T J) d + J^T l = -grad g - rho J^T c, J d = -c; None if singular."""
        pat = prob.pattern()
        fac = pat.factor_newton(fo.J.vals, cert.H)
        if fac is None:
            return None
        return pat.solve(fac, -(Gx + cert.rho * fo.J.tdot(fo.c)), -fo.c)

    def correction(self, prob, fo, ct: np.ndarray) -> np.ndarray:
        """J^T (J J^T)^-1 ct: the minimum-norm step that undoes the constraint values ct."""
        pat = prob.pattern()
        s, _ = pat.solve(fo.jjt_factor, np.zeros(pat.n), ct)
        return s

    def shifted_step(self, prob, W: SymBand, fo, Gx: np.ndarray, trust: float):
        """The step (n,) where W is indefinite on null(J), in O(N) work: the Newton-KKT step of
        W + tau I (a modified Newton step with inertia correction, Nocedal & Wright, Numerical
        Optimization, Alg. 3.3 and sec. 19.3), with tau = SHIFT_FACTOR tau_c and tau_c the
        smallest shift that makes W + tau I positive definite on null(J)
        (:func:`definite_shift`). The most negative tangent curvature -tau_c is thereby flipped
        to about +tau_c, as the dense step flips it, and every mode moves uphill in f. Its
        tangent part is capped, as the dense step's modes are, to trust * STEP_CAP_L links on
        its largest coordinate. None if a factor fails."""
        found = definite_shift(prob, W, fo.J.vals)
        if found is None:
            return None
        tau, base, rho = found
        H = base.copy()
        H[0] += SHIFT_FACTOR * tau
        pat = prob.pattern()
        fac = pat.factor_newton(fo.J.vals, H)
        if fac is None:
            return None
        # the augmented system (H + rho J^T J) d + J^T l = -grad g - rho J^T c, J d = -c has
        # the solution of [[W + SHIFT_FACTOR tau I, J^T], [J, 0]] (J d + c = 0 cancels rho)
        d, _ = pat.solve(fac, -(Gx + rho * fo.J.tdot(fo.c)), -fo.c)
        dn = -self.correction(prob, fo, fo.c)  # the minimum-norm step onto the constraints
        dt = d - dn  # tangent: J dt = 0
        peak = np.max(np.abs(dt), initial=0.0)
        cap = trust * STEP_CAP_L * prob.L
        if peak > cap:
            dt *= cap / peak
        return dn + dt


def definite_shift(prob, W: SymBand, jvals: np.ndarray):
    """(tau, W + rho J^T J band, rho): tau (N/mm) within a factor SHIFT_RATIO above the smallest
    shift tau_c with W + tau_c I positive semi-definite on null(J), i.e. -lambda_min of the
    reduced Hessian Z^T W Z when that is negative (SHIFT_START max |diag W| when W is already
    definite there). Each trial is a band Cholesky of W + tau I + rho J^T J with rho the
    largest certificate weight (Finsler's lemma); O(N) work each, about 10 trials. None if no
    shift up to SHIFT_MAX_TRIALS growths works."""
    pat = prob.pattern()
    scale = max(np.max(np.abs(W.ab[0])), 1e-300)
    rho = CERTIFICATE_RHOS[-1] * scale
    base = W.ab + rho * pat.jtj_band(jvals)

    def definite(tau):
        H = base.copy()
        H[0] += tau
        return band_cholesky(H) is not None

    lo, hi = 0.0, SHIFT_START * scale
    for _ in range(SHIFT_MAX_TRIALS):
        if definite(hi):
            break
        lo, hi = hi, hi * SHIFT_GROWTH
    else:
        return None
    while lo > 0.0 and hi > SHIFT_RATIO * lo:  # bisection in log tau
        mid = math.sqrt(lo * hi)
        if definite(mid):
            hi = mid
        else:
            lo = mid
    return hi, base, rho


def tangent_max_eig_banded(prob, W: SymBand, jvals: np.ndarray, pat=None,
                           cdiag: np.ndarray | None = None) -> float | None:
    """:func:`.kkt.tangent_max_eig` at a point whose W is positive definite on null(J) (a
    certified point), in O(N) work: the extreme eigenvalues of the reduced Hessian Z^T W Z by
    Lanczos (ARPACK) on two symmetric operators built from banded KKT solves, instead of a dense
    QR and eigen-decomposition (O(N^3): 12 s at N = 500).

    - b -> x with [[W, J^T], [J, 0]] [x; y] = [b; 0]: x = Z (Z^T W Z)^-1 Z^T b, whose largest
      eigenvalue is 1 / lambda_min;
    - b -> P W P b with P the orthogonal projection on null(J) (the [[I, J^T], [J, 0]] solve):
      its largest eigenvalue is lambda_max.

    ``pat`` (default ``prob.pattern()``) and ``cdiag``: another pattern whose rows with
    cdiag = 1 (and zero ``jvals``) are decoupled, so that null(J) is that of the other rows
    (the hard rows of :mod:`.extended`, whose elastic link rows are in W).

    Returns -lambda_min / lambda_max (< 0: a strict maximum of f), or None when a factor fails
    or a run does not converge (the caller falls back to the dense form)."""
    from scipy.sparse.linalg import ArpackError, ArpackNoConvergence, LinearOperator, eigsh

    pat = prob.pattern() if pat is None else pat
    n = pat.n
    m = pat.m if cdiag is None else int(np.sum(cdiag == 0.0))
    if n - m < 2:
        return None  # too few tangent directions for Lanczos: the dense form is cheap
    kkt = pat.factor_newton(jvals, W.ab, cdiag)
    proj = pat.factor_projection(jvals, cdiag)
    if kkt is None or proj is None:
        return None
    zeros = np.zeros(pat.m)

    def inverse(b):
        return pat.solve(kkt, b.ravel(), zeros)[0]

    def project(b):
        return pat.solve(proj, b.ravel(), zeros)[0]

    def hessian(b):
        return project(W.matvec(project(b)))

    # a fixed pseudo-random start in null(J): a symmetric one (ones) has no component on the
    # antisymmetric modes of a symmetric chain, which Lanczos would then never see
    v0 = project(np.random.default_rng(0).standard_normal(n))
    try:
        inv_min = eigsh(LinearOperator((n, n), matvec=inverse, dtype=float), k=1, which="LA",
                        v0=v0, return_eigenvectors=False)[0]
        lam_max = eigsh(LinearOperator((n, n), matvec=hessian, dtype=float), k=1, which="LA",
                        v0=v0, return_eigenvectors=False)[0]
    except (ArpackError, ArpackNoConvergence):
        return None
    if not (inv_min > 0.0 and lam_max > 0.0):
        return None
    return float(-(1.0 / inv_min) / lam_max)
