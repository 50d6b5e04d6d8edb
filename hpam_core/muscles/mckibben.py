"""The McKibben muscle with end effects: a braid of helical fibers fixed to two lids, from the
h-PAM's energy principle.

Model (the h-PAM's, :mod:`hpam_core.model.energy`: inextensible fibers, rubber energy, pV). The relaxed
braid lies on the cylinder of radius r (the lids' radius) and length h0, its two strand families
at +-theta0 from the axis; its strands are clamped to the lids, so each keeps its length
b = h0 / cos(theta0). The rubber's reference state is the relaxed cylinder.

Braid kinematics. The two families cross each other, and at the crossings neither slides (a
woven braid; the pantograph picture behind Chou-Hannaford's formula): the braid is a
Chebyshev net of rhombic cells of fixed side l. On an axisymmetric shape the cell's diagonals
lie along the parallel and the meridian; with N strands per family, N cells span the parallel,
2 pi r / N = 2 l sin(beta) (beta from the meridian), so

    sin(beta) = r / R*,   R* = N l / pi = r0 / sin(theta0)     (the radius where cells close)

at every height, not a free angle: the braid's shape is its meridian alone. Along the meridian
(slant dm) a strand runs dm / cos(beta), so the one constraint is

    b = integral dm / sqrt(1 - r^2 / R*^2),

and each strand's winding, integral tan(beta) dm / r = b / R*, is then the same on every
meridian (the lids do not turn; no second constraint). On a uniform cylinder this is
Chou-Hannaford's braid (V = pi R*^2 b sin^2 cos, F = p pi R*^2 (3 cos^2(beta) - 1)), and
maximising p V over shapes at given b and h keeps the cylinder: per unit height V ~ R*^2 (1 - 1/u^2)
with u = 1 / cos(beta) the strand length per height, concave in u, so by Jensen any slow
modulation of a long braid loses volume (a wiggle also costs length through dm > dz). The lids
(r = r0 at both ends) neck it over about a diameter; the middle is Chou-Hannaford's cylinder at
its own angle, and the force at a given overall contraction approaches Chou-Hannaford's as
O(D / h) (the necks take a fixed share of strand and height). An earlier version took each
strand as an independent geodesic (Clairaut's r sin(beta) = const, the opposite trend: a braid's
angle grows with its radius, a geodesic's falls) with free Clairaut constant; that is not a
braid, and made the long cylinder a saddle that bulged.

Discretised: the meridian is a graph r(z) on M uniform heights between the lids (r = r0 at both
ends; mirror-symmetric about mid-height, as the lids are), cones between nodes (exact cone
volumes and the h-PAM's per-link rubber energy with the meridian stretch,
:func:`hpam_core.model.energy._rubber_link`, here with the cylinder as reference), the strand length by
the midpoint rule (O(M^-2)). At fixed height h the equilibrium maximises f = p V - E_rubber over
(r_1..r_{M-2}) subject to the strand length b (scipy SLSQP with exact gradients); the axial force
is the envelope derivative F = -df*/dh, from the KKT multiplier.

Checks: benchmarks/bench_muscle_types.py (section ch) prints, for t = 0 against length h / D, the
force's relative error to Chou-Hannaford at the same contraction (-90 % at h/D = 0.5, falling
as ~ -0.45 D / h: -3 % at h/D = 16) and to Chou-Hannaford at the mid-section's own radius,
p pi (2 R*^2 - 3 r_mid^2), which falls exponentially (-1 % at h/D = 8, -2e-4 at 16).
Fiber bending and stretch are neglected (a nylon braid: its strand count, diameter and modulus
then do not enter; a stated assumption).

Natural rubber: Ogden's three-term fit to Treloar's data (Ogden 1972, Proc. R. Soc. A 326, 565):
mu = (0.618, 0.00118, -0.00981) MPa, alpha = (1.3, 5.0, -2.0), mu0 = 0.414 MPa
(:data:`NATURAL_RUBBER`); the prediction's sensitivity to it is in the benchmark.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from ..infra.blas import single_thread_blas
from ..model.design import OgdenMaterial
from ..model.energy import _Constants, _rubber_link, _volume_link
from ._checks import positive
from .tabulated import TabulatedMuscle

NATURAL_RUBBER = OgdenMaterial(mu_mpa=(0.618, 0.00118, -0.00981), alpha=(1.3, 5.0, -2.0))
"""Ogden (1972) fit of Treloar's natural-rubber data (MPa, dimensionless)."""

