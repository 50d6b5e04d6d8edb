"""Newton at the round-off floor (issue 13, 1e-6 kPa with fiber bending near the straight fiber):
the stationarity a double-precision point can reach, measured; equilibria found there checked in
extended precision and against the envelope theorem."""

import numpy as np
import pytest

from hpam_core import MuscleDesign, solve
from hpam_core.model.energy import constants
from hpam_core.solver.kkt import kkt_point, stationarity_floor
from hpam_core.solver.options import DEFAULT_OPTIONS, ROUNDOFF_ACCEPT
from hpam_core.solver.problem import ChainProblem

LD = np.longdouble
P_KPA = 1e-6


def _design(alpha_deg=60.0):
    # h/r = 0.2, no rubber, bending fibers: the pressure (1e-9 MPa) against the fibers' Euler
    # buckling; eps_max ~ 3e-5, shapes ~ 1e-3 mm from the straight fiber
    return MuscleDesign(r_mm=10.0, h_max_mm=2.0, alpha_deg=alpha_deg, t_mm=0.0, n_joints=30,
                        fiber_bending=True)


def _grad_f_longdouble(P, d, p_mpa):
    """grad f (N, 3) of f = p V - E_fiber (t = 0: no rubber) in long double, from eq. 9 and 14
    written out again (independent of hpam_core.model.energy's assembly)."""
    k = constants(d)
    P = P.astype(LD)
    r = np.sqrt(P[:, 0] ** 2 + P[:, 1] ** 2)
    z = P[:, 2]
    ra, rb, dz = r[:-1], r[1:], np.diff(z)
    c = LD(np.pi) / 3 * LD(p_mpa)
    S = ra * ra + ra * rb + rb * rb
    G = np.zeros_like(P)
    nx, ny = P[:, 0] / r, P[:, 1] / r
    for sl, dr in ((slice(None, -1), c * dz * (2 * ra + rb)),
                   (slice(1, None), c * dz * (ra + 2 * rb))):
        G[sl, 0] += dr * nx[sl]
        G[sl, 1] += dr * ny[sl]
    G[:-1, 2] -= c * S
    G[1:, 2] += c * S
    D = np.diff(P, axis=0)
    rho = np.sqrt(D[:, 0] ** 2 + D[:, 1] ** 2 + LD(k.delta2))
    phi = np.arctan2(D[:, 2], rho)
    dphi = np.diff(np.concatenate([[LD(k.phi_end)], phi, [LD(k.phi_end)]]))
    s2 = rho * rho + D[:, 2] ** 2
    gphi = 2 * LD(k.c_bend) * (dphi[:-1] - dphi[1:])  # dE/dphi_k
    gd = gphi[:, None] * np.stack([-D[:, 2] / s2 * D[:, 0] / rho, -D[:, 2] / s2 * D[:, 1] / rho,
                                   rho / s2], -1)  # dE/dd_k
    G[:-1] += gd  # f = p V - E, d_k = P_{k+1} - P_k
    G[1:] -= gd
    return G


def _stationarity_longdouble(prob, P, G):
    """max |grad g + J^T lam| / max |grad g| on the free variables, lam by least squares, all in
    long double (Gaussian elimination on J J^T)."""
    Pl = P.astype(LD)
    D = np.diff(Pl, axis=0) / LD(prob.L)
    k = np.arange(prob.N - 1)
    Jf = np.zeros((prob.N - 1, prob.N, 3), dtype=LD)
    Jf[k, k] = -D
    Jf[k, k + 1] = D
    J = Jf.reshape(prob.N - 1, -1)[:, prob.cols]
    g = -G.reshape(-1)[prob.cols]
    A, b = J @ J.T, -(J @ g)
    n = A.shape[0]
    for i in range(n):
        f = A[i + 1 :, i] / A[i, i]
        A[i + 1 :, i:] -= f[:, None] * A[i, i:]
        b[i + 1 :] -= f * b[i]
    lam = np.zeros(n, dtype=LD)
    for i in reversed(range(n)):
        lam[i] = (b[i] - A[i, i + 1 :] @ lam[i + 1 :]) / A[i, i]
    return float(np.max(np.abs(g + J.T @ lam)) / np.max(np.abs(g)))


