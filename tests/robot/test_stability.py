"""Stability under random pressure commands at the default timestep."""

import numpy as np
import pytest

from hpam_robot.worm import Worm, WormConfig


def _energy_bound_j(worm):
    """Work of one full contraction of every muscle at the table's largest pressure (J)."""
    c = worm.bank.curves
    e = np.linspace(0.0, c.eps_hi, 2001)
    F = c.force_n(e, c.p_kpa_max)
    return worm.n * float(np.trapezoid(F, e)) * c.h_max_m


def run_random(worm, n_steps, rng, *, control_steps=100, bang_bang=False):
    """Random commands every ``control_steps`` physics steps; returns the worst figures."""
    d, bank = worm.data, worm.bank
    h = worm.config.h_max_m
    pmax = bank.curves.p_kpa_max
    worst_len = 0.0
    worst_ke = 0.0
    finite = True
    for _ in range(n_steps // control_steps):
        if bang_bang:
            cmd = pmax * (rng.random(worm.n) < 0.5)
        else:
            cmd = rng.uniform(0.0, pmax, worm.n)
        bank.set_command(cmd)
        bank.step(control_steps)
        finite &= bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))
        if not finite:
            break
        worst_len = max(worst_len, float(d.ten_length[bank.tendon_ids].max()) / h)
        worst_ke = max(worst_ke, float(d.energy[1]))
    warnings = sum(d.warning[i].number for i in range(len(d.warning)))
    return finite, worst_len, worst_ke, warnings


@pytest.mark.parametrize("bang_bang", [False, True])
def test_random_pressures_short(worm_curves, bang_bang):
    worm = Worm(WormConfig(), curves=worm_curves)
    rng = np.random.default_rng(1234)
    finite, worst_len, worst_ke, warnings = run_random(worm, 20_000, rng, control_steps=50,
                                                       bang_bang=bang_bang)
    assert finite
    assert worst_len <= 1.005  # no muscle stretched past h_max by more than 0.5 %
    assert worst_ke < _energy_bound_j(worm)
    assert warnings == 0


@pytest.mark.slow
def test_random_pressures_1e5_steps(worm_curves):
    worm = Worm(WormConfig(), curves=worm_curves)
    rng = np.random.default_rng(99)
    finite, worst_len, worst_ke, warnings = run_random(worm, 100_000, rng)
    assert finite
    assert worst_len <= 1.005
    assert worst_ke < _energy_bound_j(worm)
    assert warnings == 0
