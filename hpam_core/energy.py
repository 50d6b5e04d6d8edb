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
    allok = bool(np.all(ok))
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
        hrr, hrz, hzz = c * (1 - er * er), -c * er * ez, c * (1 - ez * ez)
        for (i, j, v) in ((0, 0, hrr), (0, 1, hrz), (1, 0, hrz), (1, 1, hzz)):
            H[..., i, j] += v
            H[..., i + 2, j + 2] += v
            H[..., i, j + 2] -= v
            H[..., i + 2, j] -= v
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
    e = k.c_bend * np.sum(dphi * dphi, -1)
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


def _assemble(N, batch, g6, H6, bend_g, bend_H):
    """Scatter per-link blocks into a joint gradient (..., N, 3) and Hessian (..., 3N, 3N).

    ``g6``, ``H6``: derivatives of f per link (owned, modified in place); ``bend_g``, ``bend_H``:
    derivatives of the bending energy over link vectors, which f subtracts."""
    nb = int(np.prod(batch, dtype=int))
    gidx, hlink, hall = _scatter_index(N, nb)
    if bend_g is not None:
        # d_k = P_{k+1} - P_k: joint k gets -dE/dd_k, joint k+1 gets +dE/dd_k; f has -E
        g6[..., :3] += bend_g
        g6[..., 3:] -= bend_g
    gsz = 3 * N
    g = np.bincount(gidx, g6.ravel(), minlength=nb * gsz).reshape(batch + (N, 3))
    if H6 is None:
        return g, None
    if bend_H is None:
        H = np.bincount(hlink, H6.ravel(), minlength=nb * gsz * gsz)
        return g, H.reshape(batch + (gsz, gsz))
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
    H = np.bincount(hall, np.concatenate([H6.ravel(), Mr, Mr]), minlength=nb * gsz * gsz)
    return g, H.reshape(batch + (gsz, gsz))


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
    N = P.shape[-2]
    batch = P.shape[:-2]
    r = np.hypot(P[..., 0], P[..., 1])
    z = P[..., 2]
    ra, rb, za, zb = r[..., :-1], r[..., 1:], z[..., :-1], z[..., 1:]
    v, gq, Hq = _volume_link(ra, za, rb, zb, order)  # gq, Hq owned: scaled in place
    f = p * np.sum(v, -1)
    if order >= 1:
        gq *= p[..., None, None]
    if order >= 2:
        Hq *= p[..., None, None, None]
    if design.has_rubber:
        er, ger, Her = _rubber_link(ra, za, rb, zb, k, design.stretch, order)
        f = f - np.sum(er, -1)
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
    g, H = _assemble(N, batch, g6, H6, bg, bH)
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
