"""Stability under random pressure commands at the default timestep."""

import numpy as np
import pytest

from hpam_robot.analysis.stress import random_pressure_run
from hpam_robot.robots.worm import Worm, WormConfig


@pytest.mark.parametrize("bang_bang", [False, True])
def test_random_pressures_short(worm_curves, bang_bang):
    worm = Worm(WormConfig(), curves=worm_curves)
    rng = np.random.default_rng(1234)
    r = random_pressure_run(worm.bank, 20_000, rng, control_steps=50, bang_bang=bang_bang)
    assert r.finite
    assert r.stretch <= 0.005  # no muscle stretched past h_max by more than 0.5 %
    assert r.ke < worm.bank.work_bound_j()
    assert r.warnings == 0


@pytest.mark.slow
def test_random_pressures_1e5_steps(worm_curves):
    worm = Worm(WormConfig(), curves=worm_curves)
    rng = np.random.default_rng(99)
    r = random_pressure_run(worm.bank, 100_000, rng)
    assert r.finite
    assert r.stretch <= 0.005
    assert r.ke < worm.bank.work_bound_j()
    assert r.warnings == 0
