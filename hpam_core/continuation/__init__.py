"""Solves that follow a branch of equilibria: from rest to the maximum contraction
(:mod:`.branch`), over heights (:mod:`.sweep`) and up and down in pressure (:mod:`.cycle`)."""
