"""Equilibrium shapes of one h-PAM: maximise f = pV - E_rubber - N_fiber E_fiber (eq. 3).

One entry point, :func:`solve`, with ``method=``:

- ``"newton"`` (default, :mod:`.newton`): the fiber's interior joints in Cartesian coordinates,
  with one constraint per link (|x_{k+1} - x_k| = L) (:mod:`.problem`). A null-space SQP with the
  exact Hessian: a Newton-KKT step where the Lagrangian Hessian is certified positive definite
  on the tangent space, flipped curvature elsewhere (so it climbs to a maximum and steps off
  saddles), and a line search on an l1 merit with a second-order correction. In these
  coordinates the azimuth aliases of the angle form cannot occur, the elevation bound (17) holds
  by construction, and no link direction is singular.
- ``"slsqp"`` (:mod:`.slsqp`): the paper's fmincon-SQP recipe with scipy: link angles
  (theta_i, phi_i) under bounds (16)-(17), end constraints (18)-(20), finite-difference
  gradients as fmincon uses by default (``options={"jac": "exact"}`` gives it exact gradients).
  The baseline.

The height constraint (20) is on when ``h_mm`` or ``eps`` is given, off for the maximum
contraction. The force F = -df*/dh is the multiplier of (20) by the envelope theorem.
Two extensions of the model, off by default (:mod:`.extended`): ``options={"fiber_compliance":
True}`` makes the fibers elastic (St Venant-Kirchhoff rods, E, d and count from the design; the
link rows of the KKT system regularised by D = L / (N_f E A); eps = 0 then has a finite force),
``options={"pipe_radius_mm": R}`` confines the muscle in a pipe (a wall bound on every joint's
radius, held by an active set; its multipliers are the wall force, ``wall_force_n``).
Whatever the method, the returned point is measured by the same first- and second-order checks
(:mod:`.kkt`); why a solve stopped is a :class:`Status` (:mod:`.status`); the tolerances, with
their reasons, are in :mod:`.options`.
"""

from .api import METHODS, build_result, solve, solve_or_raise, target_height
from .kkt import KKTPoint, kkt_point
from .options import DEFAULT_OPTIONS, SolverOptions
from .problem import ChainProblem, azimuth_violations, initial_shape
from .result import ConvergenceError, SolveResult
from .slsqp import joints_to_angles
from .status import STATUS_MESSAGES, Status

__all__ = [
    "DEFAULT_OPTIONS",
    "METHODS",
    "STATUS_MESSAGES",
    "ChainProblem",
    "ConvergenceError",
    "KKTPoint",
    "SolveResult",
    "SolverOptions",
    "Status",
    "azimuth_violations",
    "build_result",
    "initial_shape",
    "joints_to_angles",
    "kkt_point",
    "solve",
    "solve_or_raise",
    "target_height",
]
