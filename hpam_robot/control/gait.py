"""Peristaltic gait: a travelling wave of contraction, from head to tail.

Muscle k is counted from the tail (k = 0) to the head (k = n - 1), as in :mod:`hpam_robot.robots.worm`. Muscle k is
pressurised to ``pressure_kpa`` while the wave phase

    s_k(t) = frac(t / period_s - (n - 1 - k) * phase_lag)

is below ``duty``, and vented (0 kPa) otherwise. The head (k = n - 1) fires first and each
muscle nearer the tail ``phase_lag`` cycles later, so the wave of contraction and anchoring runs
from head to tail, the direction that drives an anchored peristaltic crawler forward (toward the
head). ``phase_lag = 0`` fires all muscles in phase.

Units: s, kPa; ``phase_lag`` and ``duty`` are fractions of a cycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class TravellingWave:
    """A square-wave peristaltic gait (see the module docstring).

    period_s      wave period T, in (0, 100] s
    phase_lag     phase delay between neighbouring muscles, in [-1, 1] cycles (negative: the wave
                  runs tail to head, driving the worm backward)
    duty          fraction of the period each muscle is pressurised, in (0, 1]
    pressure_kpa  command while pressurised, in [0, 1e4] kPa (the bank caps it at the table's max)
    """

    period_s: float = 1.0
    phase_lag: float = 1.0 / 6.0
    duty: float = 1.0 / 3.0
    pressure_kpa: float = 50.0

    def __post_init__(self) -> None:
        for name, lo, hi, lo_open in (
            ("period_s", 0.0, 100.0, True),
            ("phase_lag", -1.0, 1.0, False),
            ("duty", 0.0, 1.0, True),
            ("pressure_kpa", 0.0, 1e4, False),
        ):
            v = getattr(self, name)
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be a number, got {v!r}") from None
            if not (math.isfinite(f) and (f > lo if lo_open else f >= lo) and f <= hi):
                br = "(" if lo_open else "["
                raise ValueError(f"{name} must be in {br}{lo}, {hi}], got {v!r}")
            object.__setattr__(self, name, f)

    def with_(self, **changes) -> TravellingWave:
        return replace(self, **changes)

    def phases(self, t_s: float, n: int) -> NDArray:
        """Wave phase s_k in [0, 1) of each of n muscles at time t_s."""
        k = np.arange(n)
        return np.mod(t_s / self.period_s - (n - 1 - k) * self.phase_lag, 1.0)

    def command_kpa(self, t_s: float, n: int) -> NDArray:
        """Commanded pressures (kPa), shape (n,), tail to head."""
        return np.where(self.phases(t_s, n) < self.duty, self.pressure_kpa, 0.0)

    def cycles(self, duration_s: float) -> float:
        """Number of wave cycles in ``duration_s``."""
        return duration_s / self.period_s


__all__ = ["TravellingWave"]
