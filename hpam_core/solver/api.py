"""The public entry :func:`solve` (one function, ``method=``, an ``options`` dict) and the
measurement of a returned point into a :class:`SolveResult`."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..infra.blas import single_thread_blas
from ..model.design import MuscleDesign
from ..model.energy import energy_terms, volume
from ..model.spec import ModelSpec, as_spec
from .banded import SymBand, tangent_max_eig_banded
from .extended import (
    extension_fields,
    extensions_of,
    fiber_area_mm2,
    fiber_tensions,
    solve_extended,
)
from .kkt import KKTPoint, kkt_point, tangent_max_eig
from .newton import newton
from .options import (
    AZIMUTH_RESULT_TOL,
    COARSE_N,
    COARSE_START_MIN_N,
    DEFAULT_OPTIONS,
    RESULT_SLACK,
    ROUNDOFF_ACCEPT,
    SolverOptions,
)
from .problem import (
    ChainProblem,
    azimuth_violations,
    extrapolate,
    guess_h_min,
    initial_shape,
    resample_chain,
)
from .result import ConvergenceError, SolveResult
from .slsqp import slsqp
from .status import Status

# the largest pressure a user may ask for (kPa; 10 MPa: ten times the highest pneumatic supply,
# 0.6-1 MPa shop air; the force tables' range too). The solver itself goes higher: its pressure
# continuation (hpam_core.continuation.branch) solves up to 1e5 kPa on the way to a hard design.
P_KPA_MAX = 1e4


def check_p_kpa(p_kpa, p_max: float | None = None) -> float:
    """One gauge pressure (kPa), finite and > 0 (and <= ``p_max`` when given: the command line
    passes :data:`P_KPA_MAX`), else ValueError naming ``p_kpa`` and the range."""
    if isinstance(p_kpa, (str, bytes, bool, np.bool_)):
        raise ValueError(f"p_kpa must be a real number, got {p_kpa!r}")
    try:
        p = float(p_kpa)
    except (TypeError, ValueError):
        raise ValueError(f"p_kpa must be a real number, got {p_kpa!r}") from None
    if not math.isfinite(p) or p <= 0.0:
        raise ValueError(f"p_kpa must be finite and > 0 kPa, got {p}")
    if p_max is not None and p > p_max:
        raise ValueError(f"p_kpa must be in (0, {p_max:g}] kPa, got {p:g}")
    return p


def _real(name: str, value) -> float:
    """One real number (a Python or numpy scalar), else ValueError naming the argument: a list,
    an array or a string is not silently taken apart (one solve is one height)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name} must be one real number, got {value!r} "
                         f"(sweeps take many: hpam_core.sweep)")
    return float(value)


def target_height(design: MuscleDesign, h_mm, eps, rest_ok: bool = False) -> float | None:
    """The fixed height (mm) asked for by ``h_mm`` or ``eps``, or None (free height).
    ``rest_ok``: the relaxed height itself (eps = 0) is allowed (elastic fibers)."""
    if h_mm is not None and eps is not None:
        raise ValueError("give h_mm or eps, not both")
    if rest_ok and ((eps is not None and _real("eps", eps) == 0.0)
                    or (h_mm is not None and _real("h_mm", h_mm) == design.h_max_mm)):
        return design.h_max_mm
    if eps is not None:
        e = _real("eps", eps)
        if not math.isfinite(e) or not 0.0 < e < 1.0:
            raise ValueError(f"eps must be in (0, 1) (0 is the singular relaxed state), got {eps}")
        return design.h_max_mm * (1.0 - e)
    if h_mm is not None:
        h = _real("h_mm", h_mm)
        if not math.isfinite(h) or not 0.0 < h < design.h_max_mm:
            raise ValueError(
                f"h_mm must be in (0, h_max_mm = {design.h_max_mm}) mm "
                f"(h_max is the singular relaxed state), got {h_mm}"
            )
        return h
    return None


