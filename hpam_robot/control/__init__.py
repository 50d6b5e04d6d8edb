"""Controllers: the worm's travelling-wave gait (:mod:`.gait`), the arm's reach controller
(:mod:`.arm_control`)."""

from .gait import TravellingWave

__all__ = ["TravellingWave"]
