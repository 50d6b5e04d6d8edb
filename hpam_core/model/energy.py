"""The energy model of one h-PAM (paper Section III, eqs. 3 and 7-14), with exact derivatives.

Everything is a pure function of the fiber's joint positions ``P`` of shape (N, 3) or batched
(B, N, 3), in mm. The muscle is axisymmetric: volume and rubber energy depend on each joint's
radius r_i = sqrt(x_i^2 + y_i^2) and height z_i only (the meridian), fiber bending on the link
elevation angles phi_k = atan2(dz_k, rho_k).

Objective (eq. 3, with the pressure that eq. 15 drops):
    f = p V - E_rubber - N_fiber E_fiber            [N mm], p in MPa, V in mm^3.

Gradients are returned with the shape of P; Hessians as (..., 3N, 3N). Outside the admissible set
(a joint on the axis, or with the "paper" stretch a link whose dz <= 0) the rubber energy is +inf
and f is -inf, never NaN.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .design import MuscleDesign

_PI3 = math.pi / 3.0


@dataclass(frozen=True)
class EnergyTerms:
    """Objective and its parts at one shape (all N mm except volume in mm^3)."""

    f: float
    volume_mm3: float
    e_rubber: float
    e_fiber: float  # total bending energy of all fibers, N_fiber * sum_i E_fiber,i


@dataclass(frozen=True)
class _Constants:
    r0: np.ndarray  # (N,) relaxed joint radii
    dz0: float  # relaxed dz of every link
    L0: np.ndarray  # (N-1,) relaxed meridian slant length (eq. 10)
    area_t: np.ndarray  # (N-1,) pi (r0_i + r0_{i+1}) L0_i t: shell volume of each cone
    c_bend: float  # N_fiber * E I / (2 L)
    delta2: float  # (BEND_DELTA * L)^2, mm^2
    phi_end: float  # clamped end elevation (eq. 14: phi_0 = phi_N = theta)
    mu: np.ndarray
    alpha: np.ndarray


@functools.lru_cache(maxsize=256)
def constants(design: MuscleDesign) -> _Constants:
    P0 = design.relaxed_joints()
    r0 = np.hypot(P0[:, 0], P0[:, 1])
    dz0 = design.h_max_mm / (design.n_joints - 1)
    L0 = np.hypot(np.diff(r0), dz0)
    area_t = math.pi * (r0[:-1] + r0[1:]) * L0 * design.t_mm
    c_bend = design.n_fibers * design.bending_stiffness_nmm2 / (2.0 * design.link_mm)
    # merge Ogden terms with equal exponents (Table 1 has two at 3.275): fewer powers per call
    merged: dict[float, float] = {}
    for m_, a_ in zip(design.ogden.mu_mpa, design.ogden.alpha):
        merged[a_] = merged.get(a_, 0.0) + m_
    alpha = np.array(list(merged))
    mu = np.array([merged[a_] for a_ in merged])
    for a in (r0, L0, area_t, alpha, mu):
        a.setflags(write=False)
    return _Constants(
        r0=r0,
        dz0=dz0,
        L0=L0,
        area_t=area_t,
        c_bend=c_bend,
        delta2=(BEND_DELTA * design.link_mm) ** 2,
        # the clamped end angle theta through the same regularised elevation, so that the
        # straight relaxed fiber has exactly zero bending energy
        phi_end=math.atan2(dz0, math.hypot(design.chord_mm / (design.n_joints - 1),
                                           BEND_DELTA * design.link_mm)),
        mu=mu,
        alpha=alpha,
    )


# ---------------------------------------------------------------------------------------------
# Meridian terms: functions of (r_i, z_i); derivatives returned per joint as (B, N, 2) and
# (B, N, 2, N, 2) would be wasteful, so per link: grad (B, L, 4), Hess (B, L, 4, 4) over
# q = (r_a, z_a, r_b, z_b), assembled later.
# ---------------------------------------------------------------------------------------------


def _volume_link(ra, za, rb, zb, order):
    dz = zb - za
    S = ra * ra + ra * rb + rb * rb
    v = _PI3 * dz * S
    if order == 0:
        return v, None, None
    g = np.stack([_PI3 * dz * (2 * ra + rb), -_PI3 * S, _PI3 * dz * (ra + 2 * rb), _PI3 * S], -1)
    if order == 1:
        return v, g, None
    H = np.zeros(ra.shape + (4, 4))
    a = _PI3 * (2 * ra + rb)
    b = _PI3 * (ra + 2 * rb)
    H[..., 0, 0] = 2 * _PI3 * dz
    H[..., 2, 2] = 2 * _PI3 * dz
    H[..., 0, 2] = H[..., 2, 0] = _PI3 * dz
    H[..., 0, 1] = H[..., 1, 0] = -a
    H[..., 0, 3] = H[..., 3, 0] = a
    H[..., 2, 1] = H[..., 1, 2] = -b
    H[..., 2, 3] = H[..., 3, 2] = b
    return v, g, H


def _ogden_w(l1, l2, mu, alpha, order):
    """W(l1, l2, 1/(l1 l2)) and its derivatives in (l1, l2). Inputs must be > 0."""
    l1e = l1[..., None]
    l2e = l2[..., None]
    p1 = l1e**alpha
    p2 = l2e**alpha
    p3 = (l1e * l2e) ** (-alpha)
    w = (p1 + p2 + p3 - 3.0) @ (mu / alpha)
    if order == 0:
        return w, None
    i1 = 1.0 / l1
    i2 = 1.0 / l2
    w1 = ((p1 - p3) @ mu) * i1
    w2 = ((p2 - p3) @ mu) * i2
    if order == 1:
        return w, (w1, w2)
    w11 = (p1 @ (mu * (alpha - 1)) + p3 @ (mu * (alpha + 1))) * (i1 * i1)
    w22 = (p2 @ (mu * (alpha - 1)) + p3 @ (mu * (alpha + 1))) * (i2 * i2)
    w12 = (p3 @ (mu * alpha)) * (i1 * i2)
    return w, (w1, w2, w11, w12, w22)


def _rubber_link(ra, za, rb, zb, k: _Constants, stretch: str, order):
    """Rubber energy of each link (eq. 8) in N mm; +inf outside the admissible set.
    Derivatives over q = (r_a, z_a, r_b, z_b): grad (..., Lk, 4), Hess (..., Lk, 4, 4)."""
    r0a = k.r0[:-1]
    l1 = ra / r0a
    dz = zb - za
    if stretch == "paper":
        l2 = dz / k.dz0
    else:
        dr = rb - ra
        m = np.sqrt(dr * dr + dz * dz)
        l2 = m / k.L0
    ok = (l1 > 0) & (l2 > 0)
    allok = bool(ok.all())
    if not allok:
        l1 = np.where(ok, l1, 1.0)
        l2 = np.where(ok, l2, 1.0)
    w, dw = _ogden_w(l1, l2, k.mu, k.alpha, order)
    e = k.area_t * w
    if not allok:
        e = np.where(ok, e, np.inf)
    if order == 0:
        return e, None, None
    # dl2/dq
    J2 = np.empty(ra.shape + (4,))
    if stretch == "paper":
        J2[..., 0] = 0.0
        J2[..., 2] = 0.0
        J2[..., 1] = -1.0 / k.dz0
        J2[..., 3] = 1.0 / k.dz0
    else:
        ms = np.where(m > 0, m, 1.0)
        er, ez = dr / ms, dz / ms
        J2[..., 2] = er / k.L0
        J2[..., 3] = ez / k.L0
        J2[..., 0] = -J2[..., 2]
        J2[..., 1] = -J2[..., 3]
    w1, w2 = dw[0], dw[1]
    a = k.area_t if allok else np.where(ok, k.area_t, 0.0)
    g = (a * w2)[..., None] * J2
    g[..., 0] += a * w1 / r0a
    if order == 1:
        return e, g, None
    w11, w12, w22 = dw[2], dw[3], dw[4]
    H = (a * w22)[..., None, None] * (J2[..., :, None] * J2[..., None, :])
    c12 = (a * w12 / r0a)[..., None] * J2
    H[..., 0, :] += c12
    H[..., :, 0] += c12
    H[..., 0, 0] += a * w11 / (r0a * r0a)
    if stretch != "paper":
        # w2 * Hess(l2): (I - e e^T) / (m L0) on the (dr, dz) difference
        c = a * w2 / (ms * k.L0)
        A = np.empty(c.shape + (2, 2))
        A[..., 0, 0] = c * (1 - er * er)
        A[..., 0, 1] = A[..., 1, 0] = -c * er * ez
        A[..., 1, 1] = c * (1 - ez * ez)
        H[..., :2, :2] += A
        H[..., 2:, 2:] += A
        H[..., :2, 2:] -= A
        H[..., 2:, :2] -= A
    return e, g, H


# ---------------------------------------------------------------------------------------------
# Fiber bending (eq. 14) on link vectors d_k = P_{k+1} - P_k.
# ---------------------------------------------------------------------------------------------

# The elevation atan2(dz, rho) has a cone-shaped kink where a link turns vertical (rho = 0; the
# links of an alpha = 0 fiber do): bending uses rho_eff = sqrt(rho^2 + (delta L)^2), which keeps
# the Hessian bounded (~1/(delta L)) and moves phi by (delta^2/2) tan(phi) rad, under 1e-6 rad for
# links more than 45 deg from vertical.
BEND_DELTA = 1e-3


def elevations(P: np.ndarray) -> np.ndarray:
    """Elevation angle phi_k in [-pi/2, pi/2] of each link (..., N-1), rad."""
    d = np.diff(P, axis=-2)
    return np.arctan2(d[..., 2], np.hypot(d[..., 0], d[..., 1]))


def _bending(P, k: _Constants, order):
    """Total bending energy; gradient over link vectors (..., Lk, 3); Hessian as link-space
    diagonal blocks (..., Lk, 3, 3) and super-diagonal blocks (..., Lk-1, 3, 3)."""
    d = np.diff(P, axis=-2)
    dz = d[..., 2]
    rho = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + k.delta2)
    phi = np.arctan2(dz, rho)
    ext = np.empty(phi.shape[:-1] + (phi.shape[-1] + 2,))
    ext[..., 0] = k.phi_end
    ext[..., -1] = k.phi_end
    ext[..., 1:-1] = phi
    dphi = ext[..., 1:] - ext[..., :-1]
    e = k.c_bend * (dphi * dphi).sum(-1)
    if order == 0:
        return e, None, None
    s2 = rho * rho + dz * dz
    rho_s = rho
    gphi = 2.0 * k.c_bend * (dphi[..., :-1] - dphi[..., 1:])  # dE/dphi_k
    ux, uy = d[..., 0] / rho_s, d[..., 1] / rho_s
    phi_r = -dz / s2
    phi_z = rho / s2
    grad_phi = np.empty(d.shape)
    grad_phi[..., 0] = phi_r * ux
    grad_phi[..., 1] = phi_r * uy
    grad_phi[..., 2] = phi_z
    gd = gphi[..., None] * grad_phi
    if order == 1:
        return e, gd, None
    s4 = s2 * s2
    f_rr = 2.0 * rho * dz / s4
    f_rz = (dz * dz - rho * rho) / s4
    t = phi_r / rho_s
    Hphi = np.empty(d.shape[:-1] + (3, 3))
    Hphi[..., 0, 0] = f_rr * ux * ux + t * (1.0 - ux * ux)
    Hphi[..., 1, 1] = f_rr * uy * uy + t * (1.0 - uy * uy)
    Hphi[..., 0, 1] = Hphi[..., 1, 0] = (f_rr - t) * ux * uy
    Hphi[..., 0, 2] = Hphi[..., 2, 0] = f_rz * ux
    Hphi[..., 1, 2] = Hphi[..., 2, 1] = f_rz * uy
    Hphi[..., 2, 2] = -f_rr
    outer = grad_phi[..., :, None] * grad_phi[..., None, :]
    diag = 4.0 * k.c_bend * outer + gphi[..., None, None] * Hphi
    sup = -2.0 * k.c_bend * grad_phi[..., :-1, :, None] * grad_phi[..., 1:, None, :]
    return e, gd, (diag, sup)


# ---------------------------------------------------------------------------------------------
# Assembly
# ---------------------------------------------------------------------------------------------


_QMAP = np.array([0, 0, 1, 2, 2, 3])  # Cartesian column (x_a, y_a, z_a, x_b, y_b, z_b) -> q index


@functools.lru_cache(maxsize=64)
def _scatter_index(N: int, nb: int):
    """Flat indices for ``nb`` problems of N joints: the gradient entries of per-link 6-vectors
    (link k at joints k, k+1), and the (3N, 3N) Hessian entries of per-link 6x6 blocks followed
    by those of link-pair blocks (links k, k+1: rows 3k, cols 3k + 3) and their transposes."""
    n3 = 3 * N
    off = np.arange(6)
    k = np.arange(N - 1)
    rows = 3 * k[:, None, None] + off[None, :, None]
    cols = 3 * k[:, None, None] + off[None, None, :]
    link = (rows * n3 + cols).ravel()
    j = np.arange(N - 2)
    rows = 3 * j[:, None, None] + off[None, :, None]
    cols = 3 * (j + 1)[:, None, None] + off[None, None, :]
    pair = (rows * n3 + cols).ravel()
    pair_t = (cols * n3 + rows).ravel()
    glink = (3 * k[:, None] + off[None, :]).ravel()
    gbase = n3 * np.arange(nb)[:, None]
    hbase = n3 * n3 * np.arange(nb)[:, None]
    out = ((glink[None] + gbase).ravel(), (link[None] + hbase).ravel(),
           np.concatenate([(link[None] + hbase).ravel(), (pair[None] + hbase).ravel(),
                           (pair_t[None] + hbase).ravel()]))
    for a in out:
        a.setflags(write=False)
    return out


# Half bandwidth of the Hessian in the joint-major order (x_1, y_1, z_1, x_2, ...): the bending
# pair blocks couple joints k and k + 2, i.e. coordinates 3k and 3k + 8.
HESS_KD = 8


@functools.lru_cache(maxsize=64)
def _band_index(N: int, nb: int):
    """For ``nb`` problems of N joints: which entries of the dense scatter (:func:`_scatter_index`,
    link blocks; link blocks + pair blocks + transposes) fall in the lower triangle, and their flat
    index in LAPACK lower band storage ab[i - j, j] = H[i, j], shape (nb, HESS_KD + 1, 3N)."""
    n3 = 3 * N
    out = []
    for idx in _scatter_index(N, nb)[1:]:
        b, rem = np.divmod(idx, n3 * n3)
        i, j = np.divmod(rem, n3)
        keep = np.nonzero(i >= j)[0]
        band = b[keep] * ((HESS_KD + 1) * n3) + (i[keep] - j[keep]) * n3 + j[keep]
        keep.setflags(write=False)
        band.setflags(write=False)
        out += [keep, band]
    return tuple(out)


def _link_blocks_cartesian(P, r, gq, Hq):
    """Per-link meridian derivatives over q = (r_a, z_a, r_b, z_b) -> Cartesian per link:
    gradient (..., Lk, 6) and Hessian (..., Lk, 6, 6) over (x_a, y_a, z_a, x_b, y_b, z_b)."""
    rs = np.maximum(r, 1e-300)
    nx, ny = P[..., 0] / rs, P[..., 1] / rs
    wv = np.ones(gq.shape[:-1] + (6,))
    wv[..., 0] = nx[..., :-1]
    wv[..., 1] = ny[..., :-1]
    wv[..., 3] = nx[..., 1:]
    wv[..., 4] = ny[..., 1:]
    g6 = gq[..., _QMAP] * wv
    if Hq is None:
        return g6, None
    H6 = Hq[..., _QMAP[:, None], _QMAP[None, :]] * (wv[..., :, None] * wv[..., None, :])
    # + g_r d2r/dxy2 = g_r (I - n n^T) / r, for joint a (cols 0:2) and joint b (cols 3:5)
    for off, qi, sl in ((0, 0, slice(None, -1)), (3, 2, slice(1, None))):
        cr = gq[..., qi] / rs[..., sl]
        ax, ay = nx[..., sl], ny[..., sl]
        H6[..., off, off] += cr * (1.0 - ax * ax)
        H6[..., off + 1, off + 1] += cr * (1.0 - ay * ay)
        H6[..., off, off + 1] -= cr * ax * ay
        H6[..., off + 1, off] -= cr * ax * ay
    return g6, H6


def _assemble(N, batch, g6, H6, bend_g, bend_H, banded=False):
    """Scatter per-link blocks into a joint gradient (..., N, 3) and Hessian (..., 3N, 3N), or
    with ``banded`` its lower band (..., HESS_KD + 1, 3N) (LAPACK storage ab[i - j, j] = H[i, j]).

    ``g6``, ``H6``: derivatives of f per link (owned, modified in place); ``bend_g``, ``bend_H``:
    derivatives of the bending energy over link vectors, which f subtracts."""
    nb = math.prod(batch)
    gidx, hlink, hall = _scatter_index(N, nb)
    if banded:
        keep_link, hlink, keep_all, hall = _band_index(N, nb)
        hshape = batch + (HESS_KD + 1, 3 * N)
    else:
        keep_link = keep_all = slice(None)
        hshape = batch + (3 * N, 3 * N)
    if bend_g is not None:
        # d_k = P_{k+1} - P_k: joint k gets -dE/dd_k, joint k+1 gets +dE/dd_k; f has -E
        g6[..., :3] += bend_g
        g6[..., 3:] -= bend_g
    gsz = 3 * N
    g = np.bincount(gidx, g6.ravel(), minlength=nb * gsz).reshape(batch + (N, 3))
    if H6 is None:
        return g, None
    if bend_H is None:
        H = np.bincount(hlink, H6.ravel()[keep_link], minlength=math.prod(hshape))
        return g, H.reshape(hshape)
    D, S = bend_H
    H6[..., :3, :3] -= D
    H6[..., 3:, 3:] -= D
    H6[..., :3, 3:] += D
    H6[..., 3:, :3] += D
    # links k and k+1 (signs (-, +) over each link's joints), with f's minus sign
    M = np.empty(S.shape[:-2] + (6, 6))
    M[..., :3, :3] = S
    M[..., 3:, 3:] = S
    M[..., :3, 3:] = -S
    M[..., 3:, :3] = -S
    M *= -1.0
    Mr = M.ravel()
    H = np.bincount(hall, np.concatenate([H6.ravel(), Mr, Mr])[keep_all],
                    minlength=math.prod(hshape))
    return g, H.reshape(hshape)


def objective(
    P: np.ndarray, design: MuscleDesign, p_mpa, order: int = 0, *, banded: bool = False
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """f = p V - E_rubber - N_fiber E_fiber at joint positions P (..., N, 3) in mm.

    p_mpa: gauge pressure in MPa, scalar or shape (...) matching P's batch.
    order: 0 value only, 1 with gradient (..., N, 3), 2 also Hessian (..., 3N, 3N), or with
    ``banded`` its lower band (..., HESS_KD + 1, 3N) in LAPACK storage ab[i - j, j] = H[i, j]
    (the Hessian is banded: a joint couples to its neighbours' neighbours at most).
    Returns (f, grad, hess) with None for what was not asked.
    """
    P = np.asarray(P, dtype=float)
    k = constants(design)
    p = np.asarray(p_mpa, dtype=float)
    N = P.shape[-2]
    batch = P.shape[:-2]
    r = np.hypot(P[..., 0], P[..., 1])
    z = P[..., 2]
    ra, rb, za, zb = r[..., :-1], r[..., 1:], z[..., :-1], z[..., 1:]
    v, gq, Hq = _volume_link(ra, za, rb, zb, order)  # gq, Hq owned: scaled in place
    f = p * v.sum(-1)
    if order >= 1:
        gq *= p[..., None, None]
    if order >= 2:
        Hq *= p[..., None, None, None]
    if design.has_rubber:
        er, ger, Her = _rubber_link(ra, za, rb, zb, k, design.stretch, order)
        f = f - er.sum(-1)
        if order >= 1:
            gq -= ger
        if order >= 2:
            Hq -= Her
    bg = bH = None
    if design.has_bending:
        eb, bg, bH = _bending(P, k, order)  # derivatives of E_fiber; f subtracts them
        f = f - eb
    if order == 0:
        return f, None, None
    g6, H6 = _link_blocks_cartesian(P, r, gq, Hq)
    g, H = _assemble(N, batch, g6, H6, bg, bH, banded)
    return f, g, H


def energy_terms(P: np.ndarray, design: MuscleDesign, p_mpa: float) -> EnergyTerms:
    """The objective and each of its parts at one shape P (N, 3)."""
    P = np.asarray(P, dtype=float)
    k = constants(design)
    r = np.hypot(P[:, 0], P[:, 1])
    z = P[:, 2]
    v, _, _ = _volume_link(r[:-1], z[:-1], r[1:], z[1:], 0)
    vol = float(np.sum(v))
    er = 0.0
    if design.has_rubber:
        er = float(np.sum(_rubber_link(r[:-1], z[:-1], r[1:], z[1:], k, design.stretch, 0)[0]))
    eb = float(_bending(P, k, 0)[0]) if design.has_bending else 0.0
    return EnergyTerms(f=p_mpa * vol - er - eb, volume_mm3=vol, e_rubber=er, e_fiber=eb)


def volume(P: np.ndarray) -> np.ndarray:
    """Inner volume (eq. 7 summed) in mm^3 of the surface swept by the fiber, P (..., N, 3)."""
    P = np.asarray(P, dtype=float)
    r = np.hypot(P[..., 0], P[..., 1])
    z = P[..., 2]
    return np.sum(_volume_link(r[..., :-1], z[..., :-1], r[..., 1:], z[..., 1:], 0)[0], -1)


# ---------------------------------------------------------------------------------------------
# Design tangents: how the energy constants and the gradient of f move with a design field
# (used by the implicit-function sensitivities of hpam_core.derivatives.sensitivity). All exact.
# ---------------------------------------------------------------------------------------------

#: Continuous design quantities the constants of the energy depend on (per unit of each:
#: mm, deg, MPa; ``ogden_scale`` is a common factor on the Ogden moduli mu_n, at 1).
DESIGN_TANGENT_FIELDS = (
    "r_mm",
    "h_max_mm",
    "alpha_deg",
    "t_mm",
    "fiber_diameter_mm",
    "fiber_modulus_mpa",
    "ogden_scale",
)


@dataclass(frozen=True)
class ConstantsTangent:
    """Derivative of each energy constant (see ``constants``) with respect to one design field,
    per unit of that field; ``link`` is dL/d(field) of the link length L of eq. (5) in mm."""

    r0: np.ndarray  # (N,) mm per unit
    dz0: float
    L0: np.ndarray  # (N-1,)
    area_t: np.ndarray  # (N-1,) mm^3 per unit
    c_bend: float  # N mm per unit
    delta2: float  # mm^2 per unit
    phi_end: float  # rad per unit
    mu: np.ndarray  # merged Ogden moduli, MPa per unit
    link: float  # mm per unit


def constants_tangent(design: MuscleDesign, name: str) -> ConstantsTangent:
    """d(constants(design))/d(name), exact, for ``name`` in :data:`DESIGN_TANGENT_FIELDS`.

    The relaxed joints are the straight segment from (r, 0, 0) to (r cos a, r sin a, h_max), so
    with s_i = i / (N - 1): r0_i = r sqrt(1 - 2 s_i (1 - s_i)(1 - cos a)), dz0 = h_max / (N - 1),
    L0_i = hypot(r0_{i+1} - r0_i, dz0), area_t_i = pi (r0_i + r0_{i+1}) L0_i t, the link
    L = hypot(h_max, 2 r sin(a/2)) / (N - 1), c_bend = N_fiber E (pi d^4 / 64) / (2 L),
    delta2 = (BEND_DELTA L)^2 and phi_end = atan2(dz0, hypot(chord / (N - 1), BEND_DELTA L)).
    ``alpha_deg`` is per degree. The fiber fields give 0 when ``fiber_bending`` is off (the
    bending term is then not part of the model).
    """
    if name not in DESIGN_TANGENT_FIELDS:
        raise ValueError(f"unknown design tangent field {name!r}; valid: {DESIGN_TANGENT_FIELDS}")
    k = constants(design)
    n = design.n_joints - 1
    r, h, a, t = design.r_mm, design.h_max_mm, design.alpha_rad, design.t_mm
    s = np.linspace(0.0, 1.0, design.n_joints)
    chord = design.chord_mm
    Lf = design.fiber_length_mm
    L = design.link_mm
    zeros_n = np.zeros(design.n_joints)
    dr0 = zeros_n
    ddz0 = 0.0
    dchord = 0.0
    dh = 0.0
    dt = 0.0
    dEI = 0.0
    dmu = np.zeros_like(k.mu)
    if name == "r_mm":
        dr0 = k.r0 / r
        dchord = 2.0 * math.sin(0.5 * a)
    elif name == "h_max_mm":
        ddz0 = 1.0 / n
        dh = 1.0
    elif name == "alpha_deg":
        deg = math.pi / 180.0
        dr0 = -(r * r) * s * (1.0 - s) * math.sin(a) / k.r0 * deg
        dchord = r * math.cos(0.5 * a) * deg
    elif name == "t_mm":
        dt = 1.0
    elif name == "fiber_diameter_mm":
        if design.fiber_bending:
            dEI = design.fiber_modulus_mpa * math.pi * design.fiber_diameter_mm**3 / 16.0
    elif name == "fiber_modulus_mpa":
        if design.fiber_bending:
            dEI = math.pi * design.fiber_diameter_mm**4 / 64.0
    elif name == "ogden_scale":
        dmu = k.mu.copy()
    ddr = np.diff(dr0)
    dL0 = (np.diff(k.r0) * ddr + k.dz0 * ddz0) / k.L0
    rsum = k.r0[:-1] + k.r0[1:]
    darea = math.pi * ((dr0[:-1] + dr0[1:]) * k.L0 + rsum * dL0) * t + math.pi * rsum * k.L0 * dt
    dL = (h * dh + chord * dchord) / (Lf * n)
    c = k.c_bend
    dc = design.n_fibers * dEI / (2.0 * L) - c * dL / L
    dd2 = 2.0 * BEND_DELTA**2 * L * dL
    Q = math.hypot(chord / n, BEND_DELTA * L)
    dQ = ((chord / n) * (dchord / n) + BEND_DELTA**2 * L * dL) / Q
    dphi = (Q * ddz0 - k.dz0 * dQ) / (k.dz0**2 + Q * Q)
    return ConstantsTangent(
        r0=dr0, dz0=ddz0, L0=dL0, area_t=darea, c_bend=dc, delta2=dd2, phi_end=dphi,
        mu=dmu, link=dL,
    )


def _rubber_grad_tangent(ra, za, rb, zb, k: _Constants, dk: ConstantsTangent, stretch: str):
    """Tangent of the per-link rubber gradient over q = (r_a, z_a, r_b, z_b), (..., Lk, 4), at
    fixed joints, along the constants' tangent ``dk`` (area_t, r0, L0 or dz0, mu)."""
    r0a, dr0a = k.r0[:-1], dk.r0[:-1]
    l1 = ra / r0a
    dl1 = -l1 * dr0a / r0a
    dz = zb - za
    J2 = np.zeros(ra.shape + (4,))
    if stretch == "paper":
        l2 = dz / k.dz0
        rel = dk.dz0 / k.dz0 * np.ones_like(ra)
        J2[..., 1] = -1.0 / k.dz0
        J2[..., 3] = 1.0 / k.dz0
    else:
        dr = rb - ra
        m = np.sqrt(dr * dr + dz * dz)
        l2 = m / k.L0
        rel = dk.L0 / k.L0
        J2[..., 2] = dr / m / k.L0
        J2[..., 3] = dz / m / k.L0
        J2[..., 0] = -J2[..., 2]
        J2[..., 1] = -J2[..., 3]
    dl2 = -l2 * rel
    dJ2 = -J2 * rel[..., None]
    if not (np.all(l1 > 0) and np.all(l2 > 0)):
        raise ValueError("rubber tangent: the shape is outside the admissible set")
    _, (w1, w2, w11, w12, w22) = _ogden_w(l1, l2, k.mu, k.alpha, 2)
    _, (v1, v2) = _ogden_w(l1, l2, dk.mu, k.alpha, 1)  # W is linear in the moduli
    dw1 = w11 * dl1 + w12 * dl2 + v1
    dw2 = w12 * dl1 + w22 * dl2 + v2
    a, da = k.area_t, dk.area_t
    g = ((da * w2 + a * dw2)[..., None]) * J2 + (a * w2)[..., None] * dJ2
    g[..., 0] += (da * w1 + a * dw1) / r0a - a * w1 * dr0a / (r0a * r0a)
    return g


def _bending_grad_tangent(P, k: _Constants, dk: ConstantsTangent):
    """Tangent of the bending gradient over link vectors (..., Lk, 3) at fixed joints, along
    c_bend, delta2 (through rho) and phi_end."""
    d = np.diff(P, axis=-2)
    dz = d[..., 2]
    rho = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + k.delta2)
    phi = np.arctan2(dz, rho)
    s2 = rho * rho + dz * dz
    ux, uy = d[..., 0] / rho, d[..., 1] / rho
    phi_r = -dz / s2
    phi_z = rho / s2

    def dphi_of(ph, end):
        ext = np.empty(ph.shape[:-1] + (ph.shape[-1] + 2,))
        ext[..., 0] = end
        ext[..., -1] = end
        ext[..., 1:-1] = ph
        dd = np.diff(ext, axis=-1)
        return dd[..., :-1] - dd[..., 1:]

    drho = dk.delta2 / (2.0 * rho)
    dphi = phi_r * drho
    curv = dphi_of(phi, k.phi_end)
    gphi = 2.0 * k.c_bend * curv
    dgphi = 2.0 * dk.c_bend * curv + 2.0 * k.c_bend * dphi_of(dphi, dk.phi_end)
    grad_phi = np.stack([phi_r * ux, phi_r * uy, phi_z], -1)
    f_rr = 2.0 * rho * dz / (s2 * s2)
    f_rz = (dz * dz - rho * rho) / (s2 * s2)
    dphi_r = f_rr * drho
    dgrad = np.stack(
        [dphi_r * ux - phi_r * ux * drho / rho, dphi_r * uy - phi_r * uy * drho / rho,
         f_rz * drho], -1)
    return dgphi[..., None] * grad_phi + gphi[..., None] * dgrad


