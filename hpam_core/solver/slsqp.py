"""The SLSQP baseline: the paper's fmincon-SQP recipe with scipy.

Variables are the link angles (theta_i, phi_i) (eq. 6) under the bounds (16)-(17), with the end
constraints (18)-(19), and (20) at a fixed height; gradients by finite differences as fmincon
uses by default (``jac="exact"`` gives it exact gradients by the chain rule).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.optimize as sopt

from ..model.design import MuscleDesign
from ..model.energy import objective
from .options import (
    SLSQP_BOUND_MARGIN,
    SLSQP_FTOL_EXACT,
    SLSQP_FTOL_FD,
    SLSQP_MAXITER,
    SolverOptions,
)


def angles_to_joints(design: MuscleDesign, th: np.ndarray, ph: np.ndarray) -> np.ndarray:
    """Joints (N, 3) in mm of the chain with link azimuths th and elevations ph (N - 1,) (eq. 6)."""
    L = design.link_mm
    u = np.stack([np.cos(ph) * np.cos(th), np.cos(ph) * np.sin(th), np.sin(ph)], -1)
    P = np.zeros((design.n_joints, 3))
    P[0] = (design.r_mm, 0.0, 0.0)
    P[1:] = P[0] + L * np.cumsum(u, axis=0)
    return P


def joints_to_angles(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Link azimuths theta_i in (-pi, pi] and elevations phi_i of a chain (eq. 6 inverted)."""
    d = np.diff(P, axis=0)
    return np.arctan2(d[:, 1], d[:, 0]), np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))


def slsqp(design: MuscleDesign, p_kpa: float, h_mm: float | None, P0: np.ndarray,
          opts: SolverOptions):
    """Run SLSQP from the joints P0 (N, 3). Returns (joints (N, 3), scipy's OptimizeResult,
    number of objective evaluations)."""
    n = design.n_joints - 1
    L = design.link_mm
    p_mpa = p_kpa / 1000.0
    a = design.alpha_rad
    th0, ph0 = joints_to_angles(P0)
    th0 = np.where(th0 < -0.5 * np.pi, th0 + 2 * np.pi, th0)  # into (0, a + pi) where possible
    th0 = np.clip(th0, SLSQP_BOUND_MARGIN, a + np.pi - SLSQP_BOUND_MARGIN)
    z0 = np.concatenate([th0, ph0])
    nfev = 0

    def split(z):
        return z[:n], z[n:]

    def fun(z):
        nonlocal nfev
        th, ph = split(z)
        P = angles_to_joints(design, th, ph)
        f, g, _ = objective(P, design, p_mpa, 1)
        nfev += 1
        # chain rule: dP_i/dangle_k = L du_k for i > k
        S = np.cumsum(g[::-1], axis=0)[::-1][1:]  # sum_{i >= k+1} g_i, (n, 3)
        cph, sph, cth, sth = np.cos(ph), np.sin(ph), np.cos(th), np.sin(th)
        du_th = np.stack([-cph * sth, cph * cth, 0 * th], -1)
        du_ph = np.stack([-sph * cth, -sph * sth, cph], -1)
        grad = L * np.concatenate([np.sum(S * du_th, 1), np.sum(S * du_ph, 1)])
        if not np.isfinite(f):
            return 1e30, np.zeros_like(z)
        return -float(f), -grad

    def end(z):
        th, ph = split(z)
        cph = np.cos(ph)
        return L * np.array(
            [np.sum(cph * np.cos(th)), np.sum(cph * np.sin(th)), np.sum(np.sin(ph))]
        )

    def end_jac(z):
        th, ph = split(z)
        cph, sph, cth, sth = np.cos(ph), np.sin(ph), np.cos(th), np.sin(th)
        return L * np.array(
            [
                np.concatenate([-cph * sth, -sph * cth]),
                np.concatenate([cph * cth, -sph * sth]),
                np.concatenate([0 * th, cph]),
            ]
        )

    r = design.r_mm
    target = np.array([r * math.cos(a) - r, r * math.sin(a), 0.0 if h_mm is None else h_mm])
    rows = [0, 1] if h_mm is None else [0, 1, 2]  # eq. (20) only at a fixed height
    exact = opts.jac == "exact"
    cons = {"type": "eq", "fun": lambda z: (end(z) - target)[rows]}
    if exact:
        cons["jac"] = lambda z: end_jac(z)[rows]
    bounds = [(0.0, a + np.pi)] * n + [(-np.pi / 2, np.pi / 2)] * n
    ftol = opts.ftol if opts.ftol is not None else (SLSQP_FTOL_EXACT if exact else SLSQP_FTOL_FD)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = sopt.minimize(
            fun if exact else (lambda z: fun(z)[0]),
            z0,
            jac=True if exact else "2-point",
            method="SLSQP",
            bounds=bounds,
            constraints=[cons],
            options={"maxiter": SLSQP_MAXITER, "ftol": ftol},
        )
    th, ph = split(res.x)
    return angles_to_joints(design, th, ph), res, nfev
