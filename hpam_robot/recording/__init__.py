"""Rerun recordings of robot runs (:mod:`.recorder`): :class:`SimRecorder` for any loop with a
muscle bank, :class:`RecordRerun` as a Gymnasium wrapper."""

from .recorder import RecordRerun, SimRecorder

__all__ = ["RecordRerun", "SimRecorder"]