def _judge(prob: ChainProblem, pt: KKTPoint, status: Status, method: str,
           opts: SolverOptions) -> tuple[Status, float | None, bool]:
    """The final status from the method's own verdict and the measured KKT conditions, the
    tangent-space eigenvalue (if asked for) and whether second-order sufficiency holds."""
    ok_first = pt.stat <= RESULT_SLACK * opts.tol and pt.cres <= RESULT_SLACK * opts.ctol
    if method == "newton" and status == Status.CONVERGED and pt.certified:
        # Newton stops short of tol only at the round-off floor (STALL_RATIO), within
        # ROUNDOFF_ACCEPT of the tolerances; its stationarity is reported as measured
        # or at the floor one ulp of the coordinates sets (kkt.stationarity_floor)
        ok_first = (pt.stat <= max(ROUNDOFF_ACCEPT * opts.tol, pt.stat_floor)
                    and pt.cres <= ROUNDOFF_ACCEPT * opts.ctol)
    tmax = None
    if opts.eig and pt.tangent_max_eig is not None:
        tmax = pt.tangent_max_eig
    elif opts.eig:
        if pt.certified and isinstance(pt.W, SymBand):
            tmax = tangent_max_eig_banded(prob, pt.W, pt.J.vals)  # O(N)
        if tmax is None:
            tmax = tangent_max_eig(pt.W, pt.J)
    second_ok = pt.certified or (tmax is not None and tmax <= opts.curv_tol)
    baseline_stopped = status in (Status.CONVERGED, Status.BASELINE_FAILED)
    if baseline_stopped and not ok_first:
        status = Status.MAX_ITER if method == "newton" else Status.BASELINE_NOT_STATIONARY
    elif baseline_stopped and not second_ok:
        status = Status.SADDLE
    elif status == Status.BASELINE_FAILED:
        status = Status.CONVERGED  # SLSQP complained, but the point passes both checks
    if status == Status.CONVERGED and azimuth_violations(prob.d, pt.P, AZIMUTH_RESULT_TOL):
        status = Status.AZIMUTH_BOUNDS_VIOLATED
    return status, tmax, second_ok


def build_result(prob: ChainProblem, pt: KKTPoint, status: Status, nit: int, method: str,
                 opts: SolverOptions, spec: ModelSpec | None = None) -> SolveResult:
    """Measure the point ``pt`` the method stopped at into a :class:`SolveResult` (``spec``:
    the model solved, default the design's plain one)."""
    d = prob.d
    P = pt.P
    terms = energy_terms(P, d, prob.p_mpa)
    h = float(P[-1, 2])
    force = 0.0 if prob.free_h else prob.force(pt.G, pt.lam, P)
    r_max = float(np.max(np.hypot(P[:, 0], P[:, 1])))
    status, tmax, second_ok = _judge(prob, pt, status, method, opts)
    if status == Status.CONVERGED and prob.free_h and not terms.f > prob.p_mpa * float(
            volume(d.relaxed_joints())):
        # the branch from rest has F > 0 up to eps_max, so f* rises above its relaxed value
        # p V_relaxed (no stored elastic energy) on the way: this maximum is on another branch
        status = Status.NOT_FROM_REST
    if not (np.all(np.isfinite(P)) and np.isfinite(terms.f) and np.isfinite(force)):
        status = Status.NON_FINITE
    spec = spec if spec is not None else ModelSpec(d)
    stress = _fiber_stress(d, P, pt.lam, prob.N)
    return SolveResult(
        joints=P,
        h_mm=h,
        eps=1.0 - h / d.h_max_mm,
        p_kpa=prob.p_mpa * 1000.0,
        f=terms.f,
        volume_mm3=terms.volume_mm3,
        e_rubber=terms.e_rubber,
        e_fiber=terms.e_fiber,
        force_n=force,
        r_max_mm=r_max,
        expansion=(r_max - d.r_mm) / d.r_mm,
        success=status == Status.CONVERGED,
        status=status,
        message=status.message,
        nit=nit,
        nfev=prob.nfev,
        constraint_residual=pt.cres,
        stationarity=pt.stat,
        tangent_max_eig=tmax,
        second_order=second_ok,
        max_contraction=prob.free_h,
        method=method,
        multipliers=pt.lam,
        design=d,
        active_bounds=tuple(prob.active),
        stationarity_floor=pt.stat_floor,
        fiber_stress_mpa=stress,
        model=spec,
        fiber_law=spec.fiber.name,
        fiber_overstressed=stress is not None and stress > spec.fiber.strength_mpa,
    )