def test_floor_bounds_the_gradient_change_of_one_ulp():
    d = _design()
    res = solve(d, P_KPA, eps=4e-6)
    prob = ChainProblem(d, P_KPA, res.h_mm)
    pt = kkt_point(prob, res.joints)
    x = prob.pack(res.joints)
    gscale = np.max(np.abs(pt.G[prob.cols]))
    floor = stationarity_floor(pt.W, x, gscale)
    assert pt.stat_floor == pytest.approx(floor)
    # the banded W gives the same floor as the dense one
    from hpam_core.solver.banded import SymBand

    kd = 8
    ab = np.zeros((kd + 1, x.size))
    for j in range(kd + 1):
        ab[j, : x.size - j] = np.diagonal(pt.W, -j)
    assert np.allclose(np.diagonal(pt.W, -kd - 1), 0.0)
    assert stationarity_floor(SymBand(ab), x, gscale) == pytest.approx(floor, rel=1e-12)
    # moving every coordinate by one ulp (random signs) moves the Lagrangian gradient by at most
    # the floor, and by a sizeable fraction of it: no double point is closer to stationary
    rng = np.random.default_rng(0)
    moved = []
    for _ in range(5):
        xs = x + rng.choice([-1.0, 1.0], x.size) * np.spacing(x)
        q = kkt_point(prob, prob.joints(xs))
        r0 = pt.G[prob.cols] + pt.J.T @ pt.lam
        r1 = q.G[prob.cols] + pt.J.T @ pt.lam  # same multipliers: the gradient's change alone
        moved.append(np.max(np.abs(r1 - r0)) / gscale)
    assert max(moved) <= floor
    assert max(moved) >= 1e-3 * floor


@pytest.mark.parametrize("eps", [4e-6, 8e-6, 1.6e-5])
def test_equilibrium_at_the_floor_is_stationary_in_extended_precision(eps):
    # from cold these solves hit the iteration limit (the merit penalty from the far start's
    # multipliers cut every step; then no double point reached tol = 1e-9)
    d = _design()
    res = solve(d, P_KPA, eps=eps)
    assert res.success and res.second_order and res.force_n > 0.0
    tol = DEFAULT_OPTIONS["tol"]
    assert res.stationarity > ROUNDOFF_ACCEPT * tol  # the floor decided: above the old bound
    assert res.stationarity <= res.stationarity_floor
    prob = ChainProblem(d, P_KPA, res.h_mm)
    stat_ld = _stationarity_longdouble(prob, res.joints, _grad_f_longdouble(res.joints, d, 1e-9))
    assert stat_ld == pytest.approx(res.stationarity, rel=0.1)  # the residual is real ...
    assert stat_ld <= res.stationarity_floor  # ... and below what one ulp moves


def test_force_at_the_floor_is_minus_the_slope_of_f_star():
    # envelope theorem: F = -d f*/dh, by a central difference of two more solves
    d = _design()
    res = solve(d, P_KPA, eps=8e-6)
    dh = 1e-8  # mm, 0.6 % of h_max - h
    up = solve(d, P_KPA, res.h_mm + dh, x0=res.joints)
    down = solve(d, P_KPA, res.h_mm - dh, x0=res.joints)
    assert up.success and down.success
    slope = (up.f - down.f) / (2 * dh)
    assert res.force_n == pytest.approx(-slope, rel=1e-4)


def test_cold_fixed_height_near_the_straight_fiber_at_alpha_179():
    # alpha = 179: the gradient is almost normal to every link and the least-squares
    # multipliers are ~0; the step's descent penalty lets Newton back onto the constraints
    d = _design(179.0)
    res = solve(d, P_KPA, eps=2.33e-6)
    assert res.success and res.second_order and res.force_n > 0.0
