"""Exact design sensitivities of an equilibrium by the implicit function theorem on its KKT system.

At a solution of max f(y; theta) subject to c(y; theta) = 0 (the solver minimises g = -f), with
y the (N, 3) joints flattened, x the free coordinates among them and b(theta) the fixed ones (the
end joints A = (r, 0, 0) and B = (r cos a, r sin a, h), the y = 0 plane when alpha = 0), the
Lagrangian l = g + lam . c is stationary in x and c = 0. Differentiating both along a parameter
theta, with the active set of the solution (the link lengths, the azimuth bounds (16) the solver
holds as equalities; the planar alpha = 0 case has no y variables):

    [W  J^T] [dx  ]     [ (M db + d_theta grad_y l)_free ]
    [J   0 ] [dlam] = - [  J_y db + d_theta c            ]

W = M restricted to the free coordinates, M the Hessian of l over all 3N coordinates, J (J_y)
the constraint Jacobian on the free (all) coordinates, db the motion of the fixed coordinates and
d_theta the partial at fixed joints: exact, from :func:`hpam_core.model.energy.gradient_tangent` (p,
the Ogden moduli, t and E I enter linearly; r, h_max, alpha move the end joints, the link length
L of the constraints, the rubber's reference radii and slant lengths and the bending clamp angle)
and, for the constraints, dc_k/dL = -(|d_k|^2 + L^2) / (2 L^2) and the turn of the azimuth
bound direction with alpha. Nothing is differenced. The system is the solver's banded KKT
matrix (:mod:`hpam_core.solver.banded`, one banded LU for all eight right-hand sides, O(N));
``linalg="dense"`` solves it densely (the reference).

Elastic fibers (solver option ``fiber_compliance``, :mod:`hpam_core.solver.extended`): the link
rows are c_k - D lam_k = 0 with D = L / (N_f E A), A = pi d^2 / 4, so the KKT matrix gains -D on
the link rows' diagonal and their right-hand side -(dD/dtheta) lam_k, with
dD/D = dL/L - dE/E - 2 dd/d (E and d also enter the bending as before). That matrix is solved
densely (O(N^3), as the compliant solver itself). The relaxed height (eps = 0), where the
compliant force is finite, is an ordinary point. A confined result (``pipe_radius_mm``) is
refused.

Outputs:
- free height (maximum contraction): d eps / d theta with eps = 1 - z_N / h_max;
- fixed height: d F / d theta with F = dl/dz_N (the envelope theorem's multiplier of eq. 20),
  total over the shape's response.

Conventions: a fixed-height result is held at its contraction eps when h_max moves (the height
h = h_max (1 - eps) moves with it), ``hold="h_mm"`` holds the height instead; r and alpha leave
h unchanged either way. ``alpha_deg`` is per degree; at alpha = 0 (on its bound) the derivative
is the one-sided one for alpha -> 0+, which vanishes (every energy constant is even in alpha and
the y coordinates decouple at first order). At t = 0 the ``t_mm`` derivative is one-sided
(t -> 0+); with ``fiber_bending`` off the fiber fields have derivative 0.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from ..infra.blas import single_thread_blas
from ..model.design import MuscleDesign
from ..model.energy import constants_tangent, gradient_tangents, objective
from ..model.spec import MODEL_OPTIONS, ModelSpec
from ..solver import SolveResult, Status, solve
from ..solver.banded import BandedLinalg
from ..solver.extended import link_compliance
from ..solver.kkt import first_order
from ..solver.problem import ChainProblem

#: Keys of :func:`sensitivities`, in order, with the unit each derivative is per.
PARAMETERS: dict[str, str] = {
    "r_mm": "mm",
    "h_max_mm": "mm",
    "alpha_deg": "deg",
    "t_mm": "mm",
    "fiber_diameter_mm": "mm",
    "fiber_modulus_mpa": "MPa",
    "p_kpa": "kPa",
    "ogden_scale": "1 (factor on the Ogden moduli mu_n, at 1)",
}

HOLDS = ("eps", "h_mm")

# A link whose azimuth bound value is within this fraction of L counts as held on it, when the
# active set is rebuilt from the joints (the solver holds active bounds to its 1e-9 ctol).
_ACTIVE_TOL = 1e-7


@dataclass(frozen=True)
class Tangents:
    """The full first-order response of one equilibrium to each parameter of :data:`PARAMETERS`.

    joints: dP/dtheta, shape (8, N, 3), mm per unit; multipliers: dlam/dtheta, shape (8, m)
    (m = N - 1 link constraints, then the held azimuth bounds); output: d eps (free height,
    per unit) or d force_n (fixed height, N per unit), shape (8,). ``names`` orders the rows.
    """

    names: tuple[str, ...]
    joints: np.ndarray
    multipliers: np.ndarray
    output: np.ndarray
    output_name: str  # "eps" or "force_n"
    active: tuple[tuple[int, int], ...]  # (link, side) of each held azimuth bound


def _beta(design: MuscleDesign) -> float:
    return design.alpha_rad + math.pi


def _bound_dirs(design: MuscleDesign) -> np.ndarray:
    """Bound directions on (dx, dy): side 0 is theta >= 0 (dy >= 0), side 1 theta <= alpha + pi."""
    b = _beta(design)
    return np.array([[0.0, 1.0], [math.sin(b), -math.cos(b)]])


def _active_bounds(design: MuscleDesign, P: np.ndarray, n_active: int):
    """The ``n_active`` azimuth bounds (link, side) the solution sits on (smallest |value|)."""
    if n_active == 0 or design.alpha_deg == 0.0:
        return []
    D = np.diff(P, axis=0)[:, :2]
    vals = np.abs(D @ _bound_dirs(design).T) / design.link_mm  # (links, 2)
    flat = np.argsort(vals, axis=None)[:n_active]
    act = [(int(i // 2), int(i % 2)) for i in flat]
    worst = max(vals[k, s] for k, s in act)
    if worst > _ACTIVE_TOL:
        raise ValueError(
            f"sensitivities: the result holds {n_active} azimuth bounds but only "
            f"{sum(vals.ravel() <= _ACTIVE_TOL)} links sit on one (tolerance {_ACTIVE_TOL} L)"
        )
    return sorted(act)


def _lagrangian_hessian(design: MuscleDesign, H: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Full (3N, 3N) Hessian of g + lam . c from the Hessian H of g, consumed (the held bounds
    are linear; link k adds lam_k / L [[I, -I], [-I, I]] on joints k, k + 1)."""
    N = design.n_joints
    s = np.repeat(lam[: N - 1] / design.link_mm, 3)
    i = np.arange(3 * (N - 1))
    H[i, i] += s
    H[i + 3, i + 3] += s
    H[i, i + 3] -= s
    H[i + 3, i] -= s
    return H


