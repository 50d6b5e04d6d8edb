"""hpam/Arm-v0 keeps the v0 arm (rigid when vented); hpam/Arm-v1 has today's (soft when vented)."""

import warnings

import gymnasium
import pytest

import hpam_robot  # noqa: F401  (registers the envs)
from hpam_robot.robots.arm import ARM_V0_CHANGES, ArmConfig


@pytest.mark.parametrize("env_id,changes", [("hpam/Arm-v0", ARM_V0_CHANGES), ("hpam/Arm-v1", {})])
def test_each_version_builds_its_own_arm(env_id, changes):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # v0 is out of date
        env = gymnasium.make(env_id, n_segments=1)
    cfg = env.unwrapped.config
    want = ArmConfig().with_(**changes)
    assert cfg.axial_preload_n == want.axial_preload_n
    assert cfg.hinge_stiffness_nm_per_rad == want.hinge_stiffness_nm_per_rad
    # an explicit arm_config is taken as given by either version
    env2 = gymnasium.make(env_id, n_segments=1, arm_config=ArmConfig(axial_preload_n=3.0))
    assert env2.unwrapped.config.axial_preload_n == 3.0
    env.close()
    env2.close()
