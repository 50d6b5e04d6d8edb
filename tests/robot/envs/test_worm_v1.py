"""hpam/Worm-v1: Worm-v0 with the defaults chosen on the run time against error frontier
(benchmarks/bench_frontier_worm.py); v0 stays as it was."""

import gymnasium as gym
import numpy as np
import pytest

import hpam_robot  # noqa: F401 (registers the envs)
from hpam_robot.actuation.pneumatics import GasConfig
from hpam_robot.envs import ENV_KWARGS
from hpam_robot.robots.worm import DEFAULT_TIMESTEP_S, WormConfig


def test_v1_is_v0_with_the_frontier_defaults():
    assert gym.spec("hpam/Worm-v1").kwargs == ENV_KWARGS["hpam/Worm-v1"] == {"n_pads": 2}
    v0 = gym.make("hpam/Worm-v0", n_segments=2).unwrapped
    v1 = gym.make("hpam/Worm-v1", n_segments=2).unwrapped
    assert (v0.config.timestep_s, v0.config.n_pads) == (DEFAULT_TIMESTEP_S, 4) == (1e-4, 4)
    assert (v1.config.timestep_s, v1.config.n_pads) == (1e-4, 2)
    assert v0.config.with_(n_pads=2) == v1.config  # nothing else differs
    assert v1.dt == v0.dt == 0.02
    assert v1.robot.model.nu == 2 * (1 + 2)  # per muscle: the muscle and its 2 pads
    v0.close()
    v1.close()


def test_v1_defaults_are_accepted_by_the_guard_for_every_valve_v0_accepts():
    for kw in ({}, {"gas": GasConfig()}, {"valve_tau_s": 0.005}):
        env = gym.make("hpam/Worm-v1", n_segments=2, **kw)  # stability="raise"
        a = env.unwrapped.robot.stability
        assert a.ok and a.timestep_s <= a.dt_max_s
        env.close()
    with pytest.raises(ValueError, match="largest safe timestep"):  # the ideal valve, as v0
        gym.make("hpam/Worm-v1", n_segments=2, valve_tau_s=0.0)


def test_v1_arguments_override_the_registered_defaults():
    env = gym.make("hpam/Worm-v1", n_segments=2, n_pads=4)
    assert env.unwrapped.config == WormConfig(n_muscles=2, pipe_ahead_m=2.0)
    env.close()


def test_v1_is_deterministic_under_a_seed():
    env = gym.make("hpam/Worm-v1", n_segments=3)
    rng = np.random.default_rng(3)
    acts = [rng.uniform(-1, 1, 3).astype(np.float32) for _ in range(10)]
    outs = []
    for _ in range(2):
        obs, _ = env.reset(seed=5)
        outs.append([obs] + [env.step(a)[0] for a in acts])
    np.testing.assert_array_equal(np.array(outs[0]), np.array(outs[1]))
    env.close()