RESTARTS = 6  # SLSQP restarts from its own end point while not stationary
THETA0_MAX_DEG = 45.0  # the range tested (Chou-Hannaford's free stroke is 18 % at 45 deg)
X_MIN = 0.3  # radius bounds, r / r0: necking below 0.3 r0 is never an optimum of a pressurised
U_MAX = 0.995  # tube; r < R* (beta < 90 deg, cells not closed), 0.995 keeps 1/cos(beta) finite


@dataclass(frozen=True)
class McKibbenDesign:
    """A McKibben muscle between two lids (SI-like mm / MPa units).

    r_mm         lid radius = relaxed braid radius, > 0
    h_mm         free braid length between the lids (relaxed), > 0
    theta0_deg   relaxed braid angle from the axis, in (0, 45] deg
    t_mm         rubber tube wall, >= 0 (0: no rubber, the Chou-Hannaford limit's wall)
    n_nodes      meridian nodes M, >= 5
    ogden        the tube's rubber (default natural rubber, :data:`NATURAL_RUBBER`)
    lid_mm       thickness of each lid (rigid, adds 2 lid_mm to the overall length the
                 contraction is quoted against), >= 0
    """

    r_mm: float = 25.0
    h_mm: float = 50.0
    theta0_deg: float = 25.0
    t_mm: float = 1.0
    n_nodes: int = 41
    ogden: OgdenMaterial = field(default_factory=lambda: NATURAL_RUBBER)
    lid_mm: float = 0.0

    def __post_init__(self) -> None:
        for name in ("r_mm", "h_mm"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        t = float(self.theta0_deg)
        if not (math.isfinite(t) and 0.0 < t <= THETA0_MAX_DEG):
            raise ValueError(f"theta0_deg must be in (0, {THETA0_MAX_DEG:g}] deg, got {t!r}")
        for name in ("t_mm", "lid_mm"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if self.t_mm > 0.5 * self.r_mm:
            raise ValueError(f"t_mm must be <= r_mm / 2 (a thin tube), got {self.t_mm}")
        if isinstance(self.n_nodes, bool) or not isinstance(self.n_nodes, int) or not (
                5 <= self.n_nodes <= 2000):
            raise ValueError(f"n_nodes must be an integer in [5, 2000], got {self.n_nodes!r}")
        if not isinstance(self.ogden, OgdenMaterial):
            raise ValueError("ogden must be an OgdenMaterial")

    @property
    def fiber_length_mm(self) -> float:
        return self.h_mm / math.cos(math.radians(self.theta0_deg))

    @property
    def braid_radius_mm(self) -> float:
        """R* = r / sin(theta0): the radius at which the braid's cells close (beta = 90 deg)."""
        return self.r_mm / math.sin(math.radians(self.theta0_deg))

    @property
    def winding_rad(self) -> float:
        """Each strand's winding between the lids, b / R* = h tan(theta0) / r (rad), the same
        on every meridian the braid takes (the lids do not turn)."""
        return self.fiber_length_mm / self.braid_radius_mm

    @property
    def overall_mm(self) -> float:
        """Overall length with the lids, h_mm + 2 lid_mm."""
        return self.h_mm + 2.0 * self.lid_mm


@dataclass(frozen=True)
class McKibbenState:
    """One equilibrium: height h_mm, force F (N), meridian r (M,) and z (M,) in mm, the braid
    angle from the meridian at the nodes beta (M,) in deg (sin(beta) = r / R*), volume (mm^3),
    r_max (mm), objective f (N mm), converged flag and message."""

    h_mm: float
    force_n: float
    r_mm: NDArray
    z_mm: NDArray
    beta_deg: NDArray
    volume_mm3: float
    r_max_mm: float
    f_nmm: float
    converged: bool
    message: str


class _Problem:
    def __init__(self, d: McKibbenDesign, p_kpa: float):
        self.d = d
        self.M = d.n_nodes
        self.p = p_kpa * 1e-3  # MPa
        L0 = d.h_mm / (self.M - 1)
        r0 = np.full(self.M, d.r_mm)
        merged: dict[float, float] = {}
        for m_, a_ in zip(d.ogden.mu_mpa, d.ogden.alpha):
            merged[a_] = merged.get(a_, 0.0) + m_
        self.k = _Constants(
            r0=r0, dz0=L0, L0=np.full(self.M - 1, L0),
            area_t=np.full(self.M - 1, 2.0 * math.pi * d.r_mm * L0 * d.t_mm),
            c_bend=0.0, delta2=0.0, phi_end=0.0,
            mu=np.array([merged[a] for a in merged]), alpha=np.array(list(merged)))
        self.b = d.fiber_length_mm
        self.Rs = d.braid_radius_mm
        # mirror symmetry about mid-height (symmetric lids): interior node i and M-1-i share
        # one unknown; S maps the unknowns to the interior radii
        n_int = self.M - 2
        k = (self.M - 1) // 2
        S = np.zeros((n_int, k))
        for i in range(1, self.M - 1):
            S[i - 1, min(i, self.M - 1 - i) - 1] = 1.0
        self.S = S
        self.n = k

    def _r(self, x):
        r = np.empty(self.M)
        r[0] = r[-1] = self.d.r_mm
        r[1:-1] = (self.S @ x) * self.d.r_mm
        return r

    def parts(self, x, h):
        """f, grad f (over x), constraint (1,), jacobian (1, n), all at height h."""
        r = self._r(x)
        R0 = self.d.r_mm
        M = self.M
        z = np.linspace(0.0, h, M)
        ra, rb, za, zb = r[:-1], r[1:], z[:-1], z[1:]
        v, gv, _ = _volume_link(ra, za, rb, zb, 1)
        if self.d.t_mm > 0:
            e, ge, _ = _rubber_link(ra, za, rb, zb, self.k, "meridian", 1)
        else:
            e, ge = np.zeros_like(v), np.zeros_like(gv)
        f = self.p * v.sum() - e.sum()
        gl = self.p * gv - ge  # (L, 4) over (ra, za, rb, zb)
        gr = np.zeros(M)
        gr[:-1] += gl[:, 0]
        gr[1:] += gl[:, 2]
        # braid length: d(fiber) = dm / cos(beta), sin(beta) = r / R*; midpoint rule
        dr, dz = rb - ra, zb - za
        m = np.sqrt(dr * dr + dz * dz)
        u = 0.5 * (ra + rb) / self.Rs
        g = np.sqrt(1.0 - u * u)
        dl = m / g
        dl_du = m * u / g**3
        Jl = np.zeros(M)
        Jl[:-1] += -dr / m / g + 0.5 * dl_du / self.Rs
        Jl[1:] += dr / m / g + 0.5 * dl_du / self.Rs
        St = self.S.T
        grad = St @ gr[1:-1] * R0
        J = (St @ Jl[1:-1] * R0)[None, :]
        cons = np.array([dl.sum() - self.b])
        return f, grad, cons, J, v.sum(), r, z


def solve_mckibben(d: McKibbenDesign, p_kpa: float, h_mm: float,
                   x0: NDArray | None = None) -> tuple[McKibbenState, NDArray]:
    """Equilibrium at height ``h_mm`` (mm, <= d.h_mm) and pressure ``p_kpa`` (> 0, kPa).
    Returns the state and the solution vector (a warm start for the next call)."""
    p = positive("p_kpa", p_kpa)
    h = positive("h_mm", h_mm)
    if h > d.h_mm * (1 + 1e-12):
        raise ValueError(f"h_mm must be in (0, {d.h_mm}] (the relaxed braid), got {h_mm}")
    P = _Problem(d, p)
    scale = P.p * math.pi * d.r_mm ** 2 * d.h_mm
    n = P.n
    if x0 is None:
        x0 = np.ones(n)
    cache = {}

    def get(x):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = P.parts(x, h)
        return cache[key]

    with single_thread_blas():  # SLSQP's dense algebra: threads cost 100x on a loaded machine
        for _ in range(RESTARTS + 1):  # a restart resets SLSQP's quasi-Newton Hessian
            res = _minimize(get, scale, x0, n, d.h_mm, U_MAX * P.Rs / d.r_mm)
            st, x = _state(P, d, res, res.x, h)
            if st.converged:
                break
            x0 = x
    return st, x


def _minimize(get, scale, x0, n, h0, x_max):
    bounds = [(X_MIN, x_max)] * n
    return optimize.minimize(
        lambda x: -get(x)[0] / scale, x0, jac=lambda x: -get(x)[1] / scale, method="SLSQP",
        bounds=bounds,
        constraints=[{"type": "eq", "fun": lambda x: get(x)[2] / h0,
                      "jac": lambda x: get(x)[3] / h0}],
        options={"ftol": 1e-14, "maxiter": 2000})


def _state(P, d, res, x, h):
    f, g, cons, J, V, r, z = P.parts(x, h)
    # KKT: grad f = J^T lam; F = -df*/dh = -(d_h f - lam . d_h cons) at fixed x (central FD of
    # the explicit h dependence, which is smooth)
    lam = np.linalg.lstsq(J.T, g, rcond=None)[0]
    stat = float(np.linalg.norm(g - J.T @ lam) / max(np.linalg.norm(g), 1e-300))
    dh = 1e-6 * d.h_mm
    fp, _, cp, *_ = P.parts(x, h + dh)
    fm, _, cm, *_ = P.parts(x, h - dh)
    dfdh = (fp - fm) / (2 * dh) - lam @ ((cp - cm) / (2 * dh))
    feas = float(abs(cons[0]) / P.b)
    ok = bool(res.success) and feas < 1e-8 and stat < 1e-5
    msg = f"{res.message}; constraint {feas:.1e}, stationarity {stat:.1e}"
    beta = np.degrees(np.arcsin(np.clip(r / P.Rs, 0.0, 1.0)))
    st = McKibbenState(h_mm=h, force_n=float(-dfdh), r_mm=r, z_mm=z, beta_deg=beta,
                       volume_mm3=float(V), r_max_mm=float(r.max()), f_nmm=float(f),
                       converged=ok, message=msg)
    return st, x


def force_curve(d: McKibbenDesign, p_kpa: float, eps) -> list[McKibbenState]:
    """Equilibria at the braid contractions ``eps`` (increasing, of the free length h_mm), by
    continuation from the relaxed cylinder. A point that does not converge raises RuntimeError."""
    out, x = [], None
    for e in np.asarray(eps, dtype=float):
        st, x = solve_mckibben(d, p_kpa, d.h_mm * (1.0 - e), x)
        if not st.converged:
            raise RuntimeError(f"McKibben solve did not converge at eps = {e:g}, "
                               f"p = {p_kpa:g} kPa: {st.message}")
        out.append(st)
    return out


def free_contraction(d: McKibbenDesign, p_kpa: float, *, eps_hi: float = 0.45) -> float:
    """Free (unloaded) braid contraction at p_kpa: the eps where F = 0 (brentq on F(eps), with a
    continuation scan for the bracket). Of the free length h_mm; the overall figure is
    eps h_mm / overall_mm."""
    grid = np.linspace(0.002, eps_hi, 24)
    warm = {"x": None}

    def F(ee):
        s, warm["x"] = solve_mckibben(d, p_kpa, d.h_mm * (1 - ee), warm["x"])
        return s.force_n

    prev = None
    for e in grid:
        if F(e) <= 0.0:
            if prev is None:
                raise RuntimeError(f"F <= 0 already at eps = {e} ({p_kpa} kPa)")
            return float(optimize.brentq(F, prev, e, xtol=1e-7))
        prev = e
    raise RuntimeError(f"no free contraction below eps = {eps_hi} at {p_kpa} kPa")


def mckibben_muscle(d: McKibbenDesign, *, p_kpa_max: float = 100.0, n_p: int = 6,
                    n_s: int = 17) -> TabulatedMuscle:
    """The McKibben with end effects as a robot's muscle (a :class:`TabulatedMuscle`): free
    contraction at n_p pressures (uniform up to p_kpa_max) and force, r_max, volume at n_s
    contractions of each. The tendon runs between the lids' inner faces: h_max = d.h_mm.
    Cost ~ n_p (n_s + 12) solves (~0.05-0.3 s each)."""
    pm = positive("p_kpa_max", p_kpa_max)
    for name, v, lo in (("n_p", n_p, 1), ("n_s", n_s, 3)):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= 200:
            raise ValueError(f"{name} must be an integer in [{lo}, 200], got {v!r}")
    P = np.linspace(pm / n_p, pm, n_p)
    s = np.linspace(0.0, 1.0, n_s)
    em, F, R, V = [], [], [], []
    for p in P:
        e = free_contraction(d, float(p))
        sts = force_curve(d, float(p), np.maximum(s[:-1] * e, 1e-6))
        st_top, _ = solve_mckibben(d, float(p), d.h_mm * (1 - e))
        sts.append(st_top)
        em.append(e)
        F.append([0.0 if k == n_s - 1 else max(st.force_n, 0.0) for k, st in enumerate(sts)])
        R.append([st.r_max_mm for st in sts])
        V.append([st.volume_mm3 for st in sts])
    meta = {"model": "hpam_core.muscles.mckibben", "design": {
        k: getattr(d, k) for k in ("r_mm", "h_mm", "theta0_deg", "t_mm", "n_nodes", "lid_mm")},
        "ogden": {"mu_mpa": list(d.ogden.mu_mpa), "alpha": list(d.ogden.alpha)}}
    return TabulatedMuscle(r_mm=d.r_mm, h_max_mm=d.h_mm, p_nodes_kpa=P, eps_max_nodes=np.array(em),
                           force_nodes=np.array(F), r_max_nodes=np.array(R),
                           volume_nodes=np.array(V), metadata=meta)


__all__ = [
    "NATURAL_RUBBER",
    "McKibbenDesign",
    "McKibbenState",
    "force_curve",
    "free_contraction",
    "mckibben_muscle",
    "solve_mckibben",
]