class _DenseKKT:
    """The KKT pieces as dense matrices (the reference; O(N^2) memory, O(N^3) factorisation).
    ``compliance`` D (mm/N, > 0: elastic fibers) puts -D on the link rows' diagonal."""

    def __init__(self, prob: ChainProblem, P: np.ndarray, p_mpa: float, compliance: float = 0.0):
        _, gf, Hf = objective(P, prob.d, p_mpa, 2)
        self.G = -gf.ravel()
        fo = first_order(prob, P, self.G)
        if fo is None:
            raise ValueError("sensitivities: the constraint Jacobian is singular at this result")
        self.lam = fo.lam
        self.M = _lagrangian_hessian(prob.d, -Hf, self.lam)
        cols = prob.cols
        n, m = cols.size, fo.J.shape[0]
        K = np.zeros((n + m, n + m))
        K[:n, :n] = self.M[np.ix_(cols, cols)]
        K[:n, n:] = fo.J.T
        K[n:, :n] = fo.J
        nl = prob.N - 1
        K[n : n + nl, n : n + nl] -= compliance * np.eye(nl)
        lu = sla.lu_factor(K, check_finite=True)
        _check_pivots(np.diag(lu[0]))
        self._lu, self._n = lu, n

    def hess_dot(self, X: np.ndarray) -> np.ndarray:
        """M X for rows X (k, 3N): M the Lagrangian Hessian over all coordinates."""
        return X @ self.M  # M is symmetric

    def solve(self, top: np.ndarray, bottom: np.ndarray):
        sol = sla.lu_solve(self._lu, np.concatenate([top, bottom], axis=1).T).T
        return sol[:, : self._n], sol[:, self._n :]


