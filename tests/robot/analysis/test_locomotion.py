"""Locomotion: the motion comes from the gait and the anchoring, not from drift."""

import numpy as np
import pytest

from hpam_robot.analysis.locomotion import simulate, summarize
from hpam_robot.control.gait import TravellingWave
from hpam_robot.robots.worm import Worm, WormConfig

FAST_S = 3.0  # three wave cycles of the default gait


@pytest.fixture(scope="module")
def worm(worm_curves):
    return Worm(WormConfig(), curves=worm_curves)


@pytest.fixture(scope="module")
def gait_run(worm):
    worm.reset()
    return simulate(worm, TravellingWave(), FAST_S)


def test_gait_validation():
    for field, v in (("period_s", 0.0), ("phase_lag", 2.0), ("duty", 0.0), ("pressure_kpa", -1)):
        with pytest.raises(ValueError, match=field):
            TravellingWave(**{field: v})


def test_wave_runs_head_to_tail():
    g = TravellingWave(period_s=1.0, phase_lag=0.1, duty=0.2)
    on = [np.flatnonzero(g.command_kpa(t, 6)) for t in (0.05, 0.15, 0.25)]
    assert [list(o) for o in on] == [[5], [4, 5], [3, 4]]  # head (k = 5) first


def test_default_gait_advances_at_least_one_stroke_per_cycle(worm, gait_run):
    s = summarize(gait_run, TravellingWave().period_s)
    assert s.advance_per_cycle_mm * 1e-3 >= worm.stroke_max_m
    assert s.speed_mm_s > 0


def test_advance_is_explained_by_the_strain_history(gait_run):
    """Anchors hold: the advance is within 10 % of the no-slip reference."""
    s = summarize(gait_run, TravellingWave().period_s)
    assert abs(s.slip) < 0.1


def test_all_muscles_in_phase_do_not_crawl(worm, gait_run):
    worm.reset()
    tr = simulate(worm, TravellingWave(phase_lag=0.0), FAST_S)
    assert tr.eps.max() > 0.1  # the muscles did work
    assert abs(tr.advance_m()) < 0.05 * abs(gait_run.advance_m())


def test_no_pressure_no_motion(worm):
    worm.reset()
    tr = simulate(worm, TravellingWave(pressure_kpa=0.0), 1.0)
    # < 1 um: the floor's (soft) friction lets the settling lids shift the centroid a little
    assert abs(tr.advance_m()) < 1e-6
    # the lids only settle by ~0.4 um as the spring preload meets the (stiff, soft) fiber limit
    assert np.abs(tr.lid_x_m - tr.lid_x_m[0]).max() < 1e-5
    assert np.abs(tr.eps).max() < 1e-4


def test_zero_friction_conserves_momentum_and_does_not_advance(worm_curves, worm, gait_run):
    w0 = Worm(WormConfig(friction=0.0, floor_friction=0.0), curves=worm_curves)
    tr = simulate(w0, TravellingWave(), FAST_S)
    assert tr.eps.max() > 0.1  # the gait ran and the pads pressed the wall
    assert tr.wall_force_n.max() > 50.0
    stroke = worm.stroke_max_m
    assert np.abs(tr.momentum_kg_m_s).max() < 1e-6  # kg m/s; muscle forces are ~100 N
    # the lids' centroid only wobbles with the body's shape (the centre of mass stays)
    assert abs(tr.advance_m()) < 0.05 * stroke
    assert abs(tr.advance_m()) < 0.01 * abs(gait_run.advance_m())


@pytest.mark.parametrize("integrator", ["euler", "implicitfast"])
@pytest.mark.parametrize("dt", [1e-4, 2e-4])
def test_zero_friction_conserves_momentum_at_the_v1_defaults(table, integrator, dt):
    """Worm-v1's model (2 pads) and its faster variant (dt 2e-4 s) without friction: no tendon damping (joint damping
    only), so implicitfast conserves the axial momentum as Euler does (model notes: tendon
    damping under implicitfast did not)."""
    import mujoco

    cfg = WormConfig(friction=0.0, floor_friction=0.0, timestep_s=dt, n_pads=2)
    w0 = Worm(cfg, table)
    w0.model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    tr = simulate(w0, TravellingWave(), 1.0)
    assert tr.wall_force_n.max() > 50.0  # the pads pressed the wall
    assert np.abs(tr.momentum_kg_m_s).max() < 1e-6  # kg m/s; muscle forces are ~100 N


@pytest.mark.slow
def test_default_gait_ten_seconds(worm):
    """The issue's criterion: 10 s of the default gait, >= one stroke (eps_max h_max) per cycle."""
    worm.reset()
    g = TravellingWave()
    tr = simulate(worm, g, 10.0)
    s = summarize(tr, g.period_s)
    assert s.advance_per_cycle_mm * 1e-3 >= worm.stroke_max_m
