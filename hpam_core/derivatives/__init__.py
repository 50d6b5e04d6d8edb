"""Exact design sensitivities of an equilibrium (:mod:`.sensitivity`)."""
