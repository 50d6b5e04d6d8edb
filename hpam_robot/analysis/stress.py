"""Stress runs: random pressure commands for many physics steps, and the worst figures seen.

One routine for every :class:`~hpam_robot.robots.base.MuscleRobot` (the worm, the arm), used by
the stability tests and benchmarks.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..robots.base import MuscleRobot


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
    robot: MuscleRobot,
    n_steps: int,
    rng: np.random.Generator,
    *,
    control_steps: int = 100,
    bang_bang: bool = False,
) -> StressResult:
    """Command random pressures (uniform in [0, p_max], or 0/p_max with ``bang_bang``) every
    ``control_steps`` physics steps for ``n_steps`` steps (``robot.step``), sampling the worst
    figures after each control period. Needs the model's energy flag for ``ke`` and ``energy``."""
    d, n = robot.data, robot.n_muscles
    pmax = robot.p_kpa_max
    finite, stretch, ke, energy = True, 0.0, 0.0, 0.0
    t0 = time.perf_counter()
    for _ in range(max(1, n_steps // control_steps)):
        cmd = pmax * (rng.random(n) < 0.5) if bang_bang else rng.uniform(0.0, pmax, n)
        robot.set_pressures(cmd)
        robot.step(control_steps)
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            finite = False
            break
        stretch = max(stretch, robot.stretch_max())
        ke = max(ke, robot.kinetic_energy_j())
        energy = max(energy, abs(robot.energy_j()))
    warnings = int(sum(d.warning[i].number for i in range(len(d.warning))))
    return StressResult(finite, stretch, ke, energy, warnings, time.perf_counter() - t0)
