"""The native vector envs (mujoco.batch.Batch on threads) against a loop over single envs."""

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import hpam_robot  # noqa: F401  registers the envs
from hpam_robot.envs.vector import ArmV2VectorEnv, ArmVectorEnv, WormVectorEnv

KW = {"max_episode_steps": 5}  # episodes end (TimeLimit) and autoreset within the test


def _compare(vec, ref, n_steps, seed=3):
    o1, i1 = vec.reset(seed=seed)
    o2, i2 = ref.reset(seed=seed)
    np.testing.assert_array_equal(o1, o2)
    assert set(i1) == set(i2)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(n_steps):
        a = rng.uniform(-1, 1, vec.action_space.shape).astype(np.float32)
        r1, r2 = vec.step(a), ref.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        assert set(r1[4]) == set(r2[4])
        for key in r1[4]:
            np.testing.assert_array_equal(np.asarray(r1[4][key]), np.asarray(r2[4][key]),
                                          err_msg=key)
        ended += int(np.sum(r1[2] | r1[3]))
    return ended


@pytest.mark.parametrize("env_id", ["hpam/Worm-v0", "hpam/Arm-v0", "hpam/Arm-v2"])
@pytest.mark.parametrize("threads", [1, 2])
def test_native_vector_env_is_a_loop_over_single_envs(env_id, threads):
    """Observations, rewards, terminations, truncations and infos bit-identical to
    SyncVectorEnv of the single env, through episode ends and next-step autoresets."""
    kw = {**KW, "n_segments": 2}
    vec = gymnasium.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point",
                             num_threads=threads, **kw)
    assert isinstance(vec, (WormVectorEnv, ArmVectorEnv, ArmV2VectorEnv))
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    ref = SyncVectorEnv([lambda: gymnasium.make(env_id, **kw) for _ in range(3)])
    assert _compare(vec, ref, 13) == 6  # every env ended twice (steps 5 and 11)
    vec.close()
    ref.close()


@pytest.mark.parametrize("env_id", ["hpam/Worm-v0", "hpam/Arm-v2"])
def test_pipelined_physics_is_the_same_loop(env_id):
    """Worlds stepped in chunks on the worker thread while the env code of the previous chunk
    runs (pipeline 2 and 3 of 3 envs; one a chunk of its own): the same outputs bit for bit,
    through autoresets."""
    kw = {**KW, "n_segments": 2}
    ref = SyncVectorEnv([lambda: gymnasium.make(env_id, **kw) for _ in range(3)])
    for k in (2, 3):
        vec = gymnasium.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point",
                                 num_threads=2, pipeline=k, **kw)
        assert vec.pipeline == k
        assert _compare(vec, ref, 7) == 3
        assert vec._worker is not None  # the chunks ran on the worker
        vec.close()
        assert vec._worker is None
    ref.close()
    with pytest.raises(ValueError, match="pipeline"):
        WormVectorEnv(2, n_segments=2, pipeline=0)


def test_the_registered_time_limit_applies():
    """Without max_episode_steps, make_vec's native env truncates at the registered count (as
    gymnasium.make's TimeLimit does), not earlier, not never."""
    vec = gymnasium.make_vec("hpam/Arm-v0", num_envs=2, vectorization_mode="vector_entry_point",
                             n_segments=1, frame_skip=1)
    n = gymnasium.spec("hpam/Arm-v0").max_episode_steps
    assert vec.max_episode_steps == n
    vec.reset(seed=0)
    a = -np.ones(vec.action_space.shape, np.float32)
    truncs = [vec.step(a)[3].copy() for _ in range(n)]
    assert not np.any(truncs[:-1]) and np.all(truncs[-1])
    vec.close()


@pytest.mark.parametrize("env_id", ["hpam/Worm-v0", "hpam/Arm-v1"])
def test_native_vector_envs_reject_unknown_reset_options(env_id):
    vec = gymnasium.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                             n_segments=2)
    for options in ({"bogus": 1}, {"reset_mask": np.array([True, False]), "bogus": 1}):
        with pytest.raises(ValueError, match="unknown keys \\['bogus'\\]"):
            vec.reset(seed=0, options=options)
    vec.close()


def test_partial_reset_and_bad_arguments():
    vec = WormVectorEnv(2, n_segments=2)
    vec.reset(seed=1)
    vec.step(np.ones(vec.action_space.shape, np.float32))
    _, info = vec.reset(seed=[5, None], options={"reset_mask": np.array([True, False])})
    assert info["_time_s"].tolist() == [True, False]
    with pytest.raises(ValueError, match="num_envs"):
        WormVectorEnv(0)
    with pytest.raises(ValueError, match="num_threads"):
        WormVectorEnv(2, num_threads=0)
    with pytest.raises(ValueError, match="render_mode"):
        WormVectorEnv(2, render_mode="human")
    with pytest.raises(ValueError, match="actions"):
        vec.step(np.zeros((3, 2), np.float32))
