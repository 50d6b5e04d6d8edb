"""Tables the worm and arm benchmarks share: steps/s of the actuator layer against bare mj_step
on the same model, and the long random-pressure stability run. Imported by bench_worm.py and
bench_arm.py (this folder is on sys.path when they run)."""

from __future__ import annotations

import time
from collections.abc import Callable

import mujoco
import numpy as np

from hpam_robot.analysis.stress import random_pressure_run
from hpam_robot.robots.base import MuscleRobot


def _best_us(fn: Callable[[], None], n: int, reps: int) -> float:
    best = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def steps_per_second(robot: MuscleRobot, n: int, *, reps: int = 5,
                     robot_step_label: str | None = None) -> None:
    """Print us/step and steps/s (best of ``reps`` runs of ``n`` steps, alternating): bare
    mj_step, mj_step1 + mj_step2, the numpy bank (bank.step), the robot's own step when it runs
    another path (``robot_step_label`` names it), and the bank's lookup alone."""
    m, d, bank = robot.model, robot.data, robot.bank
    s1, s2 = mujoco.mj_step1, mujoco.mj_step2

    def bare():
        for _ in range(n):
            mujoco.mj_step(m, d)

    def split():
        for _ in range(n):
            s1(m, d)
            s2(m, d)

    rows = {"bare mj_step": [], "mj_step1 + mj_step2 only": [],
            "with numpy layer (bank.step)": []}
    if robot_step_label:
        rows[robot_step_label] = []
    runs = {"bare mj_step": bare, "mj_step1 + mj_step2 only": split,
            "with numpy layer (bank.step)": lambda: bank.step(n),
            robot_step_label: lambda: robot.step(n)}
    for _ in range(reps):  # alternate the variants so load changes hit them alike
        for name, times in rows.items():
            times.append(_best_us(runs[name], n, 1))
    best = {k: min(v) for k, v in rows.items()}
    look = _best_us(lambda: [bank._lookup() for _ in range(n)], n, 1)
    print(f"{'':32}{'us/step':>9} {'steps/s':>10}")
    for name, us in best.items():
        print(f"{name:32}{us:9.1f} {1e6 / us:10.0f}")
    print(f"{'  (numpy lookup + ctrl write)':32}{look:9.1f}")
    bare_us = best["bare mj_step"]
    ratios = ", ".join(f"{k.split('(')[-1].rstrip(')')} {bare_us / v:.2f}"
                       for k, v in best.items() if k not in ("bare mj_step",
                                                             "mj_step1 + mj_step2 only"))
    print(f"ratio (with layer / bare steps per second): {ratios}  (target >= 0.6); nv {m.nv}, "
          f"ntendon {m.ntendon}, ncon {d.ncon}, nefc {d.nefc}")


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
