"""The SB3 adapter's autoreset translation, checked without stable-baselines3 (or torch): a
NEXT_STEP vector env seen through the adapter gives, step for step and bit for bit, what
Gymnasium's own SAME_STEP autoreset gives (SB3's convention: reset in the step that ends an
episode, the last observation in ``terminal_observation``)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import hpam_robot  # noqa: F401
from hpam_robot.learning.sb3_vec import GymToSB3VecEnv, split_infos


def _cartpole(mode, n=3, steps=7):
    fns = [lambda: gym.make("CartPole-v1", max_episode_steps=steps)] * n
    return SyncVectorEnv(fns, autoreset_mode=mode)


def _run_reference(venv, actions, seed):
    """SAME_STEP Gymnasium env: (obs, rewards, dones, terminal obs per done env, truncated)."""
    out = []
    obs, _ = venv.reset(seed=seed)
    out.append(obs.copy())
    for a in actions:
        obs, r, term, trunc, info = venv.step(a)
        done = term | trunc
        final = {int(i): info["final_obs"][i].copy() for i in np.flatnonzero(done)}
        out.append((obs.copy(), r.copy(), done.copy(), final, trunc & ~term))
    return out


def _run_adapter(adapter, actions, seed):
    out = []
    adapter.seed(seed)
    out.append(adapter.reset().copy())
    for a in actions:
        obs, r, done, infos = adapter.step(a)
        final = {i: infos[i]["terminal_observation"] for i in np.flatnonzero(done)}
        for i in range(adapter.num_envs):
            assert ("terminal_observation" in infos[i]) == bool(done[i])
        trunc = np.array([infos[i]["TimeLimit.truncated"] for i in range(adapter.num_envs)])
        out.append((obs.copy(), r.copy(), done.copy(), final, trunc))
    return out


def _assert_same(ref, got):
    np.testing.assert_array_equal(ref[0], got[0])
    for (o1, r1, d1, f1, t1), (o2, r2, d2, f2, t2) in zip(ref[1:], got[1:], strict=True):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        np.testing.assert_array_equal(t1, t2)
        assert f1.keys() == f2.keys()
        for i in f1:
            np.testing.assert_array_equal(f1[i], f2[i])


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_adapter_matches_same_step_autoreset(mode):
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 2, size=(40, 3))
    ref = _run_reference(_cartpole(AutoresetMode.SAME_STEP), actions, seed=5)
    adapter = GymToSB3VecEnv(_cartpole(mode))
    got = _run_adapter(adapter, actions, seed=5)
    _assert_same(ref, got)
    dones = sum(int(step[2].sum()) for step in ref[1:])
    assert dones >= 10  # episodes ended by termination and by the 7-step limit
    assert len(adapter.episodes) == dones
    assert adapter.env_steps == 3 * 40
    # the episode returns are the sums of the rewards of each episode (CartPole: 1 per step)
    assert all(ep["r"] == ep["l"] for ep in adapter.episodes)
    adapter.close()


def test_adapter_on_the_native_worm_vector_env():
    """The native (mujoco.batch) vector env through the adapter = Gymnasium's SAME_STEP loop of
    single envs, with the time limit ending episodes in the middle of the run."""
    kw = {"n_segments": 2, "max_episode_steps": 3}
    native = gym.make_vec("hpam/Worm-v0", num_envs=2, vectorization_mode="vector_entry_point",
                          num_threads=1, **kw)
    ref_env = SyncVectorEnv([lambda: gym.make("hpam/Worm-v0", **kw)] * 2,
                            autoreset_mode=AutoresetMode.SAME_STEP)
    actions = np.random.default_rng(1).uniform(-1, 1, size=(7, 2, 2)).astype(np.float32)
    ref = _run_reference(ref_env, actions, seed=3)
    adapter = GymToSB3VecEnv(native)
    got = _run_adapter(adapter, actions, seed=3)
    _assert_same(ref, got)
    assert len(adapter.episodes) == 4  # two episodes of 3 steps in each world
    assert [ep["l"] for ep in adapter.episodes] == [3, 3, 3, 3]
    assert adapter.reset_infos[0]["time_s"] == 0.0
    adapter.close()
    ref_env.close()


def test_split_infos_keeps_masks():
    info = {"a": np.array([1, 2]), "_a": np.array([True, False]),
            "d": {"x": np.array([3, 4]), "_x": np.array([False, True])},
            "_d": np.array([True, True])}
    assert split_infos(info, 2) == [{"a": 1, "d": {}}, {"d": {"x": 4}}]


def test_options_differing_between_sub_envs_are_refused():
    adapter = GymToSB3VecEnv(_cartpole(AutoresetMode.NEXT_STEP, n=2))
    with pytest.raises(ValueError, match="options"):
        adapter.set_options([{"a": 1}, {"a": 2}])
    adapter.close()


def test_training_runs_native_unless_randomised():
    """The native batch env refuses per-episode physics: randomised training runs on sync."""
    from hpam_robot.envs.vector import MuscleVectorEnv
    from hpam_robot.learning.sb3_vec import make_training_vec

    venv, mode = make_training_vec("hpam/Arm-v1", 2, num_threads=1, n_segments=1)
    assert mode == "vector_entry_point" and isinstance(venv.unwrapped, MuscleVectorEnv)
    venv.close()
    venv, mode = make_training_vec("hpam/Arm-v1", 2, randomize={"valve_tau_s": (0.02, 0.08)},
                                   n_segments=1)
    assert mode == "sync" and not isinstance(venv.unwrapped, MuscleVectorEnv)
    venv.reset(seed=0)
    taus = {float(e.unwrapped.physics["valve_tau_s"]) for e in venv.envs}
    assert len(taus) == 2 and all(0.02 <= t <= 0.08 for t in taus)
    venv.close()


def test_ramp_attr_schedules_the_sub_envs_attribute():
    """The curriculum hook of sb3_train.train: a linear ramp written to every sub-env (through
    the adapter, under an observation wrapper), and Worm-v2's reward follows the weight."""
    from hpam_robot.learning.clock import VectorClockObservation
    from hpam_robot.learning.sb3_train import ramp_attr

    native = gym.make_vec("hpam/Worm-v2", num_envs=2, vectorization_mode="vector_entry_point",
                          num_threads=1, n_segments=2)
    adapter = GymToSB3VecEnv(VectorClockObservation(native, (1.0,)))
    ramp = ramp_attr("air_cost_weight", 5.0, over_steps=100)
    weights = lambda: [e.air_cost_weight for e in native.unwrapped.envs]
    ramp(0, adapter)
    assert weights() == [0.0, 0.0]
    ramp(25, adapter)
    assert weights() == [1.25, 1.25]
    ramp(250, adapter)
    assert weights() == [5.0, 5.0] and ramp.value == 5.0
    adapter.seed(0)
    adapter.reset()
    for w in (0.0, 5.0):
        adapter.set_attr("air_cost_weight", w)
        _, r, _, infos = adapter.step(np.ones((2, 2), dtype=np.float32))  # fill: air drawn
        for i in range(2):
            assert infos[i]["air_nl"] > 0.0
            np.testing.assert_allclose(r[i], infos[i]["reward_forward"]
                                       - w * infos[i]["air_nl"], rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="over_steps"):
        ramp_attr("air_cost_weight", 5.0, over_steps=0)
    adapter.close()
