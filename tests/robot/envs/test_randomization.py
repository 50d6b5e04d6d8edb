"""Domain randomisation (hpam_robot.envs.randomization): the drawn physics really changes between
episodes, reaches the model, and is reproducible from the seed."""

import gymnasium as gym
import numpy as np
import pytest

import hpam_robot  # noqa: F401
from hpam_robot.envs.arm_v0 import ArmEnv
from hpam_robot.envs.worm_v0 import WormEnv

RANGES = {"friction": (0.3, 0.9), "floor_friction": (0.4, 0.8), "pipe_radius_m": (0.029, 0.031),
          "valve_tau_s": (0.02, 0.08)}


def _episode_physics(env, seeds):
    out = []
    for s in seeds:
        obs, info = env.reset(seed=s)
        for _ in range(3):
            obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        out.append((dict(info["physics"]), obs.copy()))
    return out


def test_worm_physics_varies_between_episodes_and_reaches_the_model():
    env = WormEnv(n_segments=2, randomize=RANGES)
    values = []
    for seed in (1, None, None):
        _, info = env.reset(seed=seed)
        p = info["physics"]
        values.append(p)
        assert env.config.friction == p["friction"]
        assert env.config.floor_friction == p["floor_friction"]
        assert env.config.pipe_radius_m == p["pipe_radius_m"]
        assert env.valve_tau_s == p["valve_tau_s"]
        # the compiled model carries them: the valve's time constant and the pads' friction
        act = env.model.actuator_dynprm[:, 0]
        assert np.any(act == p["valve_tau_s"])
        assert np.any(env.model.geom_friction[:, 0] == p["friction"])
        for name, (lo, hi) in RANGES.items():
            assert lo <= p[name] <= hi
    for name in RANGES:  # every parameter differs between the episodes
        assert len({v[name] for v in values}) == 3
    assert env.rebuilds == 3
    env.close()


def test_worm_randomisation_is_reproducible_from_the_seed():
    a = _episode_physics(WormEnv(n_segments=2, randomize=RANGES), [7, None])
    b = _episode_physics(WormEnv(n_segments=2, randomize=RANGES), [7, None])
    for (pa, oa), (pb, ob) in zip(a, b, strict=True):
        assert pa == pb
        np.testing.assert_array_equal(oa, ob)
    assert a[0][0] != a[1][0]
    # a rebuilt robot simulates as one built with those values from the start
    p = a[0][0]
    direct = WormEnv(n_segments=2, friction=p["friction"], floor_friction=p["floor_friction"],
                     pipe_radius_m=p["pipe_radius_m"], valve_tau_s=p["valve_tau_s"])
    direct.reset(seed=7)
    ran = WormEnv(n_segments=2, randomize=RANGES)
    ran.reset(seed=7)
    # the same start (the draw comes first in ran's random stream, so its reset noise differs)
    for f in ("qpos", "qvel", "act"):
        getattr(direct.data, f)[:] = getattr(ran.data, f)
    rng = np.random.default_rng(0)
    for _ in range(4):
        act = rng.uniform(-1, 1, 2).astype(np.float32)
        o1 = direct.step(act)[0]
        o2 = ran.step(act)[0]
    np.testing.assert_array_equal(o1, o2)


def test_physics_option_sets_one_episode_then_nominal_returns():
    env = WormEnv(n_segments=2)
    _, info = env.reset(seed=0)
    assert "physics" not in info and env.rebuilds == 0  # no randomisation: nothing drawn
    _, info = env.reset(seed=0, options={"physics": {"friction": 0.25}})
    assert info["physics"]["friction"] == 0.25 and env.config.friction == 0.25
    _, info = env.reset(seed=0)
    assert info["physics"]["friction"] == 0.6 and env.config.friction == 0.6
    env.close()


def test_arm_payload_in_place_and_reproducible():
    env = ArmEnv(n_segments=1, randomize={"payload_kg": (0.0, 0.05)})
    tip = env._tip_plate
    m0 = float(env.model.body_mass[tip])
    masses, targets = [], []
    for seed in (3, None):
        _, info = env.reset(seed=seed)
        assert env.model.body_mass[tip] == pytest.approx(m0 + info["physics"]["payload_kg"])
        masses.append(info["physics"]["payload_kg"])
        targets.append(info["target_m"])
    assert masses[0] != masses[1] and env.rebuilds == 0  # the payload needs no new model
    env2 = ArmEnv(n_segments=1, randomize={"payload_kg": (0.0, 0.05)})
    _, info = env2.reset(seed=3)
    assert info["physics"]["payload_kg"] == masses[0]
    np.testing.assert_array_equal(info["target_m"], targets[0])
    # the muscles lift a heavier tip less: the payload is felt by the physics
    z = []
    for payload in (0.0, 0.05):
        env2.reset(seed=3, options={"physics": {"payload_kg": payload}})
        for _ in range(25):
            env2.step(np.zeros(3, dtype=np.float32))
        z.append(env2.data.site_xpos[env2._tip][2])
    assert z[1] < z[0] - 1e-6  # ~8 um lower at 0.05 kg: the muscles are stiff


@pytest.mark.parametrize("bad, match", [
    ({"mass": (0, 1)}, "unknown parameter 'mass'"),
    ({"friction": (0.9, 0.3)}, "lo <= hi"),
    ({"friction": (0.1, 5.0)}, "hi <= 3"),
    ({"friction": 0.5}, "pair"),
    ({"friction": (0.1, float("nan"))}, "finite"),
])
def test_bad_ranges_raise(bad, match):
    with pytest.raises(ValueError, match=match):
        WormEnv(n_segments=2, randomize=bad)


def test_bad_physics_option_raises():
    env = WormEnv(n_segments=2)
    with pytest.raises(ValueError, match="options\\['physics'\\]"):
        env.reset(options={"physics": {"valve_tau_s": -1.0}})
    with pytest.raises(ValueError, match="pipe_radius_m"):  # the worm config's own check
        env.reset(options={"physics": {"pipe_radius_m": 0.5}})


def test_native_vector_env_refuses_randomisation():
    with pytest.raises(ValueError, match="randomize"):
        gym.make_vec("hpam/Worm-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     n_segments=2, randomize={"friction": (0.3, 0.9)})
    # the sync vector env randomises each world, also at autoreset
    venv = gym.make_vec("hpam/Worm-v0", num_envs=2, vectorization_mode="sync", n_segments=2,
                        randomize={"friction": (0.3, 0.9)}, max_episode_steps=1)
    _, info = venv.reset(seed=0)
    f0 = info["physics"]["friction"].copy()
    assert f0[0] != f0[1]
    venv.step(np.zeros((2, 2), dtype=np.float32))
    _, _, _, _, info = venv.step(np.zeros((2, 2), dtype=np.float32))  # the autoreset step
    assert np.all(info["physics"]["friction"] != f0)
    venv.close()
