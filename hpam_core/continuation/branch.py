"""The branch from the relaxed state: the maximum contraction a muscle reaches from rest, and
fixed-height solves that fall back instead of failing (warm, cold, then pressure continuation).

A muscle inflated from rest follows one branch of equilibria f*(h): near the relaxed state the
pressure term dominates (F ~ p / sqrt(eps) > 0), so f* rises as h falls, until F first returns
to 0 at eps_max. Hence every point of that branch before eps_max has f > f_rest = p V_relaxed
(the relaxed shape stores no elastic energy): a free-height maximum with f <= f_rest lies on
another branch (at very low pressure the rubber's own buckled minima are such maxima of f, with
F < 0 all the way from rest). :func:`max_contraction` checks that, and when the direct
free-height solve fails or lands elsewhere, it walks the branch from rest: fixed heights at
growing u = sqrt(eps) from EPS_RESOLVED until F <= 0, the sign change bracketed by bisection,
then the free-height solve from the last point with F > 0.

Where pressure cannot overcome the rubber and the fiber bending, eps_max is below what the
solver resolves (EPS_RESOLVED): the result then has status ``NO_CONTRACTION`` (a success), eps 0,
the relaxed shape and F = 0; it is never a failure and never a negative force.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.design import MuscleDesign
from ..model.energy import energy_terms
from ..model.spec import ModelSpec, as_spec, design_of
from ..solver import ConvergenceError, SolveResult, Status, solve
from ..solver.api import check_p_kpa
from ..solver.options import BANDED_INDEFINITE_MIN_N, DEFAULT_OPTIONS
from ..solver.problem import extrapolate

# Smallest contraction the continuation probes: below it the fiber's bulge is ~1e-3 of a link and
# the link residual tolerance (1e-9 L) no longer resolves the shape's extra length (~eps L).
# A design whose F <= 0 already at this eps has eps_max < EPS_RESOLVED: status NO_CONTRACTION.
EPS_RESOLVED = 1e-6
# Continuation steps in u = sqrt(eps) (shapes move like sqrt(eps) near rest; the paper's recipe
# of decreasing heights): from sqrt(EPS_RESOLVED), u doubles, but grows by at most U_STEP.
U_STEP = 0.03
EPS_CEILING = 0.99  # the continuation stops here (h -> 0)
# The sign change of F is bracketed to this relative width in u (at most BISECTIONS halvings)
# before the free-height solve from its F > 0 end.
BRACKET_U_REL = 0.01
# The last fallback of a fixed-height solve: pressure continuation from p x 10, x 100, ... up to
# P_CONTINUATION_MAX_KPA, back down in steps of the same factor (halved in log p on failure).
P_CONTINUATION_STEP = 10.0
P_CONTINUATION_MAX_KPA = 1e5
P_CONTINUATION_HALVINGS = 6
BISECTIONS = 30
# A step of the walk from rest that fails is halved in u this many times before the walk stops
# (h/r 2.5, alpha 178, t 1.5 mm, 3 kPa at N = 200 stopped at eps 0.033 of its 0.21).
WALK_HALVINGS = 4
# A warm start extrapolated from converged neighbours is O(step^k) from its answer, where Newton
# converges in a few iterations (4-6 on the Table 1 designs at N = 10-500, bench_scaling). One
# that needs dozens of indefinite steps was not in that answer's basin: what it reaches is a
# jump to another branch, not the continuation (Table 1 alpha = 120 at 5 kPa, N = 500: 188
# shifted steps to a maximum with f 2 % below the branch's, which the nested cold start finds
# in 13). On long chains (BANDED_INDEFINITE_MIN_N joints or more) such a warm solve stops after
# WARM_MAXITER iterations and the cold (nested) start is tried, as for a failed one.
WARM_MAXITER = 30
# The free-height maximum found from the last F > 0 point is accepted down to this fraction of
# its eps: with fiber bending on long chains, branches of nearly equal f cross densely near rest
# (F along the traced branch jumps by more than its own size, e.g. h/r = 30, alpha = 120, t = 1
# at 0.1 kPa), and a neighbouring branch's maximum just below is the model's answer too.
BRACKET_LOW_FACTOR = 0.5


def relaxed_objective(design: MuscleDesign, p_kpa: float) -> float:
    """f at the relaxed shape (N mm): p V_relaxed (no rubber stretch, no fiber bending).
    ``design``: a design or a :class:`~hpam_core.model.spec.ModelSpec` (its design)."""
    design = design_of(design)
    return energy_terms(design.relaxed_joints(), design, p_kpa / 1000.0).f


def on_rest_branch(res: SolveResult, f_rest: float) -> bool:
    """The necessary condition for a successful free-height result to be the maximum on the
    branch from rest: eps > 0 and f > f_rest (f* rises from rest while F > 0)."""
    return bool(res.success and res.eps > 0.0 and res.f > f_rest)


def warm_options(design: MuscleDesign, options: dict | None, method: str) -> dict | None:
    """The options of a warm-started solve: at most WARM_MAXITER Newton iterations on chains
    that take the banded shifted step (BANDED_INDEFINITE_MIN_N joints or more); ``options``
    unchanged otherwise."""
    if method != "newton" or design_of(design).n_joints < BANDED_INDEFINITE_MIN_N:
        return options
    given = options or {}
    return {**given, "maxiter": min(given.get("maxiter", DEFAULT_OPTIONS["maxiter"]),
                                    WARM_MAXITER)}


def solve_fixed(design: MuscleDesign, p_kpa: float, h_mm: float, x0: np.ndarray | None, *,
                method: str = "newton", options: dict | None = None,
                by_pressure: bool = True) -> SolveResult:
    """A fixed-height solve that tries harder before it fails: from ``x0`` (with at most
    WARM_MAXITER iterations on long chains, :func:`warm_options`), then cold, then by pressure
    continuation (:func:`solve_by_pressure`). Returns the last attempt (check ``success``).
    ``design``: a design or a :class:`~hpam_core.model.spec.ModelSpec`, as for every function here."""
    design, options = as_spec(design, options)
    if x0 is not None:
        res = solve(design, p_kpa, h_mm, method=method, x0=x0,
                    options=warm_options(design, options, method))
        if res.success:
            return res
    res = solve(design, p_kpa, h_mm, method=method, options=options)
    if res.success or not by_pressure:
        return res
    cont = solve_by_pressure(design, p_kpa, h_mm, method=method, options=options)
    return cont if cont is not None else res


def solve_by_pressure(design: MuscleDesign, p_kpa: float, h_mm: float, *,
                      method: str = "newton", options: dict | None = None) -> SolveResult | None:
    """The fixed-height equilibrium at ``p_kpa`` by pressure continuation: solved cold at
    p_kpa x 10, x 100, ... (up to P_CONTINUATION_MAX_KPA; pressure dominates the rubber and the
    bending there, and the problem is better conditioned), then carried back down to p_kpa with
    warm starts, in steps of P_CONTINUATION_STEP (halved in log p when a step fails, at most
    P_CONTINUATION_HALVINGS times). None if it does not get there."""
    design, options = as_spec(design, options)
    pp = p_kpa
    r = None
    while pp < P_CONTINUATION_MAX_KPA:
        pp *= P_CONTINUATION_STEP
        r = solve(design, pp, h_mm, method=method, options=options)
        if r.success:
            break
    if r is None or not r.success:
        return None
    step = P_CONTINUATION_STEP
    halvings = 0
    while pp > p_kpa:
        pn = max(pp / step, p_kpa)
        rn = solve(design, pn, h_mm, method=method, x0=r.joints, options=options)
        if rn.success:
            pp, r = pn, rn
            continue
        halvings += 1
        if halvings > P_CONTINUATION_HALVINGS:
            return None
        step = math.sqrt(step)
    return r


def no_contraction(design: MuscleDesign, p_kpa: float, nit: int = 0) -> SolveResult:
    """The maximum-contraction result of a design that pressure cannot contract measurably
    (eps_max < EPS_RESOLVED): the relaxed shape, eps 0, F = 0, status NO_CONTRACTION."""
    spec = design if isinstance(design, ModelSpec) else ModelSpec(design)
    design = spec.design
    P = design.relaxed_joints()
    terms = energy_terms(P, design, p_kpa / 1000.0)
    r_max = float(np.max(np.hypot(P[:, 0], P[:, 1])))
    st = Status.NO_CONTRACTION
    return SolveResult(
        joints=P, h_mm=design.h_max_mm, eps=0.0, p_kpa=float(p_kpa), f=terms.f,
        volume_mm3=terms.volume_mm3, e_rubber=terms.e_rubber, e_fiber=terms.e_fiber,
        force_n=0.0, r_max_mm=r_max, expansion=(r_max - design.r_mm) / design.r_mm,
        success=True, status=st, message=st.message, nit=nit, nfev=0,
        constraint_residual=0.0, stationarity=0.0, tangent_max_eig=None, second_order=False,
        max_contraction=True, method="newton", multipliers=np.zeros(design.n_joints - 1),
        design=design, model=spec, fiber_law=spec.fiber.name,
        fiber_compliance=spec.fiber.name == "linear", pipe_radius_mm=spec.pipe_radius_mm,
        wall_force_n=None if spec.pipe_radius_mm is None else 0.0,
    )


def _free_from(design, p_kpa, start, lo_eps, hi_eps, f_rest, method, options, last=None):
    """The free-height solve from ``start``; accepted if it is on the branch from rest and its
    eps lies in [lo_eps, hi_eps] (the bracket of F's sign change), else None. One beyond the
    bracket is accepted when the branch is followed to it from ``last`` (the last point with
    F > 0) with F > 0 all the way (:func:`_reached_from`): the F <= 0 end of the bracket was a
    jump to a neighbouring branch (h/r 8, alpha 175, t 0.5, 0.1 kPa: F <= 0 at eps 0.01145,
    the maximum at 0.01216 with F > 0 up to it in steps of 2e-4)."""
    r = solve(design, p_kpa, method=method, x0=start, options=options)
    slack = 1e-9
    if on_rest_branch(r, f_rest) and lo_eps * (1 - slack) <= r.eps <= hi_eps * (1 + slack):
        return r
    if (last is not None and on_rest_branch(r, f_rest) and hi_eps < r.eps
            and _reached_from(design, p_kpa, last, r, method, options)):
        return r
    return None


# A free-height maximum beyond the bracket is checked by REACH_STEPS fixed heights from the last
# F > 0 point (uniform in u), each warm-started from the previous.
REACH_STEPS = 12


def _reached_from(design, p_kpa, last: SolveResult, target: SolveResult, method,
                  options) -> bool:
    """Whether fixed heights from ``last`` (F > 0) to just above ``target`` (a free-height
    maximum) all converge with F > 0, each warm-started from the previous ones."""
    h_max = design_of(design).h_max_mm
    u0, u1 = math.sqrt(last.eps), math.sqrt(target.eps)
    prev = [(last.h_mm, last.joints)]
    for k in range(1, REACH_STEPS):
        u = u0 + (u1 - u0) * k / REACH_STEPS
        h = h_max * (1.0 - u * u)
        r = solve(design, p_kpa, h, method=method, x0=extrapolate(prev, h, h_max),
                  options=warm_options(design, options, method))
        if not r.success or r.force_n <= 0.0:
            return False
        prev = (prev + [(h, r.joints)])[-3:]
    return True


# Elastic fibers: the walk from rest starts at the relaxed height itself, from the relaxed
# shape (the equilibrium at p = 0), and reaches EPS_RESOLVED in REST_STEPS steps of u x 2.
REST_STEPS = 6


def _from_relaxed(spec: ModelSpec, p_kpa: float, method: str, options):
    """The branch from rest of an extensible fiber law up to EPS_RESOLVED: eps = 0 solved from
    the relaxed shape, then heights at u = sqrt(eps) doubling to sqrt(EPS_RESOLVED), each warm.
    A cold solve near rest can land on another branch: h/r 22.3, alpha 86, t 2.4 mm, 3e-5 kPa,
    N 22, elastic fibers: F = 5.2 N at eps 0 with f 0.27 N mm below the relaxed state's (the
    rubber buckled inward on stretched fibers), while from the relaxed shape F = 8e-6 N there
    and F < 0 from eps ~1e-9 on (the fibers' axial stiffness, ~1.6e4 N per unit eps, against a
    pull of p A). Returns the NO_CONTRACTION result when F <= 0 before EPS_RESOLVED (the
    fibers then go into compression; a string would go slack instead, and the rubber alone
    resists: F <= 0 either way, and eps_max, the first zero of F, is below the resolution);
    (the result at EPS_RESOLVED, iterations) when F > 0 all the way; None when a step fails
    (the caller probes cold, as for inextensible fibers)."""
    d = spec.design
    h_max = d.h_max_mm
    r = solve(spec, p_kpa, eps=0.0, x0=d.relaxed_joints(), method=method, options=options)
    nit = r.nit
    if not r.success:
        return None
    if r.force_n <= 0.0:
        return no_contraction(spec, p_kpa, nit)
    prev = [(h_max, r.joints)]
    u1 = math.sqrt(EPS_RESOLVED)
    for k in range(REST_STEPS, -1, -1):
        u = u1 / 2.0**k
        h = h_max * (1.0 - u * u)
        r = solve(spec, p_kpa, h, x0=extrapolate(prev, h, h_max), method=method,
                  options=warm_options(spec, options, method))
        nit += r.nit
        if not r.success:
            return None
        if r.force_n <= 0.0:
            return no_contraction(spec, p_kpa, nit)
        prev = (prev + [(h, r.joints)])[-3:]
    return r, nit


# Round-off slack of the comparison of f along the walk, relative to |f| + |f_rest|.
F_MONOTONE_SLACK = 1e-12


def _continues(r: SolveResult | None, last: SolveResult, f_rest: float) -> SolveResult | None:
    """``r`` if it can continue the branch from ``last`` (F > 0 there), else None. Along one
    branch f* rises while F > 0 (df*/d eps = F h_max), so a point with F > 0 and f below
    ``last``'s was reached by a jump (a cold fallback onto another branch, or F crossed 0 twice
    in between): h/r 17.6, alpha 36.8, t 9.2, 0.53 kPa, N 30: F 0.65 N at eps 2.6e-4, the warm
    solve at 1.0e-3 failed and the cold one found F = 1.4 N with f 0.05 N mm lower; the walk
    went on from there and the free-height solve's answer, eps 3.9e-4 (f higher than either),
    was below the bracket it had made."""
    if r is None or r.force_n <= 0.0:
        return r
    if r.f < last.f - F_MONOTONE_SLACK * (abs(last.f) + abs(f_rest)):
        return None
    return r


def rest_branch_max(design: MuscleDesign, p_kpa: float, *, method: str = "newton",
                    options: dict | None = None) -> SolveResult:
    """The maximum contraction on the branch from rest, by continuation in u = sqrt(eps) from
    sqrt(EPS_RESOLVED) (see the module docstring). Raises ConvergenceError if the branch cannot
    be followed."""
    design, options = as_spec(design, options)
    h_max = design.design.h_max_mm
    f_rest = relaxed_objective(design, p_kpa)
    nit = 0

    def at(u, prev, by_pressure=False):
        nonlocal nit
        h = h_max * (1.0 - u * u)
        r = solve_fixed(design, p_kpa, h, extrapolate(prev, h, h_max), method=method,
                        options=options, by_pressure=by_pressure)
        nit += r.nit
        return r if r.success else None

    # from EPS_RESOLVED up: u doubles (at most U_STEP a step), each solve warm-started from
    # the previous ones, until F <= 0
    u = math.sqrt(EPS_RESOLVED)
    if design.fiber.extensible:
        r = _from_relaxed(design, p_kpa, method, options)
        if isinstance(r, SolveResult):
            return r  # F <= 0 below EPS_RESOLVED
        if r is None:
            r = at(u, [], by_pressure=True)
        else:
            nit += r[1]
            r = r[0]
    else:
        r = at(u, [], by_pressure=True)  # the probe that decides NO_CONTRACTION
    while r is None and (u + U_STEP) ** 2 < EPS_CEILING:  # no start near rest: further up
        u = min(2.0 * u, u + U_STEP)
        r = at(u, [])
    if r is None:
        raise ConvergenceError("no fixed-height equilibrium found on the way from rest", None)
    if r.force_n <= 0.0:
        return no_contraction(design, p_kpa, nit)  # F <= 0 already at EPS_RESOLVED
    last, u_last, prev = r, u, [(r.h_mm, r.joints)]
    nxt = u_next = None  # the first point after ``last`` with F <= 0
    while True:
        un = min(2.0 * u, u + U_STEP)
        if un * un >= EPS_CEILING:
            break
        r = _continues(at(un, prev), last, f_rest)
        for _ in range(WALK_HALVINGS):  # a step that fails is halved (a fold or a bend ahead)
            if r is not None:
                break
            un = 0.5 * (u + un)
            r = _continues(at(un, prev), last, f_rest)
        if r is None:
            break
        u = un
        if r.force_n <= 0.0:
            nxt, u_next = r, u
            break
        last, u_last = r, u
        prev = (prev + [(r.h_mm, r.joints)])[-3:]
    if nxt is not None:
        # tighten the bracket of F's sign change (bisection in u, warm from the F > 0 side) so
        # that the free-height solve cannot slide to a neighbouring branch's maximum
        for _ in range(BISECTIONS):
            if u_next - u_last <= BRACKET_U_REL * u_last:
                break
            um = 0.5 * (u_last + u_next)
            r = _continues(at(um, [(last.h_mm, last.joints)]), last, f_rest)
            if r is None:
                # no equilibrium found there from the F > 0 side: the bracket's top comes down
                # (h/r 20, alpha 10, t 0.5, 0.1 kPa: the branch's F > 0 ends at eps 0.0018, the
                # heights above the crossing fail, and a free solve from eps 0.001 did not
                # converge; from within the narrowed bracket it takes 3-9 iterations)
                u_next = um
                continue
            if r.force_n > 0.0:
                last, u_last = r, um
            else:
                nxt, u_next = r, um
    hi = 1.0 if nxt is None else nxt.eps
    found = _free_from(design, p_kpa, last.joints, BRACKET_LOW_FACTOR * last.eps, hi, f_rest,
                       method, options, last=last)
    if found is None:
        raise ConvergenceError(
            f"maximum contraction on the branch from rest not found (F > 0 up to eps = "
            f"{last.eps:.6g}, the free-height solve from there failed)", last
        )
    return found


def max_contraction(
    design: MuscleDesign,
    p_kpa: float,
    *,
    method: str = "newton",
    options: dict | None = None,
    x0: np.ndarray | None = None,
    check: bool = True,
) -> SolveResult:
    """The maximum contraction (free height) on the branch from rest: a free-height solve (from
    ``x0``, e.g. the maximum at a nearby pressure, then cold), accepted if it converged with
    eps > 0 and f > f_rest and (``check``) the fixed height at half its stroke pulls
    (:func:`_pulls_below`, one more solve); otherwise :func:`rest_branch_max`. A design that pressure cannot
    contract measurably gives a result with status NO_CONTRACTION (eps = 0, F = 0). Raises
    ConvergenceError if the branch cannot be followed.

    f > f_rest is necessary for the branch from rest, not sufficient: the sufficient check,
    F >= 0 at every height above the maximum's, needs fixed-height solves. A sweep makes those
    anyway, so :func:`hpam_core.sweep` checks F on its grid and falls back to
    :func:`rest_branch_max` when it finds F < 0 (it calls this with ``check=False``); alone,
    this function checks one height (``check``)."""
    p_kpa = check_p_kpa(p_kpa)
    design, options = as_spec(design, options)
    f_rest = relaxed_objective(design, p_kpa)
    if x0 is not None:
        res = solve(design, p_kpa, method=method, options=options, x0=x0)
        if on_rest_branch(res, f_rest) and res.eps >= EPS_RESOLVED and \
                (not check or _pulls_below(design, p_kpa, res, method, options)):
            return res
    res = solve(design, p_kpa, method=method, options=options)
    if on_rest_branch(res, f_rest):
        if res.eps < EPS_RESOLVED:  # found, but below what the fixed heights resolve
            return no_contraction(design, p_kpa, res.nit)
        if not check or _pulls_below(design, p_kpa, res, method, options):
            return res
    return rest_branch_max(design, p_kpa, method=method, options=options)


# The check of a free-height maximum: the fixed height at this fraction of its eps pulls (F > 0).
CHECK_FRACTION = 0.5


def _pulls_below(design, p_kpa, res: SolveResult, method, options) -> bool:
    """Whether the fixed-height equilibrium at CHECK_FRACTION of ``res.eps`` (warm from ``res``'s
    shape, its height scaled) converges with F > 0, as on the branch from rest it does (when
    not, the walk from rest decides, at the cost of its fixed heights). A free-height maximum on another branch fails it (h/r 25,
    alpha 37, t 6, 3 kPa: a maximum at eps 0.0717, while the branch from rest stops at 0.0064
    and has F < 0 at 0.036): then the branch from rest is walked."""
    h_max = design_of(design).h_max_mm
    h = h_max * (1.0 - CHECK_FRACTION * res.eps)
    x0 = res.joints.copy()
    x0[:, 2] *= h / x0[-1, 2]
    r = solve(design, p_kpa, h, method=method, x0=x0,
              options=warm_options(design, options, method))
    return bool(r.success and r.force_n > 0.0)
