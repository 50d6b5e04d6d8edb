"""Design spaces: the designs a map evaluates, as a grid or a space-filling sample.

An axis is a :class:`~hpam_core.model.design.MuscleDesign` field (``r_mm``, ``alpha_deg``, ``t_mm``,
``n_fibers``, ``fiber_diameter_mm``, ``n_joints``, ...) or ``h_over_r``, the relaxed height over
the end radius (the paper's Figs. 10-12 axis): ``h_max_mm = h_over_r * r_mm``. Fields not on an
axis come from the ``base`` design. Integer fields (``n_fibers``, ``n_joints``) are rounded to the
nearest integer in a sample. Every design is validated (bad values raise ValueError naming the
field).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..model.design import MuscleDesign, _check_int

MAX_DESIGNS = 100_000
"""Most designs of one map (grid or sample): ~1 s of solves each, so 100,000 are about a day on
one core; a 1e10-design grid was accepted and grew by ~24 MB/s before any design ran."""

DERIVED_AXES = ("h_over_r",)
INTEGER_FIELDS = ("n_fibers", "n_joints")
_NON_AXES = ("ogden", "stretch", "fiber_bending")


def axis_names() -> tuple[str, ...]:
    """Every name an axis may take."""
    fields = tuple(f for f in MuscleDesign.__dataclass_fields__ if f not in _NON_AXES)
    return DERIVED_AXES + fields


def _check_axis_name(name: str) -> None:
    if name not in axis_names():
        raise ValueError(f"unknown design axis {name!r}; valid: {list(axis_names())}")


def design_at(base: MuscleDesign, values: Mapping[str, float]) -> MuscleDesign:
    """``base`` with the axis ``values`` applied (``h_over_r`` after ``r_mm``)."""
    if not isinstance(base, MuscleDesign):
        raise ValueError(f"base must be a MuscleDesign, got {type(base).__name__}")
    changes = {}
    for k, v in values.items():
        _check_axis_name(k)
        if k in DERIVED_AXES:
            continue
        changes[k] = int(v) if k in INTEGER_FIELDS and float(v).is_integer() else v
    if "h_over_r" in values:
        if "h_max_mm" in values:
            raise ValueError("give h_over_r or h_max_mm as an axis, not both")
        h = float(values["h_over_r"])
        if not math.isfinite(h) or h <= 0.0:
            raise ValueError(f"h_over_r must be finite and > 0, got {values['h_over_r']}")
        changes["h_max_mm"] = h * float(changes.get("r_mm", base.r_mm))
    return base.with_(**changes) if changes else base


def grid(base: MuscleDesign, axes: Mapping[str, Sequence[float]]) -> list[MuscleDesign]:
    """The Cartesian product of the axis values (the last axis varies fastest).

    >>> from hpam_core import preset
    >>> len(grid(preset("table1-a60"), {"h_over_r": [1, 2, 3], "alpha_deg": [0, 60]}))
    6
    """
    names = list(axes)
    for n in names:
        _check_axis_name(n)
    vals = []
    for n in names:
        v = np.atleast_1d(np.asarray(axes[n], dtype=float))
        if v.ndim != 1 or v.size == 0:
            raise ValueError(f"axis {n!r} must be a non-empty 1-D list of values")
        vals.append(v.tolist())
    size = math.prod(len(v) for v in vals)
    if size > MAX_DESIGNS:
        raise ValueError(f"the grid has {size} designs, at most {MAX_DESIGNS} (a map of that "
                         "many designs takes hours); use fewer axis values")
    return [design_at(base, dict(zip(names, combo))) for combo in itertools.product(*vals)]


def sample(
    base: MuscleDesign,
    ranges: Mapping[str, tuple[float, float]],
    n: int,
    *,
    seed: int = 0,
) -> list[MuscleDesign]:
    """``n`` designs from a scrambled Latin hypercube over the ``ranges`` (lo, hi) per axis.

    The same ``seed`` gives the same designs on every machine (scipy's ``qmc.LatinHypercube``).
    Integer axes are rounded; a range with lo == hi fixes that axis.
    """
    _check_int("n", n, 1, MAX_DESIGNS)
    names = list(ranges)
    if not names:
        raise ValueError("ranges must name at least one axis")
    lo, hi = [], []
    for k in names:
        _check_axis_name(k)
        try:
            a, b = (float(x) for x in ranges[k])
        except (TypeError, ValueError):
            raise ValueError(f"range of {k!r} must be (lo, hi), got {ranges[k]!r}") from None
        if not (math.isfinite(a) and math.isfinite(b)) or b < a:
            raise ValueError(f"range of {k!r} must be finite with lo <= hi, got ({a}, {b})")
        lo.append(a)
        hi.append(b)
    from scipy.stats import qmc

    u = qmc.LatinHypercube(d=len(names), seed=int(seed)).random(int(n))
    x = np.asarray(lo) + u * (np.asarray(hi) - np.asarray(lo))
    out = []
    for row in x:
        vals = {k: (float(round(v)) if k in INTEGER_FIELDS else float(v))
                for k, v in zip(names, row)}
        out.append(design_at(base, vals))
    return out


def parse_axis(text: str) -> list[float]:
    """CLI axis syntax: ``"a,b,c"`` (values) or ``"lo:hi:n"`` (n values from lo to hi)."""
    s = str(text).strip()
    try:
        if ":" in s:
            parts = s.split(":")
            if len(parts) != 3:
                raise ValueError
            lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1:
                raise ValueError
            return np.linspace(lo, hi, n).tolist() if n > 1 else [lo]
        return [float(v) for v in s.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"axis values must be 'a,b,c' or 'lo:hi:n' (n >= 1), got {text!r}") from None


__all__ = ["axis_names", "design_at", "grid", "parse_axis", "sample"]
