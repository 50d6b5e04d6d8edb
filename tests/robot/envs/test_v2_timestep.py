"""Worm-v2 and Arm-v2 at their larger timesteps (issue 22): the guard's verdicts on the corners of
the frontier grid (benchmarks/bench_frontier_worm.py, bench_arm_frontier.py: accepted corners
within 2 % of their converged reference, refused ones beyond it), and the batch and state
machinery bit-exact at the new defaults."""

import gymnasium as gym
import mujoco
import mujoco.batch
import numpy as np
import pytest

import hpam_robot  # noqa: F401
from hpam_robot.envs.worm_v2 import v2_config
from hpam_robot.robots.arm import ARM_V2_CHANGES, Arm, ArmConfig
from hpam_robot.robots.worm import Worm

STATE = mujoco.mjtState.mjSTATE_INTEGRATION
LAG = {"line": None, "gas": None, "limit_timeconst_s": 1e-3, "integrator": ""}


@pytest.fixture(scope="module")
def worm_v2():
    return v2_config()


@pytest.fixture(scope="module")
def worm_v2_curves(worm_v2):
    return Worm.make_curves(worm_v2.force_lookup(), worm_v2)


def _worm_ok(cfg, curves) -> bool:
    a = Worm.assess_config(cfg, curves)
    return a.ok


def test_v2_defaults_are_the_frontier_choice(worm_v2):
    assert worm_v2.timestep_s == 1e-3 and worm_v2.limit_timeconst_s == 2e-3
    assert worm_v2.wall_contact == "planes" and worm_v2.guard_model == "calibrated"
    assert worm_v2.gas is not None  # the gas model is Worm-v2's default pneumatics
    assert worm_v2.implicit_stiffness == 1.0  # backward Euler of the muscles' stiffness
    assert worm_v2.integrator == "discrete"
    arm = ArmConfig(**ARM_V2_CHANGES)
    assert arm.timestep_s == 5e-4 and arm.limit_timeconst_s == 2e-3
    assert arm.implicit_stiffness == 0.0  # 1e-3 s implicit: 1.4 %, but stops chatter
    env = gym.make("hpam/Worm-v2")
    u = env.unwrapped
    assert u.frame_skip == 20 and u.robot.stability.ok
    assert u.model.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
    env.close()
    lag = gym.make("hpam/Worm-v2", pneumatics="lag").unwrapped  # no gas: no implicit stiffness
    assert lag.config.timestep_s == 2.5e-4 and lag.config.limit_timeconst_s == 1e-3
    assert lag.model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert lag.robot.stability.ok
    lag.close()


EXPLICIT = {"implicit_stiffness": 0.0}


@pytest.mark.parametrize("changes,dt,accepted", [
    # errors: bench_frontier_worm.py --model v2 (4 s, hand-made wave / CEM gait, against the same
    # model at dt 2.5e-5 s; benchmarks/results/frontier/worm_v2.txt)
    ({}, 1e-3, True),  # the default: implicit stiffness, discrete integrator: +0.6 % / +0.1 %
    ({}, 5e-4, True),
    ({"integrator": "implicitfast"}, 1e-3, False),  # -123 % / -81 %: the stops chatter
    ({"integrator": "implicitfast", "limit_timeconst_s": 1e-3}, 5e-4, True),  # +0.8 / +0.3 %
    ({**EXPLICIT, "integrator": ""}, 2.5e-4, True),  # explicit: +0.2 % / +0.3 %
    ({**EXPLICIT, "integrator": ""}, 5e-4, False),  # -5.4 % / -15 % (the trapped gas)
    ({**LAG, "valve_tau_s": 0.05}, 2.5e-4, True),  # -0.1 %
    ({**LAG, "valve_tau_s": 0.05}, 5e-4, False),  # -0.8 %, but the valve-limited estimate
    # cannot tell it from the 5 ms lag's +8.1 % (CEM) at 2.5e-4 s with 2e-3 s constraints:
    ({**LAG, "valve_tau_s": 0.005, "limit_timeconst_s": 2e-3}, 2.5e-4, False),
    ({**LAG, "valve_tau_s": 0.005}, 5e-4, False),  # +0.7 % (wave) but +9.1 % (CEM gait)
    ({**LAG, "valve_tau_s": 0.05, "limit_timeconst_s": 2e-3}, 1e-3, False),  # +217 %: the
    # muscle curve's slope at its working point (5.7e4 N/m on 2.6 g)
    ({**LAG, "valve_tau_s": 0.0}, 1e-4, False),  # the ideal valve (+10 .. +25 %)
    ({**LAG, "valve_tau_s": 0.0}, 2.5e-4, False),
])
def test_worm_guard_on_the_grid_corners(worm_v2, worm_v2_curves, changes, dt, accepted):
    cfg = worm_v2.with_(**changes, timestep_s=dt)
    assert _worm_ok(cfg, worm_v2_curves) is accepted


