"""MuscleEnv, the base of both envs: an env step is its robot's step plus the documented reward,
the muscle may be any force lookup, and the envs read the model only through their robot."""

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from gymnasium.utils import seeding

from hpam_robot.envs.arm_v0 import ArmEnv
from hpam_robot.envs.base import MuscleEnv
from hpam_robot.envs.worm_v0 import WormEnv
from hpam_robot.robots.arm import Arm
from hpam_robot.robots.worm import Worm

ENVS = Path(__file__).resolve().parents[3] / "hpam_robot" / "envs"


class ToyLookup:
    """A made-up muscle with its own geometry (r = 20 mm, h_max = 40 mm), F bilinear in (eps, p)."""

    p_kpa_max, r_mm, h_max_mm = 40.0, 20.0, 40.0

    def lookup(self, eps, p_kpa):
        e, p = np.broadcast_arrays(np.asarray(eps, float), np.asarray(p_kpa, float))
        F = np.where(e < 0.3, 2.0 * p * (0.3 - e), 0.0)
        return F, -2.0 * p * (e < 0.3), self.r_mm + 0.05 * p


def _actions(n_steps, n, seed=0):
    return np.random.default_rng(seed).uniform(-1.2, 1.2, (n_steps, n))


def test_a_worm_env_step_is_the_worm_step_plus_the_documented_reward():
    env = WormEnv(n_segments=3, frame_skip=50)
    worm = Worm(env.config, curves=env.bank.curves, valve_tau_s=env.valve_tau_s)
    env.reset(seed=4)
    worm.reset(env.reset_noise_m, rng=seeding.np_random(4)[0])
    mujoco.mj_kinematics(worm.model, worm.data)
    x_c = worm.centroid_x()
    for a in _actions(20, 3):
        obs, reward, term, _, info = env.step(a)
        cmd = 0.5 * env.p_kpa_max * (np.clip(a, -1, 1) + 1)
        worm.set_pressures(cmd)
        worm.step(env.frame_skip)
        np.testing.assert_array_equal(env.data.qpos, worm.data.qpos)
        np.testing.assert_array_equal(env.data.qvel, worm.data.qvel)
        np.testing.assert_array_equal(obs[6:9], worm.bank.pressure_kpa)
        mujoco.mj_kinematics(worm.model, worm.data)
        dx, x_c = worm.centroid_x() - x_c, worm.centroid_x()
        expected = 1000.0 * dx - 0.5 * env.dt * np.sum((cmd / env.p_kpa_max) ** 2)
        assert reward == pytest.approx(expected, rel=1e-9, abs=1e-12)
        assert info["time_s"] == worm.time_s and not term


def test_an_arm_env_step_is_the_arm_step_plus_the_documented_reward():
    env = ArmEnv(n_segments=2, frame_skip=50, pressure_cost_weight=0.3)
    arm = Arm(env.config, curves=env.bank.curves, valve_tau_s=env.valve_tau_s)
    target = np.array([0.004, -0.002, -0.1])
    env.reset(seed=2, options={"target_m": target})
    arm.reset(env.reset_noise, rng=seeding.np_random(2)[0])
    for a in _actions(20, 6):
        obs, reward, term, _, info = env.step(a)
        cmd = 0.5 * env.p_kpa_max * (np.clip(a, -1, 1) + 1)
        arm.set_pressures(cmd)
        arm.step(env.frame_skip)
        mujoco.mj_forward(arm.model, arm.data)
        np.testing.assert_array_equal(env.data.qpos, arm.data.qpos)
        np.testing.assert_array_equal(obs[-9:-6], arm.tip_pos())
        d = np.linalg.norm(arm.tip_pos() - target)
        expected = (-100.0 * d + (1.0 if d < 0.003 else 0.0)
                    - 0.3 * env.dt * np.sum((cmd / env.p_kpa_max) ** 2))
        assert reward == pytest.approx(expected, rel=1e-12, abs=1e-15)
        assert info["distance_m"] == pytest.approx(d, rel=1e-15) and not term


@pytest.mark.parametrize("cls, kw", [(WormEnv, {"n_segments": 2}), (ArmEnv, {"n_segments": 1})])
def test_any_force_lookup_as_the_muscle(cls, kw):
    env = cls(design=ToyLookup(), frame_skip=50, **kw)
    assert env.config.h_max_m == pytest.approx(0.040) and env.p_kpa_max == 40.0
    obs, _ = env.reset(seed=0)
    for a in _actions(5, env.action_space.shape[0]):
        obs, _, term, _, _ = env.step(a)
        assert env.observation_space.contains(obs) and not term
    assert np.all(env.bank.force_n > 0.0)
    with pytest.raises(ValueError, match="table_resolution"):
        cls(design=ToyLookup(), table_resolution={"n_p": 8}, **kw)


def test_both_envs_are_muscle_envs():
    assert issubclass(WormEnv, MuscleEnv) and issubclass(ArmEnv, MuscleEnv)
    assert WormEnv.robot_class is Worm and ArmEnv.robot_class is Arm


def test_the_envs_read_the_model_only_through_their_robot():
    """No env looks up a body, joint, site, ... by name: the robots hold the ids."""
    lookup = re.compile(r"\.(body|joint|site|geom|tendon|actuator)\(")
    offenders = [f"{p.name}:{i}" for p in ENVS.glob("*.py")
                 for i, line in enumerate(p.read_text().splitlines(), 1) if lookup.search(line)]
    assert offenders == []


def test_recording_an_env_whose_muscle_has_no_design_says_why(tmp_path):
    """The recording draws the muscle shapes of a MuscleDesign: a lookup's env gets a clear
    ValueError at reset, and no file."""
    from hpam_robot.recording import RecordRerun

    env = RecordRerun(WormEnv(design=ToyLookup(), n_segments=2), tmp_path / "toy.rrd")
    with pytest.raises(ValueError, match="MuscleDesign"):
        env.reset(seed=0)
    assert not (tmp_path / "toy.rrd").exists()
