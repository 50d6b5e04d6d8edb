"""``hpam/Arm-v1``: the reaching arm of ``hpam/Arm-v0`` with today's arm (soft when vented).

Everything (spaces, rewards, arguments) is as in :class:`hpam_robot.envs.arm_v0.ArmEnv`; only the
arm's default config differs: :class:`~hpam_robot.robots.arm.ArmConfig` as it is now, with no
axial preload and hinge springs from the vented muscles' own bending stiffness, where v0 keeps
:data:`~hpam_robot.robots.arm.ARM_V0_CHANGES` (a preload that holds the vented muscles taut, so
the vented v0 arm is rigid under small tip loads). With ``arm_config`` given, v0 and v1 are the
same env.

## Version History

- v1: the vented arm is soft (no preload; derived hinge stiffness).
- v0: initial version.
"""

from __future__ import annotations

from typing import ClassVar

from . import arm_v0


class ArmEnv(arm_v0.ArmEnv):
    __doc__ = arm_v0.ArmEnv.__doc__
    default_config_changes: ClassVar[dict] = {}


__all__ = ["ArmEnv"]
