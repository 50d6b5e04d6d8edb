"""Inverse design: from targets (stroke, force, a force curve) and limits (size, pressure) to
ranked, verified designs.

- :mod:`.problem`: the targets and limits (JSON round trip).
- :mod:`.margins`: a design's margins on the targets by direct solves, with exact gradients.
- :mod:`.search`: coarse map, exact-gradient refinement (SLSQP), verification; Nelder-Mead for
  comparison.
- :mod:`.report`: the report, the winner's force table and a robot config (JSON).
"""

from .margins import Margins, margins
from .problem import DesignProblem, ForceTarget, Limits, StrokeTarget
from .search import Candidate, DesignSearch, design_search, nelder_mead, refine

__all__ = [
    "Candidate",
    "DesignProblem",
    "DesignSearch",
    "ForceTarget",
    "Limits",
    "Margins",
    "StrokeTarget",
    "design_search",
    "margins",
    "nelder_mead",
    "refine",
]
