"""The result of one equilibrium solve, in the manner of scipy's OptimizeResult; the error a
solve that must succeed raises."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.design import MuscleDesign
from .status import Status


class ConvergenceError(RuntimeError):
    """Raised when a solve that must succeed (e.g. inside a sweep or a table build) does not."""

    def __init__(self, message: str, result: SolveResult | None = None):
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class SolveResult:
    """Equilibrium of one muscle at one height (or at maximum contraction).

    Units: mm, N, N mm, kPa. ``joints`` has shape (N, 3). ``force_n`` is F = -df*/dh from the
    Lagrange multiplier of the height constraint (0 at maximum contraction by definition);
    it is the model's force and may be negative beyond the maximum contraction.
    ``tangent_max_eig`` is the largest eigenvalue of the Hessian of the Lagrangian of f on the
    constraints' tangent space, relative to the largest magnitude: negative means a strict local
    maximum.
    """

    joints: np.ndarray
    h_mm: float
    eps: float
    p_kpa: float
    f: float
    volume_mm3: float
    e_rubber: float
    e_fiber: float
    force_n: float
    r_max_mm: float
    expansion: float
    success: bool
    status: Status
    message: str
    nit: int
    nfev: int
    constraint_residual: float  # max |link length - L| / L
    stationarity: float  # max |grad of Lagrangian| / max |grad f|
    tangent_max_eig: float | None  # None when not computed (options eig=False)
    second_order: bool  # second-order sufficient conditions for a strict maximum hold
    max_contraction: bool
    method: str
    multipliers: np.ndarray = field(repr=False)
    # the design solved for and the azimuth bounds (link, side) held as equalities at the
    # solution, in the order of multipliers[N - 1:] (what hpam_core.sensitivities needs)
    design: MuscleDesign | None = field(default=None, repr=False)
    active_bounds: tuple[tuple[int, int], ...] = ()
    # the round-off floor of ``stationarity`` measured where Newton stalled (0: not measured,
    # it converged to tol): a success with stationarity above ROUNDOFF_ACCEPT * tol stopped
    # there (hpam_core.solver.kkt.stationarity_floor)
    stationarity_floor: float = 0.0
    # the model (hpam_core.model.spec.ModelSpec: design, fiber law, pipe); solver.extended: with an
    # extensible fiber law, f includes -stretch_energy (N mm); fiber_stress_mpa is the largest
    # fiber stress T / A (MPa; for every law, from the link multipliers), fiber_overstressed
    # says it exceeds the law's strength_mpa; fiber_compliance is True for the linear law;
    # fiber_transformed (superelastic) the martensite fraction per link; in a pipe, wall_force_n is
    # the wall's total normal force on the muscle (N), wall_joints the joints held on the wall,
    # wall_multipliers their normal forces (N, summed around the ring), in multipliers' tail
    fiber_compliance: bool = False
    pipe_radius_mm: float | None = None
    stretch_energy: float = 0.0
    fiber_stress_mpa: float | None = None
    wall_force_n: float | None = None
    wall_joints: tuple[int, ...] = ()
    wall_multipliers: np.ndarray | None = field(default=None, repr=False)
    model: object | None = field(default=None, repr=False)
    fiber_law: str = "inextensible"
    fiber_overstressed: bool = False
    fiber_transformed: np.ndarray | None = field(default=None, repr=False)

    def __repr__(self) -> str:  # short, readable
        return (
            f"SolveResult(success={self.success}, status={int(self.status)}, method={self.method!r}, "
            f"eps={self.eps:.6f}, force_n={self.force_n:.6g}, r_max_mm={self.r_max_mm:.4f}, "
            f"nit={self.nit}, message={self.message!r})"
        )