class _BandedKKT:
    """The KKT pieces in the solver's banded form (:mod:`hpam_core.solver.banded`): the
    Lagrangian Hessian as its lower band, the KKT matrix interleaved and factored by banded LU.
    O(N) memory and work."""

    def __init__(self, prob: ChainProblem, P: np.ndarray, p_mpa: float):
        _, gf, Hb = objective(P, prob.d, p_mpa, 2, banded=True)
        self.G = -gf.ravel()
        fo = BandedLinalg().first_order(prob, P, self.G)
        if fo is None:
            raise ValueError("sensitivities: the constraint Jacobian is singular at this result")
        self.lam = fo.lam
        self.band = prob.lagrangian_band(-Hb, self.lam)  # (HESS_KD + 1, 3N), lower
        self._pat = pat = prob.pattern()
        fac = pat.factor_newton(fo.J.vals, pat.free_band(self.band))
        if fac is None:
            raise ValueError("sensitivities: the KKT matrix is singular at this result")
        lu = fac[0]  # gbtrf storage with kl = ku = b: (3b + 1, n + m), U's diagonal in row 2b
        _check_pivots(lu[2 * ((lu.shape[0] - 1) // 3)])
        self._fac = fac

    def hess_dot(self, X: np.ndarray) -> np.ndarray:
        ab = self.band
        Y = X * ab[0]
        n3 = ab.shape[1]
        for d in range(1, ab.shape[0]):
            Y[:, d:] += ab[d, : n3 - d] * X[:, : n3 - d]
            Y[:, : n3 - d] += ab[d, : n3 - d] * X[:, d:]
        return Y

    def solve(self, top: np.ndarray, bottom: np.ndarray):
        out = [self._pat.solve(self._fac, t, b) for t, b in zip(top, bottom)]
        return np.array([o[0] for o in out]), np.array([o[1] for o in out])


def _check_pivots(u_diag: np.ndarray) -> None:
    """Refuse a numerically singular KKT matrix (no regular tangent system)."""
    u = np.abs(u_diag)
    if not np.all(np.isfinite(u)) or np.min(u) <= 1e-13 * np.max(u):
        raise ValueError("sensitivities: the KKT matrix is singular at this result")


def _jacobian_products(design: MuscleDesign, P: np.ndarray, active):
    """Products with the constraint Jacobian over all coordinates, O(N): J_y X^T for rows X
    (k, 3N) -> (k, m), and J_y^T Y for rows Y (k, m) -> (k, 3N)."""
    N = design.n_joints
    DL = np.diff(P, axis=0) / design.link_mm
    dirs = _bound_dirs(design)
    links = np.array([a[0] for a in active], dtype=int)
    bdirs = dirs[[a[1] for a in active]] if active else np.zeros((0, 2))

    def jdot(X):
        dX = np.diff(X.reshape(-1, N, 3), axis=1)
        out = [np.einsum("kij,ij->ki", dX, DL)]
        if active:
            out.append(np.einsum("kij,ij->ki", dX[:, links, :2], bdirs))
        return np.concatenate(out, axis=1)

    def jtdot(Y):
        k = Y.shape[0]
        out = np.zeros((k, N, 3))
        g = Y[:, : N - 1, None] * DL
        out[:, :-1] -= g
        out[:, 1:] += g
        if active:
            gb = Y[:, N - 1 :, None] * bdirs
            np.add.at(out, (slice(None), links, slice(0, 2)), -gb)
            np.add.at(out, (slice(None), links + 1, slice(0, 2)), gb)
        return out.reshape(k, 3 * N)

    return jdot, jtdot


LINALGS = ("banded", "dense")


def tangents(
    result: SolveResult,
    design: MuscleDesign | None = None,
    *,
    hold: str = "eps",
    linalg: str = "banded",
) -> Tangents:
    """First-order response of the equilibrium ``result`` of ``design`` (default
    ``result.design``) to every parameter. ``linalg``: "banded" (default, O(N)) or "dense".

    See the module docstring for the system solved and :func:`sensitivities` for the
    conventions. Raises ValueError if the result is not a converged maximum or the KKT matrix is
    singular there, or if the result does not belong to the design.
    """
    if linalg not in LINALGS:
        raise ValueError(f"linalg must be one of {LINALGS}, got {linalg!r}")
    with single_thread_blas():
        return _tangents(result, design, hold, linalg)


def _tangents(result, design: MuscleDesign | None, hold: str, linalg: str) -> Tangents:
    own = getattr(result, "design", None)
    if design is None:
        if own is None:
            raise ValueError("sensitivities: the result carries no design; pass design=")
        design = own
    if not isinstance(design, MuscleDesign):
        raise ValueError(
            f"design must be a MuscleDesign, got {type(design).__name__}"
        )
    if own is not None and design != own:
        raise ValueError("sensitivities: design differs from result.design (the one solved)")
    if hold not in HOLDS:
        raise ValueError(f"hold must be one of {HOLDS}, got {hold!r}")
    if getattr(result, "pipe_radius_mm", None):
        raise ValueError("sensitivities cover the unconfined model only: the result was solved "
                         "in a pipe (pipe_radius_mm)")
    if getattr(result, "fiber_law", "inextensible") == "superelastic":
        raise ValueError("sensitivities cover the inextensible and linear fiber laws: the "
                         "result was solved with a superelastic fiber (its compliance depends "
                         "on the stress and on the history)")
    compliance = link_compliance(design) if getattr(result, "fiber_compliance", False) else 0.0
    if not result.success:
        raise ValueError(
            f"sensitivities need a converged result (success), got status {result.status}: "
            f"{result.message}"
        )
    P = np.asarray(result.joints, dtype=float)
    N = design.n_joints
    if P.shape != (N, 3):
        raise ValueError(f"result.joints has shape {P.shape}, the design has N = {N} joints")
    if result.status == Status.NO_CONTRACTION:
        # eps_max is below the solver's resolution and reported as 0, the relaxed shape: the
        # reported answer stays 0 under small changes (the relaxed state is singular: no KKT)
        k = len(PARAMETERS)
        return Tangents(
            names=tuple(PARAMETERS), joints=np.zeros((k, N, 3)),
            multipliers=np.zeros((k, len(result.multipliers))), output=np.zeros(k),
            output_name="eps", active=(),
        )
    L = design.link_mm
    a = design.alpha_rad
    r = design.r_mm
    ends = np.array([[r, 0.0, 0.0], [r * math.cos(a), r * math.sin(a), P[-1, 2]]])
    if np.max(np.abs(P[[0, -1]] - ends)) > 1e-9 * max(r, design.h_max_mm):
        raise ValueError("result.joints do not end on this design's lids: wrong design?")
    free_h = bool(result.max_contraction)
    p_mpa = result.p_kpa / 1000.0
    n_active = len(result.multipliers) - (N - 1)
    active = list(getattr(result, "active_bounds", ()))
    if len(active) != n_active:  # a result from elsewhere: find the bounds it sits on
        active = _active_bounds(design, P, n_active)

    # the solver's own problem and first-order pieces: free columns, constraints with the held
    # bounds, least-squares multipliers (grad g + J^T lam = 0)
    prob = ChainProblem(design, result.p_kpa, None if free_h else float(P[-1, 2]))
    prob.active[:] = active
    if compliance > 0.0:  # the -D block is not in the banded pattern: dense, as its solver
        kkt = _DenseKKT(prob, P, p_mpa, compliance)
    else:
        kkt = (_BandedKKT if linalg == "banded" else _DenseKKT)(prob, P, p_mpa)
    lam = kkt.lam
    cols = prob.cols
    m = lam.size
    jdot, jtdot = _jacobian_products(design, P, active)

    names = tuple(PARAMETERS)
    n3 = 3 * N
    D = np.diff(P, axis=0)
    dd = np.einsum("ij,ij->i", D, D)
    beta = _beta(design)
    zN = n3 - 1
    db = np.zeros((len(names), n3))
    dgrad = np.zeros((len(names), n3))  # d_theta grad_y l at fixed joints
    dc = np.zeros((len(names), m))
    link_force = jtdot(np.concatenate([lam[: N - 1], np.zeros(m - N + 1)])[None])[0]
    dks = [None if name == "p_kpa" else constants_tangent(design, name) for name in names]
    dps = np.array([1e-3 if name == "p_kpa" else 0.0 for name in names])  # per kPa, in MPa
    dgrad -= gradient_tangents(P, design, p_mpa, dps, dks).reshape(len(names), n3)
    for i, name in enumerate(names):
        dk = dks[i]
        if dk is None:
            continue
        if dk.link != 0.0:
            dgrad[i] -= (dk.link / L) * link_force  # grad c_k = +-d_k / L
            dc[i, : N - 1] = -dk.link * (dd + L * L) / (2.0 * L * L)
        if compliance > 0.0:
            # link rows c_k - D lam_k = 0 with D = L / (N_f E A), A = pi d^2 / 4
            dlogD = dk.link / L
            if name == "fiber_modulus_mpa":
                dlogD -= 1.0 / design.fiber_modulus_mpa
            elif name == "fiber_diameter_mm":
                dlogD -= 2.0 / design.fiber_diameter_mm
            dc[i, : N - 1] -= compliance * dlogD * lam[: N - 1]
        if name == "r_mm":
            db[i, 0] = 1.0
            db[i, n3 - 3 : n3 - 1] = (math.cos(a), math.sin(a))
        elif name == "alpha_deg":
            deg = math.pi / 180.0
            db[i, n3 - 3 : n3 - 1] = (-r * math.sin(a) * deg, r * math.cos(a) * deg)
            turn = np.array([math.cos(beta), math.sin(beta)]) * deg  # d(side-1 direction)
            for row, (link, side) in enumerate(active, start=N - 1):
                if side == 1:
                    dc[i, row] = D[link, :2] @ turn
                    dgrad[i, 3 * link : 3 * link + 2] -= lam[row] * turn
                    dgrad[i, 3 * link + 3 : 3 * link + 5] += lam[row] * turn
        elif name == "h_max_mm" and not free_h and hold == "eps":
            db[i, zN] = P[-1, 2] / design.h_max_mm  # h = h_max (1 - eps)

    rhs_top = (kkt.hess_dot(db) + dgrad)[:, cols]
    rhs_bot = jdot(db) + dc
    dx, dlam = kkt.solve(-rhs_top, -rhs_bot)
    dy = db.copy()
    dy[:, cols] += dx
    if free_h:
        out = -dy[:, zN] / design.h_max_mm
        out[names.index("h_max_mm")] += P[-1, 2] / design.h_max_mm**2
        out_name = "eps"
    else:
        out = (kkt.hess_dot(dy) + jtdot(dlam) + dgrad)[:, zN]
        out_name = "force_n"
    return Tangents(
        names=names,
        joints=dy.reshape(len(names), N, 3),
        multipliers=dlam,
        output=out,
        output_name=out_name,
        active=tuple(active),
    )


def sensitivities(
    result: SolveResult, design: MuscleDesign | None = None, *, hold: str = "eps"
) -> dict[str, float]:
    """Exact derivatives of one equilibrium's answer with respect to the design.

    Returns ``{name: derivative}`` for each name of :data:`PARAMETERS` (``r_mm``, ``h_max_mm``,
    ``alpha_deg``, ``t_mm``, ``fiber_diameter_mm``, ``fiber_modulus_mpa``, ``p_kpa``,
    ``ogden_scale``): of ``result.eps`` (dimensionless) for a free-height result (maximum
    contraction), of ``result.force_n`` (N) for a fixed-height one, per mm, deg, MPa, kPa or unit
    scale factor on the Ogden moduli.

    ``design``: the design ``result`` was solved for (default ``result.design``). ``hold``: at fixed height, what stays put
    when h_max moves: ``"eps"`` (default; the height h = h_max (1 - eps) moves with h_max) or
    ``"h_mm"``. One-sided where a field sits on its bound (t_mm = 0, alpha_deg = 0: the
    derivative for a move into the valid range); the fiber fields are 0 when fiber_bending is
    off. A ``NO_CONTRACTION`` result (eps_max below the solver's resolution, reported as 0)
    gets 0 for every key: the reported eps stays 0 under small changes. By the implicit function
    theorem on the KKT system, see :mod:`hpam_core.derivatives.sensitivity`.

    The derivatives are exact at the point ``result`` holds: their error follows its residual
    (about 1e-8 relative at the solver's default tolerance 1e-9, 1e-14 with
    ``options=DIFFERENCE_OPTIONS``). One dense KKT factorisation, about the cost of one Newton
    iteration.

    >>> from hpam_core import preset, sensitivities, solve
    >>> d = preset("table1-a60")
    >>> s = sensitivities(solve(d, 50.0))
    >>> round(s["h_max_mm"], 5)  # doctest: +SKIP
    0.00382
    """
    t = tangents(result, design, hold=hold)
    return {name: float(v) for name, v in zip(t.names, t.output)}



# ---------------------------------------------------------------------------------------------
# The check: Richardson-extrapolated differences of the solver itself
# ---------------------------------------------------------------------------------------------

#: Solver tolerances for the differenced solves (the default 1e-9 would put ~1e-9 / step of
#: noise on a difference; 1e-12 converges to ~1e-14, see benchmarks/bench_sensitivities.py).
DIFFERENCE_OPTIONS = {"tol": 1e-12, "ctol": 1e-12}

#: One-sided step in alpha at alpha = 0, deg. Near alpha = 0 the bending clamp angle depends on
#: hypot(chord / (N - 1), BEND_DELTA L) (energy.constants), which bends the answers on a scale of
#: ~0.1 deg (where the chord per link reaches BEND_DELTA L): the step must sit well inside it.
ALPHA_BOUND_STEP_DEG = 1e-3

#: Steps h, h/2, h/4 of the Richardson table: central differences to O(h^6), one-sided to O(h^4).
RICHARDSON_LEVELS = 3

#: Near alpha = 180 deg the waist r cos(alpha/2) closes: alpha steps stay under this fraction of
#: the distance to 180 deg.
ALPHA_TOP_FRACTION = 0.02

#: Smallest relative change of the answer a differenced step should make (with ``expected``):
#: at 1e-5 the solver's ~1e-14 noise is ~1e-9 of the difference. Steps widen at most MAX_WIDEN x
#: (only the weak fiber fields need it: E I enters linearly, d as d^4, which central
#: differences with Richardson extrapolation take exactly).
MIN_CHANGE = 1e-5
MAX_WIDEN = 30.0
#: Largest relative change of the answer a differenced step should make (with ``expected``):
#: steps shrink to it (t at t = 0 on a nearly closed waist, alpha = 179 deg, moves eps by ~1e3
#: per mm).
MAX_CHANGE = 1e-3


def parameter_scale(design: MuscleDesign, p_kpa: float, name: str) -> float:
    """A natural size of parameter ``name`` (its value, or 1 of its unit where it is 0; alpha:
    1 rad in degrees): differences step a fraction of it, and zero tests compare against it."""
    if name == "alpha_deg":
        return 180.0 / math.pi
    if name == "ogden_scale":
        return 1.0
    v = p_kpa if name == "p_kpa" else getattr(design, name)
    return v if v > 0.0 else 1.0


def moved(design: MuscleDesign, p_kpa: float, name: str, dv: float):
    """(design, p_kpa) with parameter ``name`` moved by ``dv`` (in its unit)."""
    if name == "p_kpa":
        return design, p_kpa + dv
    if name == "ogden_scale":
        og = design.ogden
        mu = tuple(m * (1.0 + dv) for m in og.mu_mpa)
        return design.with_(ogden=type(og)(mu, og.alpha)), p_kpa
    return design.with_(**{name: getattr(design, name) + dv}), p_kpa


def on_lower_bound(design: MuscleDesign, p_kpa: float, name: str) -> bool:
    """True where the field sits on its lower bound (alpha = 0, t = 0, a zero fiber field): its
    derivative is one-sided, for a move into the valid range."""
    if name in ("p_kpa", "ogden_scale", "r_mm", "h_max_mm"):
        return False
    return getattr(design, name) == 0.0


def difference_sensitivities(
    result: SolveResult,
    design: MuscleDesign | None = None,
    *,
    rel_step: float = 1e-3,
    hold: str = "eps",
    names=None,
    options: dict | None = None,
    expected: dict | None = None,
    answer=None,
    steps: dict | None = None,
) -> dict[str, float]:
    """The derivatives of :func:`sensitivities` by differences of the solver (a check, slow).

    Each parameter is stepped by ``rel_step`` times :func:`parameter_scale` (alpha at 0 by
    :data:`ALPHA_BOUND_STEP_DEG`); the default 1e-3 keeps the truncation of strongly curved
    answers (alpha near 150 deg) under 1e-9 and the solver's ~1e-14 noise under 1e-7 relative
    (measured in benchmarks/bench_sensitivities.py). Central differences
    at steps h, h/2, h/4 are Richardson-extrapolated to O(h^6); on a lower bound (see
    :func:`on_lower_bound`) second-order forward differences to O(h^4). Each solve
    starts from ``result.joints`` with :data:`DIFFERENCE_OPTIONS`. ``expected``: derivatives
    of about the right size (e.g. from :func:`sensitivities`): a parameter whose step would move
    the answer by less than :data:`MIN_CHANGE` of itself (solver noise ~1e-14 would then show)
    gets a longer step, at most :data:`MAX_WIDEN` times; one that would move it by more than
    :data:`MAX_CHANGE` a shorter one. ``steps``: {name: step} overrides, in the parameter's
    unit. ``answer(design, p_kpa)``: another
    solve to difference instead (it must return eps or force_n as ``result`` does). Raises
    ValueError if a solve fails.
    """
    if hold not in HOLDS:
        raise ValueError(f"hold must be one of {HOLDS}, got {hold!r}")
    design = design if design is not None else result.design
    opts = dict(DIFFERENCE_OPTIONS, **(options or {}))
    # the result's own model (fiber law, pipe), its design moved: until issue 25 a result of a
    # ModelSpec solve was differenced on the inextensible free model unless the caller also
    # gave the (deprecated) model options, and with them every solve warned
    model = result.model if isinstance(result.model, ModelSpec) and not any(
        k in opts for k in MODEL_OPTIONS) else None
    free_h = bool(result.max_contraction)
    eps = None if free_h else result.eps
    h_mm = None if free_h or hold == "eps" else result.h_mm

    def value(name, dv):
        d, p = moved(design, result.p_kpa, name, dv)
        if answer is not None:
            return answer(d, p)
        target = d if model is None else replace(model, design=d)
        if h_mm is not None:
            r = solve(target, p, h_mm, x0=result.joints, options=opts)
        else:
            r = solve(target, p, eps=eps, x0=result.joints, options=opts)
        if not r.success:
            raise ValueError(f"difference solve failed at {name} + {dv:g}: {r.message}")
        return r.eps if free_h else r.force_n

    base = (result.eps if free_h else result.force_n) or 1.0
    out = {}
    for name in names or PARAMETERS:
        h = rel_step * parameter_scale(design, result.p_kpa, name)
        if steps and name in steps:
            h = float(steps[name])
        elif name == "alpha_deg" and design.alpha_deg == 0.0:
            h = ALPHA_BOUND_STEP_DEG
        elif expected is not None and expected.get(name):
            change = abs(expected[name]) * h / abs(base)
            h *= min(max(MIN_CHANGE / change, 1.0), MAX_WIDEN) if change < MAX_CHANGE else (
                MAX_CHANGE / change)
        if name == "alpha_deg" and not (steps and name in steps):
            h = min(h, ALPHA_TOP_FRACTION * (180.0 - design.alpha_deg))
        hs = [h / 2**i for i in range(RICHARDSON_LEVELS)]
        if on_lower_bound(design, result.p_kpa, name):
            f0 = value(name, 0.0)
            fs = {k: value(name, k) for k in {c * s_ for s_ in hs for c in (1.0, 2.0)}}
            ds = [(-3.0 * f0 + 4.0 * fs[s_] - fs[2 * s_]) / (2.0 * s_) for s_ in hs]
            orders = range(2, 2 + RICHARDSON_LEVELS)  # error h^2, h^3, ...
        else:
            ds = [(value(name, s_) - value(name, -s_)) / (2.0 * s_) for s_ in hs]
            orders = range(2, 2 + 2 * RICHARDSON_LEVELS, 2)  # error h^2, h^4, ...
        for q in list(orders)[: RICHARDSON_LEVELS - 1]:
            w = 2.0**q
            ds = [(w * b - a) / (w - 1.0) for a, b in itertools.pairwise(ds)]
        out[name] = ds[0]
    return out


#: The Must-show criterion of the check (issue 13): relative error at most REL_TOL, or, where
#: the derivative is zero (|exact| times the parameter's scale under ZERO_TOL of the answer),
#: an absolute error at most ZERO_TOL of the answer per unit of the parameter.
REL_TOL = 1e-6
ZERO_TOL = 1e-9


def agreement(exact: float, differenced: float, value: float, scale: float) -> tuple[bool, float]:
    """(is_zero, error) of one derivative against its difference: ``value`` is the answer
    (eps or force_n), ``scale`` the parameter's :func:`parameter_scale`. The error is relative
    for a non-zero derivative, |exact - differenced| / |value| for a zero one."""
    if abs(exact) * scale <= ZERO_TOL * abs(value):
        return True, abs(exact - differenced) / abs(value)
    return False, abs(exact - differenced) / abs(differenced) if differenced else math.inf
