"""Runs and their measures: worm locomotion (:mod:`.locomotion`), random-pressure stress runs
(:mod:`.stress`), the arm's steady workspace (:mod:`.arm_workspace`)."""