def _fiber_stress(design: MuscleDesign, P: np.ndarray, lam: np.ndarray, N: int):
    """The largest fiber stress (MPa) from the link multipliers (:mod:`.extended`), or None
    without fibers of positive diameter."""
    if design.n_fibers <= 0 or design.fiber_diameter_mm <= 0 or not np.all(np.isfinite(lam)):
        return None
    return float(np.max(fiber_tensions(design, P, lam[: N - 1])) / fiber_area_mm2(design))


# A Newton run that reached its iteration limit is restarted from where it stopped, at most
# NEWTON_RESTARTS times, if it moved on (the restart resets the trust factor of the
# flipped-curvature steps, which a run of cut line searches shrinks to a crawl: h/r 2.5,
# alpha 178, t 1.5 mm, 3 kPa, N = 200 converges in 334 iterations, stalled at 200 before).
NEWTON_RESTARTS = 2


def _run_newton(prob: ChainProblem, P0: np.ndarray, opts: SolverOptions,
                restart: bool = True):
    out = newton(prob, prob.pack(P0), opts)
    nit = out.nit
    # (not when the caller capped maxiter below the default: a warm start's cap says that an
    # iteration that long is a jump to another branch, hpam_core.continuation.branch.WARM_MAXITER)
    restarts = NEWTON_RESTARTS if restart and opts.maxiter >= DEFAULT_OPTIONS["maxiter"] else 0
    for _ in range(restarts):
        if out.status != Status.MAX_ITER or not np.all(np.isfinite(out.x)):
            break
        out = newton(prob, out.x, opts)
        nit += out.nit
    pt = out.point if out.point is not None else kkt_point(prob, prob.joints(out.x))
    return pt, out.status, nit


def _run_slsqp(prob: ChainProblem, P0: np.ndarray, opts: SolverOptions):
    P, res, nfev = slsqp(prob.d, prob.p_kpa, prob.h_mm, P0, opts)
    prob.nfev = nfev
    status = Status.CONVERGED if res.success else Status.BASELINE_FAILED
    return kkt_point(prob, P), status, int(res.nit)


# method name -> runner(problem, start joints, options) -> (KKT point, status, iterations)
_METHODS = {"newton": _run_newton, "slsqp": _run_slsqp}
METHODS = tuple(_METHODS)