def gradient_tangent(
    P: np.ndarray,
    design: MuscleDesign,
    p_mpa: float,
    dp_mpa: float = 0.0,
    dk: ConstantsTangent | None = None,
) -> np.ndarray:
    """Directional derivative of grad_P f (N, 3) at fixed joints P (N, 3), mm, along a change
    ``dp_mpa`` of the pressure and ``dk`` of the energy constants (see :func:`constants_tangent`).

    f = p V - E_rubber - N_fiber E_fiber: p enters linearly (through grad V), the moduli, t and
    E I linearly, the geometry through the relaxed radii, slant lengths, link length, bending
    regularisation and clamp angle. The rubber and bending parts are evaluated even where the
    design switches them off (t = 0, E = 0), so that one-sided tangents at t = 0 are right.
    """
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape != (design.n_joints, 3):
        raise ValueError(f"P must have shape ({design.n_joints}, 3), got {P.shape}")
    k = constants(design)
    N = P.shape[0]
    r = np.hypot(P[:, 0], P[:, 1])
    z = P[:, 2]
    ra, rb, za, zb = r[:-1], r[1:], z[:-1], z[1:]
    gq = np.zeros((N - 1, 4))
    if dp_mpa != 0.0:
        gq += dp_mpa * _volume_link(ra, za, rb, zb, 1)[1]
    if dk is not None and (np.any(dk.area_t) or design.has_rubber):
        gq -= _rubber_grad_tangent(ra, za, rb, zb, k, dk, design.stretch)
    bend = None
    if (
        dk is not None
        and design.fiber_bending
        and design.n_fibers > 0
        and (k.c_bend != 0.0 or dk.c_bend != 0.0)
    ):
        bend = _bending_grad_tangent(P, k, dk)
    g6, _ = _link_blocks_cartesian(P, r, gq, None)
    g, _ = _assemble(N, (), g6, None, bend, None)
    return g


