"""Stability under random pressure commands at the default timestep, worm and arm."""

import numpy as np
import pytest

from hpam_robot.analysis.stress import random_pressure_run
from hpam_robot.robots.arm import Arm, ArmConfig
from hpam_robot.robots.worm import Worm, WormConfig

ROBOTS = {"worm": (Worm, WormConfig, 1234), "arm": (Arm, ArmConfig, 11)}  # class, config, seed


def _check(robot, r) -> None:
    assert r.finite
    assert r.stretch <= 0.005  # no muscle stretched past h_max by more than 0.5 %
    assert r.ke < robot.work_bound_j()
    assert r.warnings == 0


@pytest.mark.parametrize("kind", sorted(ROBOTS))
@pytest.mark.parametrize("bang_bang", [False, True])
def test_random_pressures_short(request, kind, bang_bang):
    cls, cfg, seed = ROBOTS[kind]
    robot = cls(cfg(), curves=request.getfixturevalue(f"{kind}_curves"))
    r = random_pressure_run(robot, 20_000, np.random.default_rng(seed), control_steps=50,
                            bang_bang=bang_bang)
    _check(robot, r)


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(ROBOTS))
def test_random_pressures_1e5_steps(request, kind):
    cls, cfg, _ = ROBOTS[kind]
    robot = cls(cfg(), curves=request.getfixturevalue(f"{kind}_curves"))
    _check(robot, random_pressure_run(robot, 100_000, np.random.default_rng(99)))