def solve(
    design: MuscleDesign,
    p_kpa: float,
    h_mm: float | None = None,
    *,
    eps: float | None = None,
    method: str = "newton",
    x0: np.ndarray | None = None,
    options: dict | None = None,
) -> SolveResult:
    """Equilibrium of ``design`` at gauge pressure ``p_kpa`` (kPa).

    With ``h_mm`` (mm) or ``eps`` (contraction, h = h_max (1 - eps)) the height is fixed
    (eq. 20 on); with neither, the height is free and the result is the maximum contraction.
    ``method``: ``"newton"`` (default; :mod:`hpam_core.solver.newton`) or ``"slsqp"`` (the
    paper's baseline; :mod:`hpam_core.solver.slsqp`).
    ``x0``: starting joints (N, 3) (e.g. a previous result's ``joints``; its height is moved to
    the target). ``options``: ``tol``, ``ctol``, ``maxiter``, ``curv_tol``, ``eig`` (see
    ``DEFAULT_OPTIONS``); ``light_check`` (newton, default True: gradient-only convergence checks
    after a certified step from a near-converged point); ``linalg`` (newton: ``"banded"``,
    the default, O(N) work per iteration, or ``"dense"``, the reference); ``jac`` ("2-point" or "exact") and
    ``ftol`` (slsqp). Unknown options warn.

    Without ``x0``, chains of ``COARSE_START_MIN_N`` joints or more start from the solution at
    ``COARSE_N`` joints, resampled (its function evaluations are counted in ``nfev``; ``nit``
    counts the iterations at ``design.n_joints``). A given ``x0`` is used as it is: a sweep's
    warm start, extrapolated from solutions at the same N, is O(step^2) from its answer, closer
    than the resampled coarse solution (O(1 / COARSE_N^2)); when it fails, the sweep's cold
    retry (:func:`hpam_core.continuation.branch.solve_fixed`) gets the nested start.

    ``design``: a :class:`~hpam_core.model.design.MuscleDesign` (the paper's model: inextensible
    fibers, no pipe) or a :class:`~hpam_core.model.spec.ModelSpec` (fiber law, pipe). A method that
    cannot solve the spec refuses it (ValueError): ``"slsqp"`` solves only the paper's model.
    The former model options ``fiber_compliance`` / ``pipe_radius_mm`` are mapped onto the spec
    (DeprecationWarning).

    Returns a :class:`SolveResult`; check ``success`` (a failed solve says why in ``message``).

    >>> from hpam_core import preset, solve
    >>> res = solve(preset("table1-a60"), p_kpa=50)
    >>> res.success, round(res.eps, 3)  # doctest: +SKIP
    (True, 0.2)
    """
    if method not in _METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {list(METHODS)}")
    spec, options = as_spec(design, options)
    check_method(spec, method)
    design = spec.design
    p = check_p_kpa(p_kpa)
    opts = SolverOptions.from_dict(options, method)
    h = target_height(design, h_mm, eps, rest_ok=spec.fiber.extensible)
    if x0 is not None:
        x0 = np.array(x0, dtype=float)
        if x0.shape != (design.n_joints, 3) or not np.all(np.isfinite(x0)):
            raise ValueError(
                f"x0 must be a finite array of shape ({design.n_joints}, 3), got {x0.shape}"
            )
    with single_thread_blas():
        res = _solve(spec, p, h, method, x0, opts)
        if (x0 is None and h is not None and method == "newton"
                and (not res.success or res.force_n < 0.0)):
            # a cold fixed-height solve that failed, or found a maximum with F < 0 (another
            # branch, or beyond eps_max): the equilibrium on the branch from rest, by
            # continuation in height from near rest (the paper's recipe)
            cont = _from_rest(spec, p, h, method, opts)
            if cont is None and spec.fiber.extensible and h < design.h_max_mm:
                # last: from the inextensible equilibrium at this very height (the default
                # start is the one at REST_START_EPS below rest: far from a height near rest;
                # h/r 0.2, alpha 179, t 0, 1e-6 kPa, N 3, superelastic, eps 5.5e-5: its
                # one interior joint sits on the axis at rest, where the continuation fails)
                start = _solve(ModelSpec(design), p, h, method, None, opts)
                if start.success:
                    cont = _solve(spec, p, h, method, start.joints, opts)
                    if not (cont.success and cont.force_n >= 0.0):
                        cont = None
            if cont is not None:
                return replace(cont, nit=cont.nit + res.nit, nfev=cont.nfev + res.nfev)
        return res


# Continuation from rest of a cold fixed-height solve that failed or found F < 0: heights at
# u = sqrt(eps) from sqrt(REST_EPS0), doubling, at most REST_U_STEP a step, each warm-started by
# extrapolation from the previous (up to 3) solutions (hpam_core.continuation.branch walks the same way).
REST_EPS0 = 1e-6
REST_U_STEP = 0.03
REST_WARM_MAXITER = 30
REST_HALVINGS = 6


