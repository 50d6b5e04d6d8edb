"""The straight-fiber muscle (alpha = 0, no rubber, no fiber bending) from its closed form.

Fibers of length h_max run straight between two lids of radius r (the alpha = 0 h-PAM with
t = 0). The loaded equilibrium profile (:mod:`hpam_core.model.reference`) is dz/ds = (r^2 + b)/(R^2 + b)
with equator radius R and load parameter b (mm^2); the axial force is F = pi b p. Without rubber
the shape does not depend on p: b, R and V are functions of eps alone and F is linear in p. So
the type tabulates one curve: for b on a geometric grid it finds R from the meridian length
(= h_max) by brentq and takes height and volume from the quadratures, which gives eps(b), R(b),
V(b) exactly at the nodes; between nodes cubic splines in u = sqrt(eps) interpolate g = b u (smooth: F ~ eps^-1/2 as
eps -> 0) and R, and a cubic Hermite spline V with its exact slope dV/deps = pi b h_max
(virtual work: p dV = F h_max deps).

Clamping (as :class:`hpam_core.table.ForceTable`): eps below the smallest node (``eps_lo``,
about 1e-6 of eps_max) follows the tabulated asymptote F = pi p g(eps_lo) / sqrt(eps) (eps <= 0 is taken at
eps_lo); eps >= eps_max gives F = 0, dF = 0, R and V of eps_max. At p = 0: F = 0, r_max = r.
Accuracy against the root-finding reference ``reference.force_n``: tests/core/test_muscles.py.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import interpolate, optimize

from ..model import reference
from ._checks import eps_p, positive

N_NODES = 96  # b nodes; the spline error is < 1e-6 relative (test_muscles)


@functools.lru_cache(maxsize=32)
def _curve(h_over_r: float, n: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """(eps, b, R, V) at r = 1 mm, increasing eps, b from 100 h^2 down to 0 (eps_max)."""
    L = h_over_r
    rows = []
    for s in np.concatenate([np.geomspace(1e2, 1e-6, n - 1), [0.0]]):
        b = s * L * L

        def resid(R, b=b):
            return reference.profile_mm(1.0, R, b)[0] - L

        R = optimize.brentq(resid, 1.0 + 1e-15, 1.0 + L, xtol=1e-15, rtol=1e-15)
        _, h, v = reference.profile_mm(1.0, R, b)
        rows.append((1.0 - h / L, b, R, v))
    e, b, R, V = (np.array(c) for c in zip(*rows))
    keep = np.concatenate([[True], np.diff(e) > 1e-13])  # strictly increasing nodes
    return e[keep], b[keep], R[keep], V[keep]


@dataclass(frozen=True)
class StraightFiberMuscle:
    """The straight-fiber muscle: lids of radius ``r_mm``, fibers of length ``h_max_mm`` (mm);
    pressures up to ``p_kpa_max`` (kPa). A :class:`hpam_core.muscles.MuscleModel`."""

    r_mm: float = 25.0
    h_max_mm: float = 50.0
    p_kpa_max: float = 100.0
    _s: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("r_mm", "h_max_mm", "p_kpa_max"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        x = self.h_max_mm / self.r_mm
        if x > 200.0:
            raise ValueError(f"h_max_mm / r_mm must be <= 200, got {x:g}")
        e, b, R, V = _curve(x, N_NODES)
        r, r2, r3 = self.r_mm, self.r_mm ** 2, self.r_mm ** 3
        u = np.sqrt(e)  # the splines run in u = sqrt(eps): b ~ 1/u is smooth there
        g = b * r2 * u  # b in mm^2 at this r
        object.__setattr__(self, "_s", {
            "eps_lo": float(e[0]), "eps_max": float(e[-1]),
            "g": interpolate.CubicSpline(u, g), "R": interpolate.CubicSpline(u, R * r),
            "V": interpolate.CubicHermiteSpline(u, V * r3, 2.0 * u * math.pi * b * x * r3),
            "g_lo": float(g[0]),
        })

    @property
    def design_label(self) -> str:
        return f"straight-fiber r={self.r_mm:g} h={self.h_max_mm:g}"

    def _clamped(self, eps, p_kpa):
        e, p = eps_p(eps, p_kpa, self.p_kpa_max)
        s = self._s
        ec = np.clip(e, s["eps_lo"], s["eps_max"])
        return e, p, ec, s

    def lookup(self, eps, p_kpa) -> tuple[NDArray, NDArray, NDArray]:
        """(F in N, dF/deps in N, r_max in mm) at (eps, p_kpa), broadcast shape."""
        e, p, ec, s = self._clamped(eps, p_kpa)
        pm = p * 1e-3  # MPa: N / mm^2
        uc = np.sqrt(ec)
        g = np.where(e < s["eps_lo"], s["g_lo"], s["g"](uc))
        dg_du = np.where(e < s["eps_lo"], 0.0, s["g"](uc, 1))
        eff = np.maximum(e, s["eps_lo"])
        eff = np.where(e >= s["eps_max"], s["eps_max"], eff)
        rs = np.sqrt(eff)
        F = math.pi * pm * g / rs
        # F = pi p g(u) / u with u = sqrt(eps): dF/deps = pi p (g' u - g) / (2 u^3)
        dF = math.pi * pm * (dg_du * rs - g) / (2.0 * rs ** 3)
        top = e >= s["eps_max"]
        F = np.where(top, 0.0, np.maximum(F, 0.0))
        dF = np.where(top, 0.0, dF)
        R = np.where(p > 0.0, s["R"](np.sqrt(ec)), self.r_mm)
        return F, dF, R

    def volume_mm3(self, eps, p_kpa) -> NDArray:
        """Inner volume (mm^3): the shape's at eps (independent of p > 0); the relaxed cylinder
        pi r^2 h_max at p = 0 (the tables' convention)."""
        _e, p, ec, s = self._clamped(eps, p_kpa)
        return np.where(p > 0.0, s["V"](np.sqrt(ec)), math.pi * self.r_mm ** 2 * self.h_max_mm)

    def eps_max(self, p_kpa) -> NDArray:
        """Free contraction (independent of p: no rubber), shape of p_kpa."""
        p = np.asarray(p_kpa, dtype=float)
        eps_p(0.0, p, self.p_kpa_max)
        return np.full(p.shape, self._s["eps_max"])


__all__ = ["StraightFiberMuscle"]
