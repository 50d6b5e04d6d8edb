"""Force lookup tables: F(eps, p), dF/deps, r_max and V of one muscle design, read in microseconds.

The robot layer never runs the solver in its loop; it reads a :class:`ForceTable`.

Grid and interpolation
----------------------
- Pressure axis: ``q = log(1 + p / p_scale_kpa)``, ``n_p + 1`` uniform nodes from q = 0 (p = 0) to
  q(p_kpa_max). Nodes are dense at low pressure, where eps_max(p) changes fast.
- Contraction axis, as fractions of eps_max(p): ``u = sqrt(eps / eps_max(p))``, ``n_eps`` uniform
  nodes u_i = i / n_eps, i = 1..n_eps (so the solver is asked for fractions u_i^2).
- Force: F grows like eps^-1/2 at eps -> 0, so the table stores ``H = F * sqrt(eps) / p``, which
  is smooth (H -> const at eps -> 0, H -> 0 linearly at eps_max) and nearly constant in p (exactly
  so for t = 0 without bending, where F = p g(eps)). Its p = 0 row is extrapolated from the
  first four solved pressures.
- Each quantity is a C1 piecewise bicubic (Hermite) in (u, q) with per-cell coefficients
  precomputed at load: spline derivatives for G and V, monotone (PCHIP) derivatives for r_max
  (r_max = max(r, bulge) has a kink where the bulge passes the end radius). eps_max(p) is a cubic
  spline in q. A lookup is a handful of numpy operations over the whole batch.

Conventions of :meth:`ForceTable.lookup`
----------------------------------------
- ``eps >= eps_max(p)``: F = 0 and dF/deps = 0 (the model's force turns negative there, but a
  muscle cannot push: its fibers go slack); r_max and V are those at eps_max(p).
- ``eps < eps_floor(p) = eps_max(p) / n_eps**2`` (the smallest tabulated contraction), including
  eps <= 0 (stretched; the fibers are inextensible and the actuator layer enforces eps >= 0 with a
  tendon limit): every output is the value at eps_floor(p). F saturates at F(eps_floor) instead of
  growing without bound, and dF/deps is the (large, negative) slope at eps_floor, a stiffness the
  actuator layer may use for its limit.
- ``p = 0``: F = 0, dF/deps = 0, r_max = r, V = relaxed volume. For 0 < p < p_1 (the first
  solved pressure) the table interpolates between the p = 0 limit and p_1: with rubber or fiber
  bending the p -> 0 limit is the relaxed muscle (eps_max -> 0, F sqrt(eps) -> 0 like p); without
  either the shape does not depend on p and F is exactly p times a function of eps.
- ``p < 0``, ``p > p_kpa_max``, NaN or infinite inputs, or shapes that do not broadcast raise
  ValueError naming the argument.

Units: eps dimensionless, p in kPa, F in N, dF/deps in N (per unit contraction), r_max in mm,
V in mm^3.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import atomic_write
from ..design import MuscleDesign
from ..result import ConvergenceError

FORMAT_VERSION = 1

DEFAULT_P_KPA_MAX = 50.0
DEFAULT_N_P = 20
DEFAULT_N_EPS = 32
DEFAULT_P_SCALE_KPA = 0.5

RESOLUTION_KEYS = ("p_kpa_max", "n_p", "n_eps", "p_scale_kpa")

_POW = np.arange(4.0)
# value and d/ds columns of the s-powers: S[a, 0] = s^a, S[a, 1] = a s^(a-1)
_SP = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0], [3.0, 2.0]])
_SK = np.array([[1.0, 0.0], [1.0, 1.0], [1.0, 2.0], [1.0, 3.0]])
# bicubic Hermite basis: value = sum_ab A[a, b] s^a t^b with A = M @ K @ M.T,
# K = [[f00, f01, ft00, ft01], [f10, f11, ft10, ft11], [fs00, fs01, fst00, fst01], [fs10, ...]]
_M = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [-3, 3, -2, -1], [2, -2, 1, 1]])


# ---------------------------------------------------------------------------------------------
# Grids
# ---------------------------------------------------------------------------------------------


def _check_resolution(p_kpa_max, n_p, n_eps, p_scale_kpa) -> tuple[float, int, int, float]:
    try:
        pmax = float(p_kpa_max)
    except (TypeError, ValueError):
        raise ValueError(f"p_kpa_max must be a number in (0, 1e4] kPa, got {p_kpa_max!r}") from None
    if not (math.isfinite(pmax) and 0.0 < pmax <= 1e4):
        raise ValueError(f"p_kpa_max must be in (0, 1e4] kPa, got {p_kpa_max}")
    for name, v, lo in (("n_p", n_p, 3), ("n_eps", n_eps, 4)):
        if isinstance(v, bool) or int(v) != v or not lo <= int(v) <= 4096:
            raise ValueError(f"{name} must be an integer in [{lo}, 4096], got {v!r}")
    try:
        ps = float(p_scale_kpa)
    except (TypeError, ValueError):
        raise ValueError(f"p_scale_kpa must be a number > 0 kPa, got {p_scale_kpa!r}") from None
    if not (math.isfinite(ps) and ps > 0.0):
        raise ValueError(f"p_scale_kpa must be finite and > 0 kPa, got {p_scale_kpa}")
    return pmax, int(n_p), int(n_eps), ps


def pressure_nodes(p_kpa_max: float, n_p: int, p_scale_kpa: float) -> np.ndarray:
    """The n_p + 1 pressure nodes (kPa), uniform in q = log(1 + p / p_scale), from 0 to p_kpa_max."""
    qmax = math.log1p(p_kpa_max / p_scale_kpa)
    p = p_scale_kpa * np.expm1(np.linspace(0.0, qmax, n_p + 1))
    p[0], p[-1] = 0.0, p_kpa_max
    return p


def contraction_fractions(n_eps: int) -> np.ndarray:
    """The n_eps fractions of eps_max the solver is asked for: (i / n_eps)^2, i = 1..n_eps."""
    return (np.arange(1, n_eps + 1) / n_eps) ** 2


# ---------------------------------------------------------------------------------------------
# Coefficients
# ---------------------------------------------------------------------------------------------


def _spline_slopes(y: np.ndarray, axis: int) -> np.ndarray:
    """d y / d(index) at the nodes of a not-a-knot cubic spline along ``axis`` (unit spacing)."""
    from scipy.interpolate import CubicSpline

    x = np.arange(y.shape[axis], dtype=float)
    return CubicSpline(x, y, axis=axis).derivative()(x)


def _pchip_slopes(y: np.ndarray, axis: int) -> np.ndarray:
    """d y / d(index) at the nodes of the monotone PCHIP interpolant along ``axis``."""
    from scipy.interpolate import PchipInterpolator

    x = np.arange(y.shape[axis], dtype=float)
    return PchipInterpolator(x, y, axis=axis).derivative()(x)


def _bicubic_coefficients(f: np.ndarray, monotone: bool = False) -> np.ndarray:
    """Per-cell coefficients A (nq - 1, nu - 1, 4, 4) of a C1 bicubic through f (nq, nu).

    In cell (j, i) with local coordinates t, s in [0, 1] (q and u), the value is
    sum_ab A[j, i, a, b] s^a t^b.
    """
    slopes = _pchip_slopes if monotone else _spline_slopes
    fs = slopes(f, 1)
    ft = slopes(f, 0)
    fst = slopes(ft, 1)
    K = np.empty((f.shape[0] - 1, f.shape[1] - 1, 4, 4))

    def corners(a):  # a[j, i] -> (a00, a01, a10, a11) indexed (s, t) = (i, j)
        return a[:-1, :-1], a[1:, :-1], a[:-1, 1:], a[1:, 1:]

    f00, f01, f10, f11 = corners(f)  # f_st: s (u) first, t (q) second
    s00, s01, s10, s11 = corners(fs)
    t00, t01, t10, t11 = corners(ft)
    x00, x01, x10, x11 = corners(fst)
    K[..., 0, :] = np.stack([f00, f01, t00, t01], -1)
    K[..., 1, :] = np.stack([f10, f11, t10, t11], -1)
    K[..., 2, :] = np.stack([s00, s01, x00, x01], -1)
    K[..., 3, :] = np.stack([s10, s11, x10, x11], -1)
    return np.einsum("ac,jicd,bd->jiab", _M, K, _M)


def _cubic_coefficients(y: np.ndarray) -> np.ndarray:
    """Per-cell coefficients (n - 1, 4) of the not-a-knot cubic spline through y (n,) at unit spacing:
    value = sum_b c[j, b] t^b."""
    from scipy.interpolate import CubicSpline

    cs = CubicSpline(np.arange(y.size, dtype=float), y)
    return np.ascontiguousarray(cs.c[::-1].T)  # scipy: highest power first


# ---------------------------------------------------------------------------------------------
# The table
# ---------------------------------------------------------------------------------------------


def _content_hash(meta: dict, arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    h.update(json.dumps({k: v for k, v in meta.items() if k != "content_hash"},
                        sort_keys=True, separators=(",", ":")).encode())
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:32]


def _as_float_array(name: str, x) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number or array of them, got {x!r}") from None
    return a


@dataclass(frozen=True, eq=False)
class ForceTable:
    """Tabulated equilibria of one design over contraction and pressure (see the module docstring).

    Fields (all arrays read-only):
      design       the MuscleDesign tabulated
      p_kpa_max    the largest pressure (kPa); the table covers [0, p_kpa_max]
      p_scale_kpa  the pressure-axis scale: nodes are uniform in log(1 + p / p_scale_kpa)
      p_nodes_kpa  (n_p + 1,) pressure nodes, p_nodes_kpa[0] = 0
      u_nodes      (n_eps,) contraction nodes u = sqrt(eps / eps_max(p)), i / n_eps
      eps_max_nodes (n_p + 1,) eps_max at the pressure nodes
      g_nodes      (n_p + 1, n_eps) F sqrt(eps) / p in N/kPa at the nodes
      r_max_nodes  (n_p + 1, n_eps) r_max in mm
      volume_nodes (n_p + 1, n_eps) V in mm^3
      joints       (n_p + 1, n_eps, N, 3) fiber joints in mm, or None (build(keep_joints=True))
      meta         JSON-able build metadata (solver settings, versions, build time, content hash)
    """

    design: MuscleDesign
    p_kpa_max: float
    p_scale_kpa: float
    p_nodes_kpa: np.ndarray
    u_nodes: np.ndarray
    eps_max_nodes: np.ndarray
    g_nodes: np.ndarray
    r_max_nodes: np.ndarray
    volume_nodes: np.ndarray
    joints: np.ndarray | None = field(default=None, repr=False)
    meta: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        n_p1, n_u = self.g_nodes.shape
        if n_p1 < 3 or n_u < 4:
            raise ValueError(f"table grid too small: {self.g_nodes.shape}")
        for name in ("r_max_nodes", "volume_nodes"):
            if getattr(self, name).shape != (n_p1, n_u):
                raise ValueError(f"{name} must have shape {(n_p1, n_u)}")
        if self.p_nodes_kpa.shape != (n_p1,) or self.eps_max_nodes.shape != (n_p1,):
            raise ValueError("p_nodes_kpa and eps_max_nodes must have shape (n_p + 1,)")
        if self.u_nodes.shape != (n_u,):
            raise ValueError("u_nodes must have shape (n_eps,)")
        for name in ("p_nodes_kpa", "u_nodes", "eps_max_nodes", "g_nodes", "r_max_nodes",
                     "volume_nodes", "joints"):
            a = getattr(self, name)
            if a is None:
                continue
            a = np.array(a, dtype=float)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"table {name} holds non-finite values")
            a.setflags(write=False)
            set_(self, name, a)
        # precomputed per-cell coefficients of the hot path
        set_(self, "_n_u", n_u)
        set_(self, "_n_q", n_p1 - 1)  # number of pressure cells
        set_(self, "_inv_p0", 1.0 / self.p_scale_kpa)
        set_(self, "_inv_dq", (n_p1 - 1) / math.log1p(self.p_kpa_max / self.p_scale_kpa))
        set_(self, "_nu2", float(n_u**2))
        em_c = _cubic_coefficients(self.eps_max_nodes)
        em_c = np.concatenate([em_c, [[em_c[-1].sum(), 0.0, 0.0, 0.0]]])  # row for p = p_kpa_max
        set_(self, "_emn_c", em_c[:, None, :] / n_u**2)  # (nq + 1, 1, 4), eps_max / n_eps^2

        def flat(c, zero_edge=False):
            """(nq, nu - 1, 4, 4) cells -> ((nq + 1) * (nu + 1), 4, 4) flat cells: cell i of row j
            at j * (nu + 1) + i, i = 1..nu - 1; i = 0 is never used, i = nu (u = 1, i.e.
            eps >= eps_max) and row j = nq (p = p_kpa_max exactly) hold the edge values as
            constants in s (resp. t), so that the lookup needs no clamping of cell indices.
            ``zero_edge``: the edge u = 1 is exactly 0 (G: F = 0 at and beyond eps_max)."""
            nq, ncell = c.shape[:2]
            out = np.zeros((nq + 1, ncell + 2, 4, 4))
            out[:nq, 1:-1] = c
            if not zero_edge:
                out[:nq, -1, 0, :] = c[:, -1].sum(axis=1)  # value at s = 1, as a function of t
            out[nq, :, :, 0] = out[nq - 1].sum(axis=-1)  # value at t = 1, as a function of s
            return out.reshape(-1, 4, 4)

        cg = flat(_bicubic_coefficients(self.g_nodes), zero_edge=True)
        cr = flat(_bicubic_coefficients(self.r_max_nodes, monotone=True))
        set_(self, "_gr_c", np.ascontiguousarray(np.stack([cg, cr], axis=1)))  # (cells, 2, 4, 4)
        set_(self, "_v_c", np.ascontiguousarray(flat(_bicubic_coefficients(self.volume_nodes))))

    # ---- resolution ----------------------------------------------------------------------------
    @property
    def n_p(self) -> int:
        """Number of solved pressures (the p = 0 node not counted)."""
        return self.p_nodes_kpa.size - 1

    @property
    def n_eps(self) -> int:
        return self.u_nodes.size

    @property
    def resolution(self) -> dict:
        return {"p_kpa_max": self.p_kpa_max, "n_p": self.n_p, "n_eps": self.n_eps,
                "p_scale_kpa": self.p_scale_kpa}

    # ---- lookup ------------------------------------------------------------------------------
    def _locate(self, eps, p_kpa):
        """Validate, broadcast and locate: the shared first half of every lookup (1-D arrays)."""
        e = eps if type(eps) is np.ndarray and eps.dtype == np.float64 else _as_float_array(
            "eps", eps)
        p = p_kpa if type(p_kpa) is np.ndarray and p_kpa.dtype == np.float64 else (
            _as_float_array("p_kpa", p_kpa))
        if e.shape != p.shape:
            try:
                e, p = np.broadcast_arrays(e, p)
            except ValueError:
                raise ValueError(
                    f"eps shape {e.shape} and p_kpa shape {p.shape} do not broadcast"
                ) from None
        shape = e.shape
        if e.ndim != 1:
            e = e.ravel()
            p = p.ravel()
        es = np.add.reduce(e)
        if not -np.inf < es < np.inf:
            raise ValueError("eps must be finite (got NaN or inf)")
        if not (np.minimum.reduce(p) >= 0.0 and np.maximum.reduce(p) <= self.p_kpa_max):
            bad = p[~((p >= 0.0) & (p <= self.p_kpa_max))][0]
            raise ValueError(
                f"p_kpa must be in [0, p_kpa_max = {self.p_kpa_max:g}] kPa, got {bad}"
            )
        qn = np.log1p(p * self._inv_p0)
        qn *= self._inv_dq
        j = qn.astype(np.intp)  # j = n_q only at p_kpa_max (or just below): a padding row
        t = qn - j
        T = np.empty((t.size, 4))
        T[:, 0] = 1.0
        T[:, 1] = t
        np.multiply(t, t, out=T[:, 2])
        np.multiply(T[:, 2], t, out=T[:, 3])
        emn = (self._emn_c[j] @ T[:, :, None]).reshape(t.shape)  # eps_max / n_eps^2
        ems = np.maximum(emn, 1e-16)
        u2 = e / ems  # (n_eps u)^2 = n_eps^2 eps / eps_max, clamped to [1, n_eps^2]
        np.maximum(u2, 1.0, out=u2)
        np.minimum(u2, self._nu2, out=u2)
        un = np.sqrt(u2)  # n_eps u
        i = un.astype(np.intp)  # cell [u_i, u_i+1] (i = n_eps: u = 1, a padding cell)
        s = un - i
        j *= self._n_u + 1
        j += i
        return shape, p, j, s, T, emn, ems, u2, un

    def lookup(self, eps, p_kpa) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Force, stiffness and bulge at contraction ``eps`` and pressure ``p_kpa`` (kPa).

        ``eps`` and ``p_kpa``: arrays (or scalars) of any shapes that broadcast together.
        Returns ``(force_n, dforce_deps, r_max_mm)``, each of the broadcast shape: F in N (>= 0),
        dF/deps in N per unit contraction at fixed pressure (<= 0 where F > 0), r_max in mm.
        Clamping rules (eps >= eps_max, eps below the smallest tabulated contraction, eps <= 0,
        p = 0) are in the module docstring. Raises ValueError for NaN/inf eps, p_kpa outside
        [0, p_kpa_max] or shapes that do not broadcast.
        """
        shape, p, k, s, T, em, ems, u2, un = self._locate(eps, p_kpa)
        S = s[:, None, None] ** _SP
        S *= _SK
        # (B, 2, 4, 4) @ (B, 1, 4, 1) contracts t; then @ (B, 4, 2) gives value and d/ds in s
        v = (self._gr_c[k] @ T[:, None, :, None])[..., 0] @ S
        g = v[:, 0, 0]
        ec = u2 * ems  # the clamped contraction
        inv = np.sqrt(ec)
        np.divide(p, inv, out=inv)  # p / sqrt(eps): F = p H / sqrt(eps)
        F = g * inv
        dF = v[:, 0, 1] * un
        dF -= g
        dF *= inv
        dF *= 0.5 / ec
        # eps >= eps_max lands in the padding cell u = 1, where H and dH/du are exactly 0;
        # p = 0 multiplies by 0: no masks needed
        np.maximum(F, 0.0, out=F)
        if shape != F.shape:
            return F.reshape(shape), dF.reshape(shape), v[:, 1, 0].reshape(shape)
        return F, dF, v[:, 1, 0]

    def force_n(self, eps, p_kpa) -> np.ndarray:
        """F in N only (see :meth:`lookup`)."""
        return self.lookup(eps, p_kpa)[0]

    def volume_mm3(self, eps, p_kpa) -> np.ndarray:
        """Inner volume V in mm^3 at (eps, p_kpa), broadcast shape; same clamping as lookup."""
        shape, e, k, s, T, em, ems, u2, un = self._locate(eps, p_kpa)
        S = s[:, None] ** _POW
        return np.einsum("kab,ka,kb->k", self._v_c[k], S, T).reshape(shape)

    def eps_max(self, p_kpa) -> np.ndarray:
        """Maximum contraction eps_max(p) (dimensionless) for p_kpa in [0, p_kpa_max], same shape."""
        p = _as_float_array("p_kpa", p_kpa)
        shape, e, k, s, T, emn, ems, u2, un = self._locate(np.zeros(p.shape), p)
        return emn.reshape(shape) * self._nu2

    def eps_floor(self, p_kpa) -> np.ndarray:
        """The smallest tabulated contraction eps_max(p) / n_eps^2: lookups below it are clamped."""
        return self.eps_max(p_kpa) / self.n_eps**2

    # ---- build -------------------------------------------------------------------------------
    @classmethod
    def build(
        cls,
        design: MuscleDesign,
        *,
        p_kpa_max: float = DEFAULT_P_KPA_MAX,
        n_p: int = DEFAULT_N_P,
        n_eps: int = DEFAULT_N_EPS,
        p_scale_kpa: float = DEFAULT_P_SCALE_KPA,
        executor: Executor | None = None,
        progress: Callable[[int, int], None] | None = None,
        keep_joints: bool = False,
        chunks: int | None = None,
        options: dict | None = None,
    ) -> ForceTable:
        """Solve ``design`` on the table grid and build the table.

        ``n_p`` pressures (kPa, uniform in log(1 + p / p_scale_kpa) up to ``p_kpa_max``) times
        ``n_eps`` contractions (fractions (i / n_eps)^2 of eps_max(p)). Pressures are split into
        ``chunks`` groups (default: 2 per worker), each one call of
        :func:`hpam_core.sweep.sweep_pressures` submitted to ``executor`` (any
        ``concurrent.futures.Executor``; default a local ``ProcessPoolExecutor`` over the CPUs).
        ``progress(done, total)`` is called as pressures complete. ``keep_joints`` stores the fiber
        shapes (drawing needs them). Raises ConvergenceError naming the pressure that failed.
        """
        if not isinstance(design, MuscleDesign):
            raise ValueError(f"design must be a MuscleDesign, got {type(design).__name__}")
        p_kpa_max, n_p, n_eps, p_scale_kpa = _check_resolution(p_kpa_max, n_p, n_eps, p_scale_kpa)
        t0 = time.perf_counter()
        p_nodes = pressure_nodes(p_kpa_max, n_p, p_scale_kpa)
        fr = contraction_fractions(n_eps)
        solved = p_nodes[1:]
        own = executor is None
        if own:
            workers = max(1, min(os.cpu_count() or 1, n_p))
            executor = ProcessPoolExecutor(max_workers=workers)
        else:
            workers = getattr(executor, "_max_workers", 2)
        if chunks is None:
            chunks = 2 * workers
        chunks = max(1, min(int(chunks), n_p))
        # interleaved groups balance the cost (low pressures are the slow ones)
        groups = [np.arange(c, n_p, chunks) for c in range(chunks)]
        results: list = [None] * n_p
        done = 0
        try:
            futs = {
                executor.submit(_sweep_group, design, solved[g], fr, keep_joints, options): g
                for g in groups
            }
            from concurrent.futures import as_completed

            for fut in as_completed(futs):
                g = futs[fut]
                for k, res in zip(g, fut.result()):
                    results[k] = res
                done += len(g)
                if progress is not None:
                    progress(done, n_p)
        finally:
            if own:
                executor.shutdown(wait=True, cancel_futures=True)
        n_nodes = n_p + 1
        em = np.empty(n_nodes)
        G = np.empty((n_nodes, n_eps))
        R = np.empty((n_nodes, n_eps))
        V = np.empty((n_nodes, n_eps))
        J = np.empty((n_nodes, n_eps, design.n_joints, 3)) if keep_joints else None
        for k, (eps_max, eps, F, rmax, vol, joints) in enumerate(results, start=1):
            em[k] = eps_max
            G[k] = F * np.sqrt(eps) / p_nodes[k]
            G[k, -1] = 0.0  # F = 0 at eps_max by definition
            R[k] = rmax
            V[k] = vol
            if J is not None:
                J[k] = joints
        # the p -> 0 limit: H = F sqrt(eps) / p extrapolated (cubic through the first 4 nodes)
        G[0] = 4 * G[1] - 6 * G[2] + 4 * G[3] - G[4] if n_p >= 4 else 3 * G[1] - 3 * G[2] + G[3]
        G[0, -1] = 0.0
        if design.has_rubber or design.has_bending:
            from ..energy import volume

            relaxed = design.relaxed_joints()
            em[0] = 0.0
            R[0] = max(design.r_mm, float(np.max(np.hypot(relaxed[:, 0], relaxed[:, 1]))))
            V[0] = float(volume(relaxed))
            if J is not None:
                J[0] = relaxed
        else:  # shape independent of p: F = p * g(eps)
            em[0], R[0], V[0] = em[1], R[1], V[1]
            if J is not None:
                J[0] = J[1]
        from .. import __version__
        from ..solver import DEFAULT_OPTIONS

        meta = {
            "format_version": FORMAT_VERSION,
            "package_version": __version__,
            "design": design.to_dict(),
            "design_hash": design.design_hash(),
            "resolution": {"p_kpa_max": p_kpa_max, "n_p": n_p, "n_eps": n_eps,
                           "p_scale_kpa": p_scale_kpa},
            "solver": {"method": "newton", "options": {**DEFAULT_OPTIONS, "eig": False,
                                                        **(options or {})}},
            "build_seconds": time.perf_counter() - t0,
            "workers": workers,
            "chunks": chunks,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        table = cls(design=design, p_kpa_max=p_kpa_max, p_scale_kpa=p_scale_kpa,
                    p_nodes_kpa=p_nodes, u_nodes=np.sqrt(fr), eps_max_nodes=em, g_nodes=G,
                    r_max_nodes=R, volume_nodes=V, joints=J, meta=meta)
        meta["content_hash"] = _content_hash(meta, table._arrays())
        return table

    # ---- persistence -------------------------------------------------------------------------
    def _arrays(self) -> dict[str, np.ndarray]:
        a = {
            "p_nodes_kpa": self.p_nodes_kpa,
            "u_nodes": self.u_nodes,
            "eps_max_nodes": self.eps_max_nodes,
            "g_nodes": self.g_nodes,
            "r_max_nodes": self.r_max_nodes,
            "volume_nodes": self.volume_nodes,
        }
        if self.joints is not None:
            a["joints"] = self.joints
        return a

    @property
    def content_hash(self) -> str:
        return _content_hash(self.meta, self._arrays())

    def save(self, path) -> Path:
        """Write the table to ``path`` (.npz; no pickled objects) atomically: a temporary file in
        the same directory, then ``os.replace``. Returns the path."""
        path = Path(path)
        meta = dict(self.meta)
        meta["content_hash"] = self.content_hash
        arrays = dict(self._arrays())
        arrays["meta_json"] = np.array(json.dumps(meta, sort_keys=True))
        with atomic_write(path) as f:
            np.savez_compressed(f, **arrays)
        return path

    @classmethod
    def load(cls, path, design: MuscleDesign | None = None) -> ForceTable:
        """Read a table written by :meth:`save`. Never unpickles (``allow_pickle=False``).

        Raises ValueError if the file is not a table, was written by another format version, its
        content hash does not match (corrupt or edited), or ``design`` is given and differs from
        the design the table was built for.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise
        except Exception as exc:  # zip or npy errors: not a table
            raise ValueError(f"{path}: not a readable force table ({exc})") from None
        if "meta_json" not in arrays:
            raise ValueError(f"{path}: not a force table (no metadata)")
        try:
            meta = json.loads(str(arrays.pop("meta_json")))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: table metadata is not valid JSON ({exc})") from None
        fv = meta.get("format_version")
        if fv != FORMAT_VERSION:
            raise ValueError(
                f"{path}: table format version {fv!r}, this hpam reads version {FORMAT_VERSION}; "
                "rebuild the table (hpam table build)"
            )
        want = _content_hash(meta, arrays)
        if meta.get("content_hash") != want:
            raise ValueError(f"{path}: content hash mismatch (file corrupt or modified)")
        try:
            tdesign = MuscleDesign.from_dict(meta["design"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{path}: table metadata has no valid design ({exc})") from None
        if design is not None and design.design_hash() != tdesign.design_hash():
            raise ValueError(
                f"{path}: table built for design {tdesign.design_hash()} "
                f"({_design_summary(tdesign)}), not for {design.design_hash()} "
                f"({_design_summary(design)})"
            )
        res = meta["resolution"]
        return cls(design=tdesign, p_kpa_max=float(res["p_kpa_max"]),
                   p_scale_kpa=float(res["p_scale_kpa"]), meta=meta, **arrays)

    def info(self) -> str:
        """A short human-readable summary."""
        d = self.design
        m = self.meta
        pm = self.p_kpa_max
        lines = [
            f"design {d.design_hash()}: {_design_summary(d)}",
            f"grid: {self.n_p} pressures in (0, {pm:g}] kPa (uniform in log(1 + p/"
            f"{self.p_scale_kpa:g} kPa), first {self.p_nodes_kpa[1]:.3g} kPa) x {self.n_eps} "
            f"contractions (u = sqrt(eps/eps_max) = i/{self.n_eps})",
            f"eps_max: {self.eps_max(self.p_nodes_kpa[1]):.4f} at {self.p_nodes_kpa[1]:.3g} kPa,"
            f" {self.eps_max(pm):.4f} at {pm:g} kPa",
            f"F at 0.5 eps_max, {pm:g} kPa: {self.force_n(0.5 * self.eps_max(pm), pm):.4g} N; "
            f"r_max at eps_max: {self.r_max_nodes[-1, -1]:.4g} mm",
            f"joints stored: {'yes' if self.joints is not None else 'no'}",
            f"format {m.get('format_version')}, hpam {m.get('package_version')}, built "
            f"{m.get('created', '?')} in {m.get('build_seconds', float('nan')):.2f} s, "
            f"content hash {m.get('content_hash', self.content_hash)}",
        ]
        return "\n".join(lines)


def _design_summary(d: MuscleDesign) -> str:
    return (f"r={d.r_mm:g} mm, h_max={d.h_max_mm:g} mm, alpha={d.alpha_deg:g} deg, "
            f"t={d.t_mm:g} mm, N={d.n_joints}, bending={'on' if d.has_bending else 'off'}")


def _sweep_group(design, p_kpa, fractions, keep_joints, options):
    """One unit of work of a build (runs in a worker): plain arrays back, so results pickle small.
    A failing group is retried one pressure at a time so the error names the pressure."""
    from ..sweep import sweep_pressures

    try:
        res = sweep_pressures(design, p_kpa, fractions, keep_joints=keep_joints, options=options)
    except ConvergenceError:
        res = []
        for pk in p_kpa:
            try:
                res += sweep_pressures(design, np.array([pk]), fractions,
                                       keep_joints=keep_joints, options=options)
            except ConvergenceError as exc:
                raise ConvergenceError(f"table build failed at p = {pk:g} kPa: {exc}") from None
    return [(r.eps_max, r.eps, r.force_n, r.r_max_mm, r.volume_mm3, r.joints) for r in res]


# ---------------------------------------------------------------------------------------------
# Cache and shipped tables
# ---------------------------------------------------------------------------------------------


def cache_dir() -> Path:
    """``$HPAM_CACHE_DIR`` or ``~/.cache/hpam``."""
    env = os.environ.get("HPAM_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "hpam"


def shipped_tables_dir() -> Path | None:
    """Where the tables of the Table 1 presets are: ``models/tables`` of a source checkout
    (next to the package), or ``<prefix>/share/hpam/tables`` of an installed wheel."""
    import sys

    here = Path(__file__).resolve().parent
    for cand in (here.parents[1] / "models" / "tables", Path(sys.prefix) / "share" / "hpam" / "tables"):
        if cand.is_dir():
            return cand
    return None


def _resolution(resolution: dict) -> dict:
    unknown = set(resolution) - set(RESOLUTION_KEYS)
    if unknown:
        raise ValueError(f"unknown table resolution keys {sorted(unknown)}; valid: "
                         f"{list(RESOLUTION_KEYS)}")
    r = {"p_kpa_max": DEFAULT_P_KPA_MAX, "n_p": DEFAULT_N_P, "n_eps": DEFAULT_N_EPS,
         "p_scale_kpa": DEFAULT_P_SCALE_KPA, **resolution}
    pm, n_p, n_eps, ps = _check_resolution(r["p_kpa_max"], r["n_p"], r["n_eps"], r["p_scale_kpa"])
    return {"p_kpa_max": pm, "n_p": n_p, "n_eps": n_eps, "p_scale_kpa": ps}


def table_filename(design: MuscleDesign, **resolution) -> str:
    """Cache file name: design hash + a hash of the resolution and format version."""
    r = _resolution(resolution)
    key = hashlib.sha256(json.dumps({**r, "format": FORMAT_VERSION}, sort_keys=True).encode())
    return f"table-{design.design_hash()}-{key.hexdigest()[:8]}.npz"


def get_table(
    design: MuscleDesign,
    *,
    executor: Executor | None = None,
    progress: Callable[[int, int], None] | None = None,
    use_shipped: bool = True,
    **resolution,
) -> ForceTable:
    """The table of ``design`` at ``resolution`` (keys p_kpa_max, n_p, n_eps, p_scale_kpa; defaults
    of :meth:`ForceTable.build`): a shipped table if one matches, else the on-disk cache
    (:func:`cache_dir`), else built, saved to the cache and returned. A cached file that no
    longer loads (old format, corrupt) is rebuilt."""
    if not isinstance(design, MuscleDesign):
        raise ValueError(f"design must be a MuscleDesign, got {type(design).__name__}")
    r = _resolution(resolution)
    name = table_filename(design, **r)
    candidates = []
    shipped = shipped_tables_dir() if use_shipped else None
    if shipped is not None:
        candidates.append(shipped / name)
    cached = cache_dir() / name
    candidates.append(cached)
    for c in candidates:
        if c.is_file():
            try:
                t = ForceTable.load(c, design=design)
            except ValueError:
                continue
            if t.resolution == r:
                return t
    t = ForceTable.build(design, executor=executor, progress=progress, **r)
    try:
        t.save(cached)
    except OSError:
        pass  # a read-only cache is not an error: the table is still returned
    return t


__all__ = [
    "DEFAULT_N_EPS",
    "DEFAULT_N_P",
    "DEFAULT_P_KPA_MAX",
    "DEFAULT_P_SCALE_KPA",
    "FORMAT_VERSION",
    "ForceTable",
    "cache_dir",
    "contraction_fractions",
    "get_table",
    "pressure_nodes",
    "shipped_tables_dir",
    "table_filename",
]