def _from_rest(spec: ModelSpec, p: float, h: float, method: str,
               opts: SolverOptions) -> SolveResult | None:
    """The equilibrium at height ``h`` reached from rest by continuation, or None. A step that
    fails (or needs more than REST_WARM_MAXITER iterations: a jump, not a continuation) is
    halved in u, at most REST_HALVINGS times in a row."""
    h_max = spec.design.h_max_mm
    ut = math.sqrt(max(1.0 - h / h_max, 0.0))
    u = min(math.sqrt(REST_EPS0), ut)
    prev: list = []
    u_prev = 0.0
    nit = nfev = 0
    halvings = 0
    warm = replace(opts, eig=False, maxiter=min(opts.maxiter, REST_WARM_MAXITER))
    if spec.fiber.extensible:
        # elastic fibers: the relaxed height is an ordinary point and the relaxed shape its
        # equilibrium at p = 0, the start of the branch (a cold start near rest is the
        # inextensible shape at REST_START_EPS, stretched: far from it at low pressure; h/r 0.2,
        # alpha 179, t 0, 1e-6 kPa, N 3, superelastic: the half-stroke solve at eps 5.5e-5
        # spun to the iteration limit)
        r = _solve(spec, p, h_max, method, spec.design.relaxed_joints(), warm)
        nit, nfev = nit + r.nit, nfev + r.nfev
        if r.success:
            prev = [(h_max, r.joints)]
    while True:
        last = u >= ut
        hk = h if last else h_max * (1.0 - u * u)
        r = _solve(spec, p, hk, method, extrapolate(prev, hk, h_max), warm)
        nit, nfev = nit + r.nit, nfev + r.nfev
        if not r.success:
            halvings += 1
            if halvings > REST_HALVINGS or not prev:
                return None
            u = 0.5 * (u_prev + u)
            continue
        halvings = 0
        if last:
            if opts.eig:  # the caller's options: the eigenvalue it asked for
                r = _solve(spec, p, h, method, r.joints, opts)
                nit, nfev = nit + r.nit, nfev + r.nfev
            return replace(r, nit=nit, nfev=nfev) if r.success else None
        prev = (prev + [(hk, r.joints)])[-3:]
        u_prev = u
        u = min(2.0 * u, u + REST_U_STEP, ut)


def check_method(spec: ModelSpec, method: str) -> None:
    """ValueError unless ``method`` can solve ``spec``: the SLSQP baseline (the paper's angle
    form) has no fiber law but the inextensible one and no pipe; Newton solves every spec."""
    if method == "slsqp" and not spec.plain:
        what = [f"fiber law {spec.fiber.name!r}"] if spec.fiber.extensible else []
        what += [f"pipe_radius_mm = {spec.pipe_radius_mm}"] if spec.pipe_radius_mm else []
        raise ValueError(f"method 'slsqp' solves only inextensible fibers without a pipe; this "
                         f"spec has {' and '.join(what)}: use method='newton'")


def _start(design: MuscleDesign, p: float, h: float | None, method: str, opts: SolverOptions):
    """Start joints (N, 3) and the function evaluations spent finding them: the coarse solution
    resampled for long chains (nested iteration, see COARSE_N), else :func:`initial_shape`."""
    if method == "newton" and design.n_joints >= COARSE_START_MIN_N:
        coarse = _solve(ModelSpec(design.with_(n_joints=COARSE_N)), p, h, method, None,
                        replace(opts, eig=False))
        if coarse.success:
            return resample_chain(coarse.joints, design.n_joints), coarse.nfev
    return initial_shape(design, h if h is not None else guess_h_min(design)), 0


def _solve(spec: ModelSpec, p: float, h: float | None, method: str,
           x0: np.ndarray | None, opts: SolverOptions) -> SolveResult:
    if not spec.plain:
        return _solve_extended(spec, p, h, method, x0, opts)
    design = spec.design
    prob = ChainProblem(design, p, h)
    if x0 is None:
        P0, prob.nfev = _start(design, p, h, method, opts)
    else:
        P0 = x0
        if h is not None and abs(P0[-1, 2] - h) > 0:
            P0 = P0.copy()
            P0[:, 2] *= h / P0[-1, 2]
    if method == "newton":
        # restarts after MAX_ITER for fixed heights and warm starts, not for a cold free-height
        # solve: there a long run is a search, and what it reaches after restarts may be a
        # maximum off the branch from rest (h/r 8, alpha 175, t 0.5, 0.1 kPa: eps 0.0218 instead
        # of 0.0122), which hpam_core.continuation.branch then finds by walking from rest
        pt, status, nit = _run_newton(prob, P0, opts, restart=x0 is not None or h is not None)
    else:
        pt, status, nit = _METHODS[method](prob, P0, opts)
    return build_result(prob, pt, status, nit, method, opts, spec)


