"""The table's grid and its interpolants: pressure and contraction nodes, and the per-cell
coefficients of C1 piecewise cubics (spline or monotone PCHIP slopes) in one and two variables.
See :mod:`hpam_core.table` for the grid's definition."""

from __future__ import annotations

import math

import numpy as np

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


def check_resolution(p_kpa_max, n_p, n_eps, p_scale_kpa) -> tuple[float, int, int, float]:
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


def bicubic_coefficients(f: np.ndarray, monotone: bool = False) -> np.ndarray:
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


def cubic_coefficients(y: np.ndarray) -> np.ndarray:
    """Per-cell coefficients (n - 1, 4) of the not-a-knot cubic spline through y (n,) at unit spacing:
    value = sum_b c[j, b] t^b."""
    from scipy.interpolate import CubicSpline

    cs = CubicSpline(np.arange(y.size, dtype=float), y)
    return np.ascontiguousarray(cs.c[::-1].T)  # scipy: highest power first

