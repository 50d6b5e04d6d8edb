"""h-PAM energy model, equilibrium solver and force tables.

Units: mm, N, MPa inside the model; pressures at the API surface in kPa (``p_kpa``).

The names below are imported on first use (PEP 562), so ``import hpam_core`` (and with it the
``hpam`` command line's start, ``hpam --version``) does not load scipy and the solver.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_LAZY = {
    "PRESETS": "model.design", "MuscleDesign": "model.design", "OgdenMaterial": "model.design",
    "paper_design": "model.design", "preset": "model.design",
    "PARAMETERS": "derivatives.sensitivity", "sensitivities": "derivatives.sensitivity",
    "METHODS": "solver", "ConvergenceError": "solver", "SolveResult": "solver",
    "Status": "solver", "solve": "solver", "solve_or_raise": "solver",
    "SweepResult": "continuation.sweep", "max_contraction": "continuation.sweep",
    "sweep": "continuation.sweep", "sweep_pressures": "continuation.sweep",
    "ModelSpec": "model.spec", "Inextensible": "model.fiber", "LinearElastic": "model.fiber",
    "Superelastic": "model.fiber", "CycleResult": "continuation.cycle",
    "pressure_cycle": "continuation.cycle",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "METHODS",
    "PARAMETERS",
    "PRESETS",
    "ConvergenceError",
    "CycleResult",
    "Inextensible",
    "LinearElastic",
    "ModelSpec",
    "MuscleDesign",
    "OgdenMaterial",
    "SolveResult",
    "Status",
    "Superelastic",
    "SweepResult",
    "__version__",
    "max_contraction",
    "paper_design",
    "preset",
    "pressure_cycle",
    "sensitivities",
    "solve",
    "solve_or_raise",
    "sweep",
    "sweep_pressures",
]