# Elastic fibers at the relaxed height (eps = 0): the inextensible start is solved this far
# below it (contraction), then stretched to h_max (the fibers' strain there is ~1e-2).
REST_START_EPS = 0.02


def _solve_extended(spec: ModelSpec, p: float, h: float | None, method: str,
                    x0: np.ndarray | None, opts: SolverOptions) -> SolveResult:
    """An extensible fiber law and/or a pipe (:mod:`.extended`): from the inextensible,
    unconfined solution (or ``x0``), the extended KKT system (Newton; ``method`` is only
    "newton" here, :func:`check_method`)."""
    design = spec.design
    R = spec.pipe_radius_mm
    ext = extensions_of(spec)
    compliant = spec.fiber.extensible
    plain = ModelSpec(design)
    active: list = []
    nfev = 0
    if not compliant:
        # a pipe only: where the free shape fits inside, it is the answer (the wall carries
        # nothing; near rest the plain solver's own safeguards apply)
        free = _solve(plain, p, h, method, x0, opts)
        if free.success and np.max(np.hypot(free.joints[:, 0], free.joints[:, 1])) <= R:
            return replace(free, pipe_radius_mm=R, wall_force_n=0.0, wall_joints=(),
                           wall_multipliers=np.zeros(0), model=spec)
        nfev = free.nfev
    history = bool(getattr(spec.fiber, "transformed", ()))
    if x0 is None and design.n_joints >= COARSE_START_MIN_N and not history:
        # nested iteration, as the plain solve: the coarse extended solution, resampled, has
        # its wall contacts in place (from the unconfined shape the active set grows a few
        # joints per round: 192 iterations at N = 240 in bench_extended's area section)
        coarse = _solve_extended(spec.with_design(n_joints=COARSE_N), p, h, method, None,
                                 replace(opts, eig=False))
        if coarse.success:
            x0, nfev = resample_chain(coarse.joints, design.n_joints), nfev + coarse.nfev
            if R is not None:  # the spline may overshoot the wall between coarse contacts
                rad = np.hypot(x0[:, 0], x0[:, 1])
                out = rad > R
                x0[out, :2] *= (R / rad[out])[:, None]
    if x0 is None and not compliant and free.success:
        x0, active = free.joints, list(free.active_bounds)
    if x0 is None:
        hb = h
        if h is not None and h > design.h_max_mm * (1.0 - REST_START_EPS):
            hb = design.h_max_mm * (1.0 - REST_START_EPS)
        start = _solve(plain, p, hb, method, None, opts)
        x0, nfev = start.joints, start.nfev
        if start.success:
            active = list(start.active_bounds)
    P0 = np.array(x0, dtype=float)
    if h is not None and abs(P0[-1, 2] - h) > 0:
        P0[:, 2] *= h / P0[-1, 2]
    prob = ChainProblem(design, p, h)
    prob.active = active
    prob.nfev = nfev
    pt, status, nit, wall, e_s = solve_extended(prob, P0, ext, opts.tol, opts.ctol,
                                                opts.linalg, opts.eig)
    res = build_result(prob, pt, status, nit, "newton", opts, spec)
    return replace(res, method=method, f=pt.f,
                   **extension_fields(spec, prob, pt, ext, wall, e_s))


def solve_or_raise(*args, **kw) -> SolveResult:
    """Like :func:`solve`, but raises :class:`ConvergenceError` unless ``success``."""
    res = solve(*args, **kw)
    if not res.success:
        raise ConvergenceError(
            f"solve did not converge: {res.message} (status {int(res.status)}, nit {res.nit}, "
            f"stationarity {res.stationarity:.2e}, constraint residual "
            f"{res.constraint_residual:.2e}, eps {res.eps:.5f})",
            res,
        )
    return res
