"""The equilibrium solver (moved from hpam_core/solver.py; split into modules next)."""

from .newton import DEFAULT_OPTIONS, METHODS, solve, solve_or_raise

__all__ = ["DEFAULT_OPTIONS", "METHODS", "solve", "solve_or_raise"]
