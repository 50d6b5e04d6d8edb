"""The equilibrium problem of one fiber in Cartesian coordinates: variables, constraints, starts.

Maximise f(P) = pV - E_rubber - N_fiber E_fiber (eq. 3) over the joints P (N, 3) of one fiber,
joint 1 fixed at (r, 0, 0), joint N at (r cos a, r sin a, h), subject to one constraint per link,
c_k = (|P_{k+1} - P_k|^2 - L^2) / (2L) = 0 (k = 1..N-1), and to the azimuth bounds (16) held as
equalities while active. The solver minimises g = -f; multipliers lam satisfy
grad g + J^T lam = 0. Free variables: the interior joints 2..N-1, plus z_N when the height is
free (maximum contraction); for alpha = 0 the y coordinates are not variables (the fiber lies in
the plane y = 0).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..model.design import MuscleDesign
from ..model.energy import objective
from .options import AZIMUTH_TOL, VERTICAL_LINK
from .pattern import KKTPattern, kkt_pattern


class ChainProblem:
    """Free variables, constraints and Lagrangian Hessian of one solve (``h_mm`` None: free
    height). Holds the active set of azimuth bounds and the function-evaluation counter."""

    def __init__(self, design: MuscleDesign, p_kpa: float, h_mm: float | None):
        self.d = design
        self.p_kpa = p_kpa
        self.h_mm = h_mm  # None: free height
        self.p_mpa = p_kpa / 1000.0
        self.N = design.n_joints
        self.L = design.link_mm
        a = design.alpha_rad
        r = design.r_mm
        self.A = np.array([r, 0.0, 0.0])
        self.B = np.array([r * math.cos(a), r * math.sin(a), 0.0 if h_mm is None else h_mm])
        self.free_h = h_mm is None
        N = self.N
        cols = list(range(3, 3 * (N - 1)))
        if design.alpha_deg == 0.0:
            # bounds (16) read 0 <= theta <= pi, i.e. dy >= 0 for every link, and sum dy = 0:
            # the fiber lies in the plane y = 0, so the y coordinates are not variables
            cols = [c for c in cols if c % 3 != 1]
        if self.free_h:
            cols.append(3 * (N - 1) + 2)
        self.cols = np.array(cols)
        self._contiguous = design.alpha_deg != 0.0 and not self.free_h
        self._template = np.concatenate([self.A, np.zeros(3 * (N - 2)), self.B])
        self.n = len(cols)
        self.active: list[tuple[int, int]] = []  # azimuth bounds (16) held as equalities
        beta = design.alpha_rad + math.pi
        # b_lo = dy >= 0 (theta >= 0), b_hi = sin(beta) dx - cos(beta) dy >= 0 (theta <= beta)
        self._bound_dir = np.array([[0.0, 1.0], [math.sin(beta), -math.cos(beta)]])
        self._beta = beta
        self.nfev = 0
        self._pattern_key: tuple | None = None  # active set of the cached banded KKT pattern
        self._pattern = None
        # constant Hessian pattern of the link constraints: c_k = (|d_k|^2 - L^2) / (2L)
        k = np.arange(N - 1)
        self._k = k
        n3 = 3 * N
        j = np.arange(n3)
        self._diag_idx = j * n3 + j
        o = np.arange(3 * (N - 1))
        self._off_idx = o * n3 + o + 3
        self._off_idx_t = (o + 3) * n3 + o

    @property
    def m(self) -> int:
        """Number of equality constraints: N - 1 links, then the active azimuth bounds."""
        return self.N - 1 + len(self.active)

    def joints(self, x: np.ndarray) -> np.ndarray:
        """Free variables (n,) -> joints (N, 3) in mm."""
        P = self._template.copy()
        P[self.cols] = x
        return P.reshape(self.N, 3)

    def pack(self, P: np.ndarray) -> np.ndarray:
        """Joints (N, 3) -> free variables (n,)."""
        return np.asarray(P, dtype=float).reshape(-1)[self.cols].copy()

    def value(self, x) -> float:
        """g = -f (N mm) at the free variables x (counts one function evaluation)."""
        self.nfev += 1
        f, _, _ = objective(self.joints(x), self.d, self.p_mpa, 0)
        return -float(f)

    def cons_values(self, P) -> np.ndarray:
        """c (m,) in mm: link lengths, then the active bounds (no Jacobian)."""
        D = np.diff(P, axis=0)
        c = (np.einsum("ij,ij->i", D, D) - self.L**2) / (2.0 * self.L)
        if self.active:
            links = np.array([a[0] for a in self.active])
            dirs = self._bound_dir[[a[1] for a in self.active]]
            c = np.concatenate([c, np.einsum("ij,ij->i", D[links, :2], dirs)])
        return c

    def cons(self, P) -> tuple[np.ndarray, np.ndarray]:
        """c (m,) in mm and the full Jacobian (m, 3N): link lengths, then the active bounds."""
        D = np.diff(P, axis=0)
        c = (np.einsum("ij,ij->i", D, D) - self.L**2) / (2.0 * self.L)
        N = self.N
        J = np.zeros((self.m, N, 3))
        k = self._k
        J[k, k] = -D / self.L
        J[k, k + 1] = D / self.L
        if self.active:
            links = np.array([a[0] for a in self.active])
            dirs = self._bound_dir[[a[1] for a in self.active]]
            c = np.concatenate([c, np.einsum("ij,ij->i", D[links, :2], dirs)])
            rows = np.arange(N - 1, self.m)
            J[rows, links, :2] = -dirs
            J[rows, links + 1, :2] = dirs
        return c, J.reshape(self.m, 3 * N)

    def pattern(self) -> KKTPattern:
        """The banded KKT index arrays (:class:`.pattern.KKTPattern`) of the current active set."""
        key = tuple(self.active)
        if key != self._pattern_key:
            self._pattern = kkt_pattern(self.N, self.d.alpha_deg == 0.0, self.free_h, key)
            self._pattern_key = key
        return self._pattern

    def cons_sparse(self, P) -> tuple[np.ndarray, np.ndarray]:
        """c (m,) in mm and the nonzeros of the Jacobian on the free variables, in the order of
        :meth:`pattern` (``jrows``, ``jcols``)."""
        D = np.diff(P, axis=0)
        c = (np.einsum("ij,ij->i", D, D) - self.L**2) / (2.0 * self.L)
        DL = D / self.L
        vals = [np.concatenate([-DL, DL], axis=1).ravel()]
        if self.active:
            links = np.array([a[0] for a in self.active])
            dirs = self._bound_dir[[a[1] for a in self.active]]
            c = np.concatenate([c, np.einsum("ij,ij->i", D[links, :2], dirs)])
            vals.append(np.concatenate([-dirs, dirs], axis=1).ravel())
            return c, np.concatenate(vals)[self.pattern().jkeep]
        return c, vals[0][self.pattern().jkeep]

    def lagrangian_band(self, Hband: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """H + sum_k lam_k Hess(c_k) in the full lower band (HESS_KD + 1, 3N) (consumed)."""
        s = lam[: self.N - 1] / self.L
        Hband[0] += np.repeat(np.concatenate([s, [0.0]]) + np.concatenate([[0.0], s]), 3)
        Hband[3, : 3 * (self.N - 1)] -= np.repeat(s, 3)
        return Hband

    def violated_bounds(self, P, tol: float = AZIMUTH_TOL) -> list[tuple[int, int]]:
        """Links not held whose azimuth left [0, alpha + pi] (bounds 16), with the nearer side."""
        held = {a[0] for a in self.active}
        return [v for v in azimuth_violations(self.d, P, tol) if v[0] not in held]

    def update_active(self, P) -> bool:
        """Release held links that crossed to the opposite ray of their bound line (they are then
        inside the bounds), add links that left the bounds. True if the set changed."""
        D = np.diff(P, axis=0)[:, :2]
        rays = np.array([[1.0, 0.0], [math.cos(self._beta), math.sin(self._beta)]])
        keep = [a for a in self.active if D[a[0]] @ rays[a[1]] > 0.0]
        changed = len(keep) != len(self.active)
        self.active[:] = keep
        new = self.violated_bounds(P)
        self.active.extend(new)
        return changed or bool(new)

    def lagrangian_hessian(self, H: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """(H + sum_k lam_k Hess(c_k)) restricted to the free variables. H: (3N, 3N), consumed."""
        s = lam[: self.N - 1] / self.L  # the bounds are linear: no curvature
        Hf = H.reshape(-1)
        Hf[self._diag_idx] += np.repeat(np.concatenate([s, [0.0]]) + np.concatenate([[0.0], s]), 3)
        s3 = np.repeat(s, 3)
        Hf[self._off_idx] -= s3
        Hf[self._off_idx_t] -= s3
        if self._contiguous:
            return H[3 : 3 * (self.N - 1), 3 : 3 * (self.N - 1)]
        return H[np.ix_(self.cols, self.cols)]

    def force(self, G_full: np.ndarray, lam: np.ndarray, P: np.ndarray) -> float:
        """F = -df*/dh = d(g + lam.c)/dz_N in N, with g = -f (envelope theorem)."""
        dz_last = P[-1, 2] - P[-2, 2]
        return float(G_full[-1] + lam[self.N - 2] * dz_last / self.L)


def azimuth_violations(design: MuscleDesign, P: np.ndarray, tol: float = AZIMUTH_TOL):
    """(link, side) of each link whose azimuth is outside the closed bounds (16), [0, alpha + pi];
    side 0 is the theta = 0 bound, 1 the theta = alpha + pi bound (the nearer one). Vertical
    links have no azimuth and never violate."""
    D = np.diff(P, axis=0)
    rho = np.hypot(D[:, 0], D[:, 1])
    beta = design.alpha_rad + math.pi
    th = np.mod(np.arctan2(D[:, 1], D[:, 0]), 2 * np.pi)
    bad = (rho > VERTICAL_LINK * design.link_mm) & (th > beta + tol) & (th < 2 * np.pi - tol)
    return [(int(k), 1 if th[k] - beta < 2 * np.pi - th[k] else 0) for k in np.nonzero(bad)[0]]


# ---------------------------------------------------------------------------------------------
# Starts
# ---------------------------------------------------------------------------------------------


def initial_shape(design: MuscleDesign, h_mm: float) -> np.ndarray:
    """A feasible-ish (N, 3) start at height h: the straight fiber compressed to h and bulged
    radially (a sine profile) until its length is the fiber's, resampled at equal arc length."""
    return _initial_shape(design, float(h_mm)).copy()


