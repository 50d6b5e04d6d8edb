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
    for a in (r0, L0, area_t):
        a.setflags(write=False)
    return _Constants(
        r0=r0,
        dz0=dz0,
        L0=L0,
        area_t=area_t,
        c_bend=c_bend,
        phi_end=design.elevation_rad,
        mu=np.array(design.ogden.mu_mpa),
        alpha=np.array(design.ogden.alpha),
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
    w = np.sum(mu / alpha * (p1 + p2 + p3 - 3.0), -1)
    if order == 0:
        return w, None, None
    w1 = np.sum(mu * (p1 - p3) / l1e, -1)
    w2 = np.sum(mu * (p2 - p3) / l2e, -1)
    g = np.stack([w1, w2], -1)
    if order == 1:
        return w, g, None
    w11 = np.sum(mu * ((alpha - 1) * p1 + (alpha + 1) * p3) / (l1e * l1e), -1)
    w22 = np.sum(mu * ((alpha - 1) * p2 + (alpha + 1) * p3) / (l2e * l2e), -1)
    w12 = np.sum(mu * alpha * p3 / (l1e * l2e), -1)
    H = np.stack([np.stack([w11, w12], -1), np.stack([w12, w22], -1)], -2)
    return w, g, H


def _rubber_link(ra, za, rb, zb, k: _Constants, stretch: str, order):
    """Rubber energy of each link (eq. 8) in N mm; +inf outside the admissible set."""
    r0a = k.r0[:-1]
    l1 = ra / r0a
    dr = rb - ra
    dz = zb - za
    if stretch == "paper":
        l2 = dz / k.dz0
    else:
        m = np.sqrt(dr * dr + dz * dz)
        l2 = m / k.L0
    ok = (l1 > 0) & (l2 > 0)
    l1s = np.where(ok, l1, 1.0)
    l2s = np.where(ok, l2, 1.0)
    w, gw, Hw = _ogden_w(l1s, l2s, k.mu, k.alpha, order)
    e = np.where(ok, k.area_t * w, np.inf)
    if order == 0:
        return e, None, None
    # d l1 / dq and d l2 / dq over q = (ra, za, rb, zb)
    zeros = np.zeros_like(ra)
    J1 = np.stack([1.0 / r0a + zeros, zeros, zeros, zeros], -1)
    if stretch == "paper":
        J2 = np.stack([zeros, -1.0 / k.dz0 + zeros, zeros, 1.0 / k.dz0 + zeros], -1)
        H2 = None
    else:
        ms = np.where(m > 0, m, 1.0)
        er, ez = dr / ms, dz / ms
        J2 = np.stack([-er, -ez, er, ez], -1) / k.L0[..., None]
    J = np.stack([J1, J2], -2)  # (..., 2, 4)
    g = k.area_t[..., None] * np.einsum("...a,...aq->...q", gw, J)
    g = np.where(ok[..., None], g, 0.0)
    if order == 1:
        return e, g, None
    H = np.einsum("...ap,...ab,...bq->...pq", J, Hw, J)
    if stretch != "paper":
        # Hessian of m = |(dr, dz)|: (I - e e^T)/m on the difference, times w2 / L0
        P2 = np.stack([np.stack([1 - er * er, -er * ez], -1), np.stack([-er * ez, 1 - ez * ez], -1)], -2)
        P2 = P2 / ms[..., None, None]
        blk = np.zeros(ra.shape + (4, 4))
        blk[..., :2, :2] = P2
        blk[..., 2:, 2:] = P2
        blk[..., :2, 2:] = -P2
        blk[..., 2:, :2] = -P2
        H = H + (gw[..., 1] / k.L0)[..., None, None] * blk
    H = k.area_t[..., None, None] * H
    H = np.where(ok[..., None, None], H, 0.0)
    return e, g, H


# ---------------------------------------------------------------------------------------------
# Fiber bending (eq. 14) on link vectors d_k = P_{k+1} - P_k.
# ---------------------------------------------------------------------------------------------

_RHO_FLOOR = 1e-12  # relative to the link length: keeps atan2's derivatives finite on the axis


def elevations(P: np.ndarray) -> np.ndarray:
    """Elevation angle phi_k in [-pi/2, pi/2] of each link (..., N-1), rad."""
    d = np.diff(P, axis=-2)
    return np.arctan2(d[..., 2], np.hypot(d[..., 0], d[..., 1]))


def _bending(P, k: _Constants, order):
    d = np.diff(P, axis=-2)  # (..., Lk, 3)
    rho = np.hypot(d[..., 0], d[..., 1])
    s2 = rho * rho + d[..., 2] ** 2
    rho_s = np.maximum(rho, _RHO_FLOOR * np.sqrt(s2) + 1e-300)
    phi = np.arctan2(d[..., 2], rho)
    ext = np.concatenate(
        [np.full(phi.shape[:-1] + (1,), k.phi_end), phi, np.full(phi.shape[:-1] + (1,), k.phi_end)],
        -1,
    )
    dphi = np.diff(ext, axis=-1)
    e = k.c_bend * np.sum(dphi * dphi, -1)
    if order == 0:
        return e, None, None
    gphi = 2.0 * k.c_bend * (dphi[..., :-1] - dphi[..., 1:])  # dE/dphi_k
    ux, uy = d[..., 0] / rho_s, d[..., 1] / rho_s
    dz = d[..., 2]
    phi_r = -dz / s2
    phi_z = rho / s2
    dphi_dd = np.stack([phi_r * ux, phi_r * uy, phi_z], -1)  # (..., Lk, 3)
    gd = gphi[..., None] * dphi_dd
    g = _links_to_joints_vec(gd)
    if order == 1:
        return e, g, None
    n = d.shape[-2]
    # d2 phi / dd2
    s4 = s2 * s2
    f_rr = 2 * rho * dz / s4
    f_zz = -f_rr
    f_rz = (dz * dz - rho * rho) / s4
    u = np.stack([ux, uy], -1)
    Hphi = np.zeros(d.shape[:-1] + (3, 3))
    uu = u[..., :, None] * u[..., None, :]
    eye2 = np.eye(2)
    Hphi[..., :2, :2] = f_rr[..., None, None] * uu + (phi_r / rho_s)[..., None, None] * (eye2 - uu)
    Hphi[..., :2, 2] = f_rz[..., None] * u
    Hphi[..., 2, :2] = f_rz[..., None] * u
    Hphi[..., 2, 2] = f_zz
    # link-space Hessian (..., Lk, 3, Lk, 3): 2c tridiag(-1, 2, -1) in phi, plus gphi * Hphi
    Hd = np.zeros(d.shape[:-2] + (n, n, 3, 3))
    i = np.arange(n)
    outer = dphi_dd[..., :, :, None] * dphi_dd[..., :, None, :]
    Hd[..., i, i, :, :] = 4.0 * k.c_bend * outer + gphi[..., None, None] * Hphi
    cross = -2.0 * k.c_bend * dphi_dd[..., :-1, :, None] * dphi_dd[..., 1:, None, :]
    Hd[..., i[:-1], i[1:], :, :] = cross
    Hd[..., i[1:], i[:-1], :, :] = np.swapaxes(cross, -1, -2)
    Hd = np.moveaxis(Hd, -2, -3)  # (..., Lk, 3, Lk, 3)
    return e, g, _links_to_joints_mat(Hd)


def _links_to_joints_vec(gd):
    """Gradient over link vectors (..., Lk, 3) -> over joints (..., Lk+1, 3), d_k = P_{k+1} - P_k."""
    pad = [(0, 0)] * (gd.ndim - 2) + [(1, 1), (0, 0)]
    gp = np.pad(gd, pad)
    return gp[..., :-1, :] - gp[..., 1:, :]


def _links_to_joints_mat(Hd):
    """Hessian over link vectors (..., Lk, 3, Lk, 3) -> over joints (..., N, 3, N, 3)."""
    nd = Hd.ndim
    pad = [(0, 0)] * (nd - 4) + [(1, 1), (0, 0), (0, 0), (0, 0)]
    T = np.pad(Hd, pad)
    T = T[..., :-1, :, :, :] - T[..., 1:, :, :, :]
    pad = [(0, 0)] * (nd - 4) + [(0, 0), (0, 0), (1, 1), (0, 0)]
    T = np.pad(T, pad)
    return T[..., :-1, :] - T[..., 1:, :]


# ---------------------------------------------------------------------------------------------
# Assembly
# ---------------------------------------------------------------------------------------------


def _meridian_to_cartesian(P, g_link, H_link, r):
    """Assemble per-link (r, z) derivatives into Cartesian joint derivatives."""
    N = P.shape[-2]
    batch = P.shape[:-2]
    # per-joint gradient in (r, z)
    gm = np.zeros(batch + (N, 2))
    gm[..., :-1, :] += g_link[..., 0:2]
    gm[..., 1:, :] += g_link[..., 2:4]
    rs = np.maximum(r, 1e-300)
    nx, ny = P[..., 0] / rs, P[..., 1] / rs
    g = np.stack([gm[..., 0] * nx, gm[..., 0] * ny, gm[..., 1]], -1)
    if H_link is None:
        return g, None
    Hm = np.zeros(batch + (N, N, 2, 2))
    i = np.arange(N - 1)
    Hm[..., i, i, :, :] += H_link[..., :2, :2]
    Hm[..., i + 1, i + 1, :, :] += H_link[..., 2:, 2:]
    Hm[..., i, i + 1, :, :] += H_link[..., :2, 2:]
    Hm[..., i + 1, i, :, :] += H_link[..., 2:, :2]
    Jm = np.zeros(batch + (N, 2, 3))
    Jm[..., 0, 0] = nx
    Jm[..., 0, 1] = ny
    Jm[..., 1, 2] = 1.0
    H = np.einsum("...iba,...ijbc,...jcd->...iajd", Jm, Hm, Jm)
    # + g_r * d2r/dxy2 = g_r (I - n n^T) / r
    j = np.arange(N)
    cr = gm[..., 0] / rs
    H[..., j, 0, j, 0] += cr * (1 - nx * nx)
    H[..., j, 1, j, 1] += cr * (1 - ny * ny)
    H[..., j, 0, j, 1] += -cr * nx * ny
    H[..., j, 1, j, 0] += -cr * nx * ny
    return g, H


def objective(
    P: np.ndarray, design: MuscleDesign, p_mpa, order: int = 0
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """f = p V - E_rubber - N_fiber E_fiber at joint positions P (..., N, 3) in mm.

    p_mpa: gauge pressure in MPa, scalar or shape (...) matching P's batch.
    order: 0 value only, 1 with gradient (..., N, 3), 2 also Hessian (..., 3N, 3N).
    Returns (f, grad, hess) with None for what was not asked.
    """
    P = np.asarray(P, dtype=float)
    k = constants(design)
    p = np.asarray(p_mpa, dtype=float)
    r = np.hypot(P[..., 0], P[..., 1])
    z = P[..., 2]
    ra, rb, za, zb = r[..., :-1], r[..., 1:], z[..., :-1], z[..., 1:]
    v, gv, Hv = _volume_link(ra, za, rb, zb, order)
    f = p * np.sum(v, -1)
    g_link = None if order == 0 else p[..., None, None] * gv
    H_link = None if order < 2 else p[..., None, None, None] * Hv
    if design.has_rubber:
        er, ger, Her = _rubber_link(ra, za, rb, zb, k, design.stretch, order)
        with np.errstate(invalid="ignore"):
            f = f - np.sum(er, -1)
        if order >= 1:
            g_link = g_link - ger
        if order >= 2:
            H_link = H_link - Her
    if order == 0:
        g = H = None
    else:
        g, H = _meridian_to_cartesian(P, g_link, H_link, r)
    if design.has_bending:
        eb, gb, Hb = _bending(P, k, order)
        f = f - eb
        if order >= 1:
            g = g - gb
        if order >= 2:
            H = H - Hb
    if H is not None:
        N = P.shape[-2]
        H = H.reshape(P.shape[:-2] + (3 * N, 3 * N))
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
