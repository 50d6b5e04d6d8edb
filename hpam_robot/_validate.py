"""Argument checks shared by the robot configs and envs: errors name the field and its range."""

from __future__ import annotations

import math
from dataclasses import fields, replace

import numpy as np


def check_number(name: str, value, lo: float, hi: float, *, lo_open=False, hi_open=False) -> float:
    """``float(value)`` if finite and within the bounds, else ValueError naming ``name``."""
    br = ("(" if lo_open else "[", ")" if hi_open else "]")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in {br[0]}{lo}, {hi}{br[1]}, got {value!r}") \
            from None
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if isinstance(value, bool) or not ok:
        raise ValueError(f"{name} must be in {br[0]}{lo}, {hi}{br[1]}, got {value!r}")
    return v


def check_int(name: str, value, lo: int, hi: int) -> int:
    """``int(value)`` if an integer (not a bool) in [lo, hi], else ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def check_range(name: str, value, lo: float, hi: float, *, lo_open=False, integer=False) -> None:
    """The config form: an integer in [lo, hi] if ``integer``, else a number in [lo, hi] (or
    (lo, hi] with ``lo_open``)."""
    if integer:
        check_int(name, value, lo, hi)
    else:
        check_number(name, value, lo, hi, lo_open=lo_open)


def check_gravity(value) -> tuple[float, float, float]:
    """Three finite numbers (m/s^2) as a tuple, else ValueError."""
    try:
        g = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        g = ()
    if len(g) != 3 or not all(math.isfinite(v) for v in g):
        raise ValueError(f"gravity must be 3 finite numbers (m/s^2), got {value!r}")
    return g


def replace_checked(config, changes: dict):
    """``dataclasses.replace`` for a frozen config, refusing unknown field names (the copy is
    validated again by its ``__post_init__``)."""
    names = {f.name for f in fields(config)}
    unknown = set(changes) - names
    if unknown:
        raise ValueError(f"unknown {type(config).__name__} fields {sorted(unknown)}")
    return replace(config, **changes)
