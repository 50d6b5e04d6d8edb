"""Input checks shared by the closed-form muscle types (ValueError naming the field)."""

from __future__ import annotations

import math

import numpy as np


def positive(name: str, v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number > 0, got {v!r}") from None
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    return x


def eps_p(eps, p_kpa, p_kpa_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Broadcast (eps, p) as float arrays; NaN/inf eps or p outside [0, p_kpa_max] refused."""
    e = np.asarray(eps, dtype=float)
    p = np.asarray(p_kpa, dtype=float)
    if not np.all(np.isfinite(e)):
        raise ValueError("eps must be finite")
    if not (np.all(np.isfinite(p)) and np.all(p >= 0.0) and np.all(p <= p_kpa_max)):
        raise ValueError(f"p_kpa must be in [0, {p_kpa_max:g}] kPa")
    try:
        return np.broadcast_arrays(e, p)
    except ValueError:
        raise ValueError(f"eps {e.shape} and p_kpa {p.shape} do not broadcast") from None