@functools.lru_cache(maxsize=256)
def _initial_shape(design: MuscleDesign, h_mm: float) -> np.ndarray:
    # cached: a maximum-contraction solve always starts at guess_h_min (pressure-independent)
    N = design.n_joints
    a = design.alpha_rad
    r = design.r_mm
    s = np.linspace(0.0, 1.0, 121)[:, None]
    A = np.array([r, 0.0, 0.0])
    B = np.array([r * math.cos(a), r * math.sin(a), h_mm])
    line = (1.0 - s) * A + s * B
    rad = np.hypot(line[:, 0], line[:, 1])
    nrm = np.zeros_like(line)
    nrm[:, 0] = line[:, 0] / rad
    nrm[:, 1] = line[:, 1] / rad
    bump = np.sin(np.pi * s) * nrm
    total = design.fiber_length_mm
    # curve length for a range of bulge amplitudes at once, then interpolate the amplitude
    b = total * np.linspace(0.0, 1.0, 65) ** 2
    curves = line[None] + b[:, None, None] * bump[None]
    dc = np.diff(curves, axis=1)
    lengths = np.sqrt(np.einsum("bsk,bsk->bs", dc, dc)).sum(axis=1)
    bb = float(np.interp(total, lengths, b))
    c = line + bb * bump
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
    t = np.linspace(0.0, arc[-1], N)
    out = np.stack([np.interp(t, arc, c[:, j]) for j in range(3)], -1)
    out.setflags(write=False)
    return out


