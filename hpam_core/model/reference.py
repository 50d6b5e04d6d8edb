"""Exact reference: the straight-fiber limit (alpha = 0, t = 0, no fiber bending).

A straight fiber of length L (= h_max) between two lids of radius r0 sweeps a surface of
revolution. Maximising the enclosed volume at fixed meridian length with the height free gives
the profile dz/dr = r^2 / sqrt(R^4 - r^4) (R: equator radius); with u0 = r0 / R,

    L     = 2R int_{u0}^{1} du / sqrt(1 - u^4)
    h_min = 2R int_{u0}^{1} u^2 du / sqrt(1 - u^4)

Under an axial load F = pi b p (b = a^2 in mm^2) at fixed height the profile becomes
dz/ds = (r^2 + b) / (R^2 + b), which gives F(h) in closed form up to two quadratures.
The discrete link model converges to these as N^-2. For r0 -> 0, eps_max -> 0.543053.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import integrate, optimize

_QUAD = {"epsabs": 0.0, "epsrel": 1e-12, "limit": 200}


def _integrals(r0: float, R: float, b: float) -> tuple[float, float]:
    """(length, height) of the meridian from r0 to R and back, for load parameter b (mm^2).

    With zeta = (r^2 + b)/(R^2 + b) = dz/ds, ds/dr = 1/sqrt(1 - zeta^2), which is singular like
    (R - r)^-1/2 at the equator; quad's algebraic weight takes that factor exactly.
    """
    c = R * R + b

    def g(r):  # sqrt(R - r) / sqrt(1 - zeta^2)
        return c / math.sqrt((R + r) * (R * R + r * r + 2.0 * b))

    def gz(r):
        return g(r) * (r * r + b) / c

    w = {"weight": "alg", "wvar": (0.0, -0.5)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", integrate.IntegrationWarning)  # round-off at 1e-12
        length = integrate.quad(g, r0, R, **w, **_QUAD)[0]
        height = integrate.quad(gz, r0, R, **w, **_QUAD)[0]
    return 2.0 * length, 2.0 * height


def profile_mm(r0: float, R: float, b: float) -> tuple[float, float, float]:
    """(length, height, volume) of the loaded straight-fiber meridian from r0 to R and back (mm,
    mm, mm^3), load parameter b (mm^2): V = 2 int pi r^2 (dz/ds)(ds/dr) dr, with the same
    algebraic weight as the length and height."""
    c = R * R + b

    def gv(r):
        g = c / math.sqrt((R + r) * (R * R + r * r + 2.0 * b))
        return math.pi * r * r * g * (r * r + b) / c

    w = {"weight": "alg", "wvar": (0.0, -0.5)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        vol = integrate.quad(gv, r0, R, **w, **_QUAD)[0]
    length, height = _integrals(r0, R, b)
    return length, height, 2.0 * vol


def _check_ratio(h_over_r: float) -> float:
    x = float(h_over_r)
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"h_over_r must be finite and > 0, got {h_over_r}")
    return x


def equator_radius(h_over_r: float, r_mm: float = 1.0) -> float:
    """Equator radius R (mm) of the maximum-contraction profile of a straight fiber."""
    x = _check_ratio(h_over_r)
    L = x * r_mm

    def resid(R):
        return _integrals(r_mm, R, 0.0)[0] - L

    # the meridian length grows monotonically with R from 0 at R = r0
    hi = r_mm + L
    return optimize.brentq(resid, r_mm * (1.0 + 1e-14), hi, xtol=1e-15 * r_mm, rtol=1e-15)


def eps_max(h_over_r: float) -> float:
    """Maximum contraction ratio (h_max - h_min)/h_max of the straight-fiber muscle (exact)."""
    x = _check_ratio(h_over_r)
    R = equator_radius(x, 1.0)
    return 1.0 - _integrals(1.0, R, 0.0)[1] / x


def r_max_at_max_contraction(h_over_r: float, r_mm: float = 1.0) -> float:
    """Equator radius (mm) at maximum contraction; the expansion ratio is R / r - 1."""
    return equator_radius(h_over_r, r_mm)


def force_n(h_over_r: float, eps: float, p_kpa: float, r_mm: float = 10.0) -> float:
    """Exact force (N) of the straight-fiber muscle at contraction eps and pressure p_kpa.

    Solves the loaded profile dz/ds = (r^2 + b)/(R^2 + b) for (R, b) with the meridian length
    L = h_max and the height h = h_max (1 - eps); F = pi b p (p in MPa). F > 0 below eps_max,
    0 at eps_max, negative beyond it.
    """
    x = _check_ratio(h_over_r)
    e = float(eps)
    if not 0.0 < e < 1.0:
        raise ValueError(f"eps must be in (0, 1), got {eps}")
    L = x * r_mm
    R0 = equator_radius(x, r_mm)

    def resid(v):
        R, b = r_mm + math.exp(v[0]), v[1] * r_mm * r_mm
        lg, ht = _integrals(r_mm, R, b)
        return [lg / L - 1.0, ht / L - (1.0 - e)]

    # continuation in eps from the unloaded (b = 0) state keeps the root finder on the branch
    em = eps_max(x)
    v = np.array([math.log(R0 - r_mm), 0.0])
    for t in np.linspace(0.0, 1.0, 9)[1:]:
        et = em + t * (e - em)
        h_t = L * (1.0 - et)

        def resid_t(v, h_t=h_t):
            R, b = r_mm + math.exp(v[0]), v[1] * r_mm * r_mm
            lg, ht = _integrals(r_mm, R, b)
            return [lg / L - 1.0, ht / L - h_t / L]

        sol = optimize.root(resid_t, v, method="hybr", options={"xtol": 1e-13})
        v = sol.x
    if max(abs(r) for r in resid(v)) > 1e-11:
        raise RuntimeError(f"reference force root-finding failed at eps={e}: {sol.message}")
    b = v[1] * r_mm * r_mm
    return math.pi * b * float(p_kpa) / 1000.0
