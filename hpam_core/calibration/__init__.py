"""Calibration of a design to measured points (:mod:`.fit`)."""
