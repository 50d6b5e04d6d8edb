"""Tables the worm and arm benchmarks share: the long random-pressure stability run (steps/s of
the in-engine muscles against bare mj_step: bench_engine.py). Imported by bench_worm.py and
bench_arm.py (this folder is on sys.path when they run)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hpam_robot.analysis.stress import random_pressure_run
from hpam_robot.robots.base import MuscleRobot


def long_stability(make_robot: Callable[[], MuscleRobot], n: int, seed: int = 2024) -> None:
    """One row per command kind (uniform, bang-bang): the worst figures of ``n`` physics steps
    of random pressures, a new command every 100 steps."""
    for name, bang_bang in (("uniform", False), ("bang-bang", True)):
        robot = make_robot()
        r = random_pressure_run(robot, n, np.random.default_rng(seed), bang_bang=bang_bang)
        print(f"{name:10} finite {r.finite}, MuJoCo warnings {r.warnings}, max stretch past "
              f"h_max {r.stretch:.2e} (limit 5e-3), max kinetic energy {r.ke:.3e} J, "
              f"max |total energy| {r.energy:.3e} J (bound: one full stroke of every muscle "
              f"{robot.work_bound_j():.3f} J), {r.seconds:.1f} s wall")
