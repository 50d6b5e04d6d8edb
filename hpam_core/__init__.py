"""h-PAM energy model, equilibrium solver and force tables.

Units: mm, N, MPa inside the model; pressures at the API surface in kPa (``p_kpa``).
"""

from .design import PRESETS, MuscleDesign, OgdenMaterial, paper_design, preset
from .sensitivity import PARAMETERS, sensitivities
from .solver import METHODS, ConvergenceError, SolveResult, Status, solve, solve_or_raise
from .sweep import SweepResult, max_contraction, sweep, sweep_pressures

__version__ = "0.1.0"

__all__ = [
    "METHODS",
    "PARAMETERS",
    "PRESETS",
    "ConvergenceError",
    "MuscleDesign",
    "OgdenMaterial",
    "SolveResult",
    "Status",
    "SweepResult",
    "__version__",
    "max_contraction",
    "paper_design",
    "preset",
    "sensitivities",
    "solve",
    "solve_or_raise",
    "sweep",
    "sweep_pressures",
]