def test_worm_guard_refuses_a_timestep_that_would_soften_the_contact(worm_v2):
    """dt > tc / 2 (here 2e-3 s > 1e-3 s): MuJoCo would raise the contacts' time constant to
    2 dt and soften them silently; the config refuses it, naming the field."""
    with pytest.raises(ValueError, match="limit_timeconst_s"):
        worm_v2.with_(timestep_s=2e-3)
    cfg = worm_v2.with_(timestep_s=8e-4)
    names = {e.name: e for e in Worm.assess_config(cfg, Worm.make_curves(
        cfg.force_lookup(), cfg)).elements}
    assert names["constraints"].limit_s == 2e-3 and names["constraints"].safety == 0.5


@pytest.mark.parametrize("valve,dt,accepted", [
    ("gas", 5e-4, True),  # Arm-v2's default: 0.35 % on the tip
    ("gas", 1e-3, False),  # 2.9 % (the trapped gas)
    ("gas implicit", 5e-4, True),  # implicit stiffness alpha 1: 1.47 %
    ("gas implicit", 1e-3, False),  # 2.75 % (and stops chatter)
    ("lag", 1e-3, True),  # 0.76 %
    ("ideal", 2.5e-4, False),  # 3.7 %
    ("ideal", 1e-4, True),  # 1.5 %
])
def test_arm_guard_on_the_grid_corners(arm_curves, valve, dt, accepted):
    base = ArmConfig(**ARM_V2_CHANGES)
    changes = {"gas": {}, "gas implicit": {"implicit_stiffness": 1.0},
               "lag": {"gas": None, "valve_tau_s": 0.05},
               "ideal": {"gas": None, "valve_tau_s": 0.0}}[valve]
    arm = Arm(base.with_(**changes, timestep_s=dt), stability="off")
    assert arm.stability.ok is accepted


def _robots():
    return {"Worm-v2": lambda: Worm(v2_config()), "Arm-v2": lambda: Arm(ArmConfig(
        **ARM_V2_CHANGES))}


@pytest.mark.parametrize("name", ["Worm-v2", "Arm-v2"])
def test_batch_is_a_loop_over_single_worlds_at_the_v2_defaults(name):
    """mujoco.batch.Batch on 2 threads steps every world bit for bit as mj_step alone, at the new
    timestep, contacts and gas model."""
    robot = _robots()[name]()
    m, mus = robot.model, robot.bank.actuator_ids
    rng = np.random.default_rng(5)
    nsim, nstep = 3, 40
    ctrl = rng.uniform(0.0, robot.p_kpa_max, (3, nsim, mus.size))
    batch = mujoco.batch.Batch(m, nsim, 2)
    batch.reset()
    bctrl = batch.bind("ctrl")
    for u in ctrl:
        bctrl[:, mus] = u
        batch.step(nstep=nstep)
    for i in range(nsim):
        d = mujoco.MjData(m)
        for u in ctrl:
            d.ctrl[mus] = u[i]
            mujoco.mj_step(m, d, nstep)
        row = np.empty(mujoco.mj_stateSize(m, STATE))
        mujoco.mj_getState(m, d, row, STATE)
        np.testing.assert_array_equal(batch.state[i], row)
        assert np.ptp(d.qpos) > 0.0


@pytest.mark.parametrize("name", ["Worm-v2", "Arm-v2"])
def test_state_saved_mid_run_restores_bit_exactly_at_the_v2_defaults(name):
    robot = _robots()[name]()
    m, d, mus = robot.model, robot.data, robot.bank.actuator_ids
    rng = np.random.default_rng(8)
    u = rng.uniform(0.0, robot.p_kpa_max, (6, mus.size))
    robot.reset()
    for k in range(3):
        d.ctrl[mus] = u[k]
        mujoco.mj_step(m, d, 40)
    saved = np.empty(mujoco.mj_stateSize(m, STATE))
    mujoco.mj_getState(m, d, saved, STATE)
    for k in range(3, 6):
        d.ctrl[mus] = u[k]
        mujoco.mj_step(m, d, 40)
    other = mujoco.MjData(m)
    mujoco.mj_step(m, other, 7)  # some other state first
    mujoco.mj_setState(m, other, saved, STATE)
    for k in range(3, 6):
        other.ctrl[mus] = u[k]
        mujoco.mj_step(m, other, 40)
    for f in ("qpos", "qvel", "act"):
        np.testing.assert_array_equal(getattr(other, f), getattr(d, f))
    assert np.any(np.abs(d.act) > 1.0)  # chamber pressures in the state
