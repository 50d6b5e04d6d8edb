"""MuJoCo robots of h-PAMs: the worm (:mod:`.worm`), the arm (:mod:`.arm`) and the one-muscle
test rig (:mod:`.rigs`); :mod:`._spec` holds the MjSpec options they share."""

from .arm import Arm, ArmConfig
from .worm import Worm, WormConfig

__all__ = ["Arm", "ArmConfig", "Worm", "WormConfig"]