def resample_chain(P: np.ndarray, n_joints: int) -> np.ndarray:
    """The chain P (M, 3) resampled to ``n_joints`` joints at equal arc length along the cubic
    spline through its joints (parametrised by their arc length): a start for a finer solve.
    A linear resample would put the coarse chain's corners into single fine joints, where the
    bending energy (stiffness ~ 1/L) would turn the start indefinite."""
    from scipy.interpolate import CubicSpline

    P = np.asarray(P, dtype=float)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    t = np.linspace(0.0, arc[-1], n_joints)
    Q = CubicSpline(arc, P, axis=0)(t)
    Q[0], Q[-1] = P[0], P[-1]
    return Q


def guess_h_min(design: MuscleDesign) -> float:
    """A start height (mm) for the maximum-contraction solve (the straight-fiber trend of the
    notes: eps_max ~ 0.54 x / (x + 3), x = h_max / r)."""
    x = design.h_max_mm / design.r_mm
    eps = 0.54 * x / (x + 3.0)
    return design.h_max_mm * (1.0 - eps)


def extrapolate(prev: list[tuple[float, np.ndarray]], h: float, h_max: float) -> np.ndarray | None:
    """Lagrange extrapolation of the last (up to 3) shapes to height h, in u = sqrt(eps): the
    shapes move like sqrt(eps) near the relaxed state and are smooth in u, so the next start is
    O(step^k) from its answer with k previous points."""
    if not prev:
        return None
    us = [math.sqrt(max(1.0 - hp / h_max, 0.0)) for hp, _ in prev]
    u = math.sqrt(max(1.0 - h / h_max, 0.0))
    out = np.zeros_like(prev[0][1])
    for i, (ui, (_, Pi)) in enumerate(zip(us, prev)):
        w = 1.0
        for j, uj in enumerate(us):
            if j != i:
                w *= (u - uj) / (ui - uj)
        out += w * Pi
    return out
