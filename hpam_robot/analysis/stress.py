"""Stress runs: random pressure commands for many physics steps, and the worst figures seen.

One routine for every robot with a :class:`~hpam_robot.actuation.bank.MuscleBank` (the worm, the arm,
single-muscle rigs), used by the stability tests and benchmarks.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..actuation.bank import MuscleBank


@dataclass(frozen=True)
class StressResult:
    """Worst figures of a random-command run: ``finite`` (qpos, qvel never NaN/inf),
    ``stretch`` (largest L / h_max - 1 over muscles and samples), ``ke`` (largest kinetic
    energy, J), ``energy`` (largest |kinetic + potential| energy, J), ``warnings`` (MuJoCo
    warning count), ``seconds`` (wall time)."""

    finite: bool
    stretch: float
    ke: float
    energy: float
    warnings: int
    seconds: float


def random_pressure_run(
    bank: MuscleBank,
    n_steps: int,
    rng: np.random.Generator,
    *,
    control_steps: int = 100,
    bang_bang: bool = False,
    step: Callable[[int], None] | None = None,
) -> StressResult:
    """Command random pressures (uniform in [0, p_max], or 0/p_max with ``bang_bang``) every
    ``control_steps`` physics steps for ``n_steps`` steps, sampling the worst figures after each
    control period. ``step(n)`` advances the physics (default ``bank.step``; the arm passes its
    compiled loop). Needs the model's energy flag for ``ke`` and ``energy``."""
    d = bank.data
    step = step or bank.step
    pmax = bank.curves.p_kpa_max
    finite, stretch, ke, energy = True, 0.0, 0.0, 0.0
    t0 = time.perf_counter()
    for _ in range(max(1, n_steps // control_steps)):
        cmd = pmax * (rng.random(bank.n) < 0.5) if bang_bang else rng.uniform(0.0, pmax, bank.n)
        bank.set_command(cmd)
        step(control_steps)
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            finite = False
            break
        stretch = max(stretch, bank.stretch_max())
        ke = max(ke, float(d.energy[1]))
        energy = max(energy, abs(float(d.energy.sum())))
    warnings = int(sum(d.warning[i].number for i in range(len(d.warning))))
    return StressResult(finite, stretch, ke, energy, warnings, time.perf_counter() - t0)
