"""A pressure cycle: the free (unloaded) contraction as the pressure goes up and back down.

Each pressure's maximum contraction (:func:`hpam_core.max_contraction`) is warm-started from the
previous one's. A superelastic fiber (:class:`hpam_core.model.fiber.Superelastic`) carries its history
from point to point: after each solve, every link's martensite fraction so far is the largest it
reached (its ``transformed``), so on the way down the links unload elastically, then revert on
the lower plateau, and the contraction at a pressure differs up and down (hysteresis). The other
laws have no history: up and down give the same equilibria (the path is a check of that).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..model.fiber import Superelastic
from ..model.spec import ModelSpec, as_spec
from ..solver import ConvergenceError, SolveResult
from .branch import max_contraction


@dataclass(frozen=True)
class CycleResult:
    """The points of a cycle in the order solved: ``p_kpa`` (kPa), ``up`` (True on the way
    up), ``eps_max`` (free contraction of the spec's h_max), ``fiber_stress_mpa`` (largest T / A,
    MPa), ``transformed`` (mean martensite fraction of the links, 0 without a superelastic
    fiber), and the results."""

    model: ModelSpec
    p_kpa: np.ndarray
    up: np.ndarray
    eps_max: np.ndarray
    fiber_stress_mpa: np.ndarray
    transformed: np.ndarray
    results: tuple[SolveResult, ...]


def pressure_cycle(design, p_kpa, *, down: bool = True, method: str = "newton",
                   options: dict | None = None) -> CycleResult:
    """Free contraction at the pressures ``p_kpa`` (increasing, kPa), then (``down``) back down
    through the same pressures but the top one. ``design``: a design or a
    :class:`~hpam_core.model.spec.ModelSpec`; a superelastic fiber starts from its own history
    (``transformed``; () is a virgin wire). Raises ConvergenceError naming the pressure that
    failed."""
    spec, options = as_spec(design, options)
    p = np.asarray(p_kpa, dtype=float)
    if p.ndim != 1 or p.size == 0 or not np.all(np.isfinite(p)) or np.any(p <= 0) \
            or np.any(np.diff(p) <= 0):
        raise ValueError("p_kpa must be a non-empty increasing sequence of pressures > 0 kPa")
    path = list(p) + (list(p[-2::-1]) if down else [])
    ups = [True] * p.size + [False] * (len(path) - p.size)
    results, stress, frac = [], [], []
    x0 = None
    for pk in path:
        try:
            r = max_contraction(spec, float(pk), method=method, options=options, x0=x0)
        except ConvergenceError as e:
            raise ConvergenceError(f"cycle: the free contraction at p = {pk:g} kPa failed: {e}",
                                   e.result) from None
        if not r.success:
            raise ConvergenceError(f"cycle: the free contraction at p = {pk:g} kPa failed: "
                                   f"{r.message}", r)
        results.append(r)
        stress.append(np.nan if r.fiber_stress_mpa is None else r.fiber_stress_mpa)
        x0 = r.joints
        if isinstance(spec.fiber, Superelastic) and r.fiber_transformed is not None:
            old = np.array(spec.fiber.transformed or np.zeros(r.fiber_transformed.size))
            xi = np.maximum(old, r.fiber_transformed)
            spec = replace(spec, fiber=replace(spec.fiber, transformed=tuple(map(float, xi))))
            frac.append(float(np.mean(r.fiber_transformed)))
        else:
            frac.append(0.0)
    return CycleResult(model=spec, p_kpa=np.array(path), up=np.array(ups),
                       eps_max=np.array([r.eps for r in results]),
                       fiber_stress_mpa=np.array(stress), transformed=np.array(frac),
                       results=tuple(results))


__all__ = ["CycleResult", "pressure_cycle"]