def gradient_tangents(
    P: np.ndarray,
    design: MuscleDesign,
    p_mpa: float,
    dp_mpa: np.ndarray,
    dks: list[ConstantsTangent | None],
) -> np.ndarray:
    """:func:`gradient_tangent` for k directions at once: ``dp_mpa`` (k,) and ``dks`` (k
    constants tangents, None for none) -> (k, N, 3). The powers and link geometry are shared."""
    P = np.asarray(P, dtype=float)
    if P.shape != (design.n_joints, 3):
        raise ValueError(f"P must have shape ({design.n_joints}, 3), got {P.shape}")
    k = constants(design)
    nk = len(dks)
    dp = np.asarray(dp_mpa, dtype=float).reshape(nk)
    zero = constants_tangent(design, "ogden_scale")  # any tangent, to shape the zeros
    dks = [dk if dk is not None else ConstantsTangent(
        r0=0 * zero.r0, dz0=0.0, L0=0 * zero.L0, area_t=0 * zero.area_t, c_bend=0.0,
        delta2=0.0, phi_end=0.0, mu=0 * zero.mu, link=0.0) for dk in dks]
    N = P.shape[0]
    r = np.hypot(P[:, 0], P[:, 1])
    z = P[:, 2]
    ra, rb, za, zb = r[:-1], r[1:], z[:-1], z[1:]
    gq = dp[:, None, None] * _volume_link(ra, za, rb, zb, 1)[1][None]
    darea = np.array([dk.area_t for dk in dks])
    if np.any(darea) or design.has_rubber:
        r0a = k.r0[:-1]
        dr0a = np.array([dk.r0[:-1] for dk in dks])
        l1 = ra / r0a
        dz = zb - za
        J2 = np.zeros(ra.shape + (4,))
        if design.stretch == "paper":
            l2 = dz / k.dz0
            rel = np.array([dk.dz0 for dk in dks])[:, None] / k.dz0 * np.ones_like(ra)
            J2[:, 1] = -1.0 / k.dz0
            J2[:, 3] = 1.0 / k.dz0
        else:
            dr = rb - ra
            m = np.sqrt(dr * dr + dz * dz)
            l2 = m / k.L0
            rel = np.array([dk.L0 for dk in dks]) / k.L0
            J2[:, 2] = dr / m / k.L0
            J2[:, 3] = dz / m / k.L0
            J2[:, 0] = -J2[:, 2]
            J2[:, 1] = -J2[:, 3]
        if not (np.all(l1 > 0) and np.all(l2 > 0)):
            raise ValueError("rubber tangent: the shape is outside the admissible set")
        dl1 = -l1 * dr0a / r0a
        dl2 = -l2 * rel
        _, (w1, w2, w11, w12, w22) = _ogden_w(l1, l2, k.mu, k.alpha, 2)
        # W is linear in the moduli: its derivative along dmu is W with the moduli dmu
        p1 = l1[:, None] ** k.alpha
        p2 = l2[:, None] ** k.alpha
        p3 = (l1 * l2)[:, None] ** (-k.alpha)
        dmu = np.array([dk.mu for dk in dks])  # (k, terms)
        v1 = ((p1 - p3) @ dmu.T).T / l1
        v2 = ((p2 - p3) @ dmu.T).T / l2
        dw1 = w11 * dl1 + w12 * dl2 + v1
        dw2 = w12 * dl1 + w22 * dl2 + v2
        a = k.area_t
        g = (darea * w2 + a * dw2)[..., None] * J2 - (a * w2 * rel)[..., None] * J2
        g[..., 0] += (darea * w1 + a * dw1) / r0a - a * w1 * dr0a / (r0a * r0a)
        gq = gq - g
    bend = None
    dc = np.array([dk.c_bend for dk in dks])
    if design.fiber_bending and design.n_fibers > 0 and (k.c_bend != 0.0 or np.any(dc)):
        d = np.diff(P, axis=0)
        dzl = d[:, 2]
        rho = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2 + k.delta2)
        phi = np.arctan2(dzl, rho)
        s2 = rho * rho + dzl * dzl
        ux, uy = d[:, 0] / rho, d[:, 1] / rho
        phi_r = -dzl / s2
        phi_z = rho / s2

        def curvature(ph, end):  # (..., Lk) -> (..., Lk): dphi_k - dphi_{k+1}
            end = np.broadcast_to(np.asarray(end, dtype=float)[..., None], ph.shape[:-1] + (1,))
            ext = np.concatenate([end, ph, end], axis=-1)
            dd = np.diff(ext, axis=-1)
            return dd[..., :-1] - dd[..., 1:]

        drho = np.array([dk.delta2 for dk in dks])[:, None] / (2.0 * rho)  # (k, Lk)
        dphi = phi_r * drho
        curv = curvature(phi, k.phi_end)
        gphi = 2.0 * k.c_bend * curv
        dgphi = 2.0 * dc[:, None] * curv + 2.0 * k.c_bend * curvature(
            dphi, np.array([dk.phi_end for dk in dks]))
        grad_phi = np.stack([phi_r * ux, phi_r * uy, phi_z], -1)
        f_rr = 2.0 * rho * dzl / (s2 * s2)
        f_rz = (dzl * dzl - rho * rho) / (s2 * s2)
        dphi_r = f_rr * drho
        dgrad = np.stack([dphi_r * ux - phi_r * ux * drho / rho,
                          dphi_r * uy - phi_r * uy * drho / rho, f_rz * drho], -1)
        bend = dgphi[..., None] * grad_phi + gphi[:, None] * dgrad
    g6, _ = _link_blocks_cartesian(P, r, gq, None)
    g, _ = _assemble(N, (nk,), g6, None, bend, None)
    return g
