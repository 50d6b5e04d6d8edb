"""The index arrays of the chain's banded KKT system (one problem, one active set).

:class:`KKTPattern` maps the chain's free coordinates, its constraint Jacobian's nonzeros and
J^T J into LAPACK band storage, and puts the KKT matrix [[H, J^T], [J, 0]] in the interleaved
order that makes it banded (each link's constraint rows right after the variables of the link's
second joint; the reasons are in :mod:`.banded`); it assembles, factors (gbtrf) and solves
(gbtrs) in that order. :func:`kkt_pattern` builds one, cached by (N, planar, free_h, active).

It sits below :mod:`.problem` (whose ``ChainProblem.pattern`` and ``cons_sparse`` need it) and
:mod:`.banded` (which uses it): it needs neither.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.linalg.lapack import dgbtrf, dgbtrs

from ..model.energy import HESS_KD


class KKTPattern:
    """Index arrays of the banded KKT system of one problem with one active set.

    ``cols`` (n,): the free coordinates (indices into the joint-major 3N vector), ascending.
    ``jrows``, ``jfull`` (nnz,): the constraint Jacobian's nonzeros on free variables, as rows
    and full coordinates, in the order of :meth:`ChainProblem.cons_sparse`'s values (``jkeep``
    selects them from the per-row 6 (links) or 4 (bounds) candidates).
    """

    def __init__(self, N: int, cols: np.ndarray, active: list[tuple[int, int]],
                 wall: tuple[int, ...] = ()):
        n3 = 3 * N
        n = cols.size
        self.n = n
        self.N = N
        free = np.full(n3, -1)
        free[cols] = np.arange(n)
        self.free = free  # full coordinate -> free index (-1: fixed)
        # ---- W: the free band, gathered from the full band (HESS_KD + 1, 3N) ----------------
        # W[q + d, q] = Hfull[c[q + d] - c[q], c[q]] where that offset is inside the full band
        qq, dd = [], []
        kd = 0
        for d in range(n):
            q = np.arange(n - d)
            off = cols[q + d] - cols[q]
            ok = off <= HESS_KD
            if not ok.any():
                break
            kd = d
            qq.append(q[ok])
            dd.append(np.full(ok.sum(), d))
        self.kd = kd
        q = np.concatenate(qq)
        d = np.concatenate(dd)
        self.w_src = (cols[q + d] - cols[q]) * n3 + cols[q]  # into the full band, flat
        self.w_dst = d * n + q  # into the free band (kd + 1, n), flat
        # ---- J: rows 0..N-2 the links (joints k, k+1), then the held bounds, then the wall
        # rows of the joints in ``wall`` (x_j, y_j: :mod:`.extended`) ------------------------
        m = N - 1 + len(active) + len(wall)
        self.m = m
        k = np.arange(N - 1)
        link_full = np.concatenate([3 * k[:, None] + np.arange(3), 3 * (k + 1)[:, None]
                                    + np.arange(3)], axis=1)  # (N-1, 6): -D/L then +D/L
        link_rows = np.repeat(k, 6)
        full = [link_full.ravel()]
        rows = [link_rows]
        if active:
            links = np.array([a[0] for a in active])
            bf = np.concatenate([3 * links[:, None] + np.arange(2),
                                 3 * (links + 1)[:, None] + np.arange(2)], axis=1)  # (nb, 4)
            full.append(bf.ravel())
            rows.append(np.repeat(np.arange(N - 1, N - 1 + len(active)), 4))
        if wall:
            wj = np.array(wall, dtype=int)
            full.append((3 * wj[:, None] + np.arange(2)).ravel())
            rows.append(np.repeat(np.arange(N - 1 + len(active), m), 2))
        full = np.concatenate(full)
        rows = np.concatenate(rows)
        fc = free[full]
        self.jkeep = np.nonzero(fc >= 0)[0]
        self.jrows = rows[self.jkeep]
        self.jcols = fc[self.jkeep]
        # ---- J^T J in the free band: products of entries in the same row, lower triangle --
        order = np.argsort(self.jrows, kind="stable")
        r_sorted = self.jrows[order]
        starts = np.searchsorted(r_sorted, np.arange(m))
        ends = np.searchsorted(r_sorted, np.arange(m), side="right")
        pa, pb = [], []
        width = int(np.max(ends - starts)) if m else 0
        for a in range(width):
            for b in range(width):
                ia, ib = starts + a, starts + b
                ok = (ia < ends) & (ib < ends)
                ia, ib = order[ia[ok]], order[ib[ok]]
                lower = self.jcols[ia] >= self.jcols[ib]
                pa.append(ia[lower])
                pb.append(ib[lower])
        self.jtj_a = np.concatenate(pa) if pa else np.zeros(0, int)
        self.jtj_b = np.concatenate(pb) if pb else np.zeros(0, int)
        off = self.jcols[self.jtj_a] - self.jcols[self.jtj_b]
        if off.size and off.max() > kd:  # cannot happen: HESS_KD covers a link's two joints
            raise RuntimeError("J^T J outside the band of W")
        self.jtj_dst = off * n + self.jcols[self.jtj_b]
        # ---- the interleaved order of the KKT matrix ---------------------------------------
        # key: joint * 8 + (coordinate | 3 for a link row | 4 for a bound row); a link row (and
        # its bound) after the variables of its second joint
        key_var = (cols // 3) * 8 + cols % 3
        key_con = np.concatenate([(k + 1) * 8 + 3,
                                  (np.array([a[0] for a in active], dtype=int) + 1) * 8 + 4,
                                  np.array(wall, dtype=int) * 8 + 5])
        perm = np.argsort(np.concatenate([key_var, key_con]), kind="stable")
        pos = np.empty(n + m, dtype=int)
        pos[perm] = np.arange(n + m)
        self.M = n + m
        self.pos = pos
        # pattern: W band entries (both triangles) and J, J^T
        wi = pos[q + d]
        wj = pos[q]
        ji = pos[n + self.jrows]
        jj = pos[self.jcols]
        bw_j = int(np.max(np.abs(ji - jj))) if ji.size else 0
        bw = max(int(np.max(np.abs(wi - wj))), bw_j)
        M = self.M
        upper = d > 0

        def flat(i, j, b):  # gbtrf storage with kl = ku = b: A[i, j] at ab[2b + i - j, j]
            return (2 * b + i - j) * M + j

        # the Newton system [[H, J^T], [J, 0]] (bandwidth of W and J), and the projection
        # system [[I, J^T], [J, 0]] (bandwidth of J alone: cheaper to factor)
        self.newton_bw = bw
        self.kkt_w = np.concatenate([flat(wi, wj, bw), flat(wj[upper], wi[upper], bw)])
        self.kkt_w_src = np.concatenate([self.w_dst, self.w_dst[upper]])
        self.kkt_j = np.concatenate([flat(ji, jj, bw), flat(jj, ji, bw)])
        self.proj_bw = bw_j
        self.proj_j = np.concatenate([flat(ji, jj, bw_j), flat(jj, ji, bw_j)])
        self.proj_eye = flat(pos[:n], pos[:n], bw_j)
        # the constraint rows' diagonal (the compliance -D of elastic links, :mod:`.extended`)
        self.kkt_c = flat(pos[n:], pos[n:], bw)
        self.proj_c = flat(pos[n:], pos[n:], bw_j)

    # ---- assembly ------------------------------------------------------------------------
    def free_band(self, Hfull: np.ndarray) -> np.ndarray:
        """The free-variable band (kd + 1, n) of a full band (HESS_KD + 1, 3N)."""
        W = np.zeros((self.kd + 1) * self.n)
        W[self.w_dst] = Hfull.ravel()[self.w_src]
        return W.reshape(self.kd + 1, self.n)

    def jtj_band(self, jvals: np.ndarray, row_weights: np.ndarray | None = None) -> np.ndarray:
        """J^T J (J^T diag(row_weights) J) in the free band (kd + 1, n) from J's nonzero
        values."""
        v = jvals[self.jtj_a] * jvals[self.jtj_b]
        if row_weights is not None:
            v = v * row_weights[self.jrows[self.jtj_a]]
        return np.bincount(self.jtj_dst, v, minlength=(self.kd + 1) * self.n).reshape(
            self.kd + 1, self.n)

    def _factor(self, ab: np.ndarray, bw: int):
        lu, piv, info = dgbtrf(ab.reshape(3 * bw + 1, self.M), bw, bw, overwrite_ab=1)
        return None if info != 0 else (lu, piv, bw)

    def factor_projection(self, jvals: np.ndarray, cdiag: np.ndarray | None = None):
        """Factors of [[I, J^T], [J, C]] (C = diag(cdiag), default 0: multipliers,
        second-order corrections), or None if singular."""
        ab = np.zeros((3 * self.proj_bw + 1) * self.M)
        ab[self.proj_eye] = 1.0
        ab[self.proj_j] = np.concatenate([jvals, jvals])
        if cdiag is not None:
            ab[self.proj_c] = cdiag
        return self._factor(ab, self.proj_bw)

    def factor_newton(self, jvals: np.ndarray, Hband: np.ndarray,
                      cdiag: np.ndarray | None = None):
        """Factors of [[H, J^T], [J, C]] with H in the free band (kd + 1, n) and C =
        diag(cdiag) (m,) (default 0), or None if singular."""
        ab = np.zeros((3 * self.newton_bw + 1) * self.M)
        ab[self.kkt_w] = Hband.ravel()[self.kkt_w_src]
        ab[self.kkt_j] = np.concatenate([jvals, jvals])
        if cdiag is not None:
            ab[self.kkt_c] = cdiag
        return self._factor(ab, self.newton_bw)

    def solve(self, factors, top: np.ndarray, bottom: np.ndarray):
        """(x (n,), y (m,)) with K [x; y] = [top; bottom] for the factored KKT matrix K."""
        lu, piv, bw = factors
        b = np.empty(self.M)
        b[self.pos[: self.n]] = top
        b[self.pos[self.n :]] = bottom
        x, info = dgbtrs(lu, bw, bw, b, piv, overwrite_b=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"gbtrs failed with info={info}")
        return x[self.pos[: self.n]], x[self.pos[self.n :]]


@functools.lru_cache(maxsize=128)
def kkt_pattern(N: int, planar: bool, free_h: bool, active: tuple,
                wall: tuple = ()) -> KKTPattern:
    """The (cached, read-only) pattern of a chain of N joints; ``planar``: alpha = 0 (no y
    variables), ``free_h``: z_N is a variable, ``active``: the held bounds (link, side),
    ``wall``: the joints held on a pipe's wall (:mod:`.extended`)."""
    cols = [c for c in range(3, 3 * (N - 1)) if not (planar and c % 3 == 1)]
    if free_h:
        cols.append(3 * (N - 1) + 2)
    return KKTPattern(N, np.array(cols), list(active), tuple(wall))
