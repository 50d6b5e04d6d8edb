"""Argument checks shared by the robot configs: errors name the field and its allowed range."""

from __future__ import annotations

import math

import numpy as np


def check_range(name: str, value, lo: float, hi: float, *, lo_open=False, integer=False) -> None:
    """Raise ValueError unless ``value`` is a finite number (an integer if ``integer``) in
    [lo, hi] (or (lo, hi] with ``lo_open``)."""
    if integer and (isinstance(value, bool) or not isinstance(value, (int, np.integer))):
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in [{lo}, {hi}], got {value!r}") from None
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        br = "(" if lo_open else "["
        raise ValueError(f"{name} must be in {br}{lo}, {hi}], got {value!r}")
