"""Hidden failures of the extensible fiber laws (issue 24, bench_robustness --cases lhs): each
case failed on the solver before its fix."""

import warnings

import numpy as np
import pytest

from hpam_core import LinearElastic, ModelSpec, MuscleDesign, Status, Superelastic, sweep
from hpam_core.continuation.branch import max_contraction, relaxed_objective


def _design(x, a, t, n, bend):
    return MuscleDesign(r_mm=10.0, h_max_mm=x * 10.0, alpha_deg=a, t_mm=t, n_joints=n,
                        fiber_bending=bend)


def test_elastic_sweep_near_rest_at_the_roundoff_floor():
    # h/r 0.65, alpha 68.6, t 7.3, 5.6e-4 kPa, N 48: eps_max 2.1e-6, forces ~1e-3 N; the
    # extended iteration stopped at stationarity 2e-8 (line search failed at round-off) and
    # the sweep point at eps 1.3e-6 failed from both ends
    spec = ModelSpec(_design(0.6537, 68.58, 7.324, 48, False), LinearElastic())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = sweep(spec, 0.0005636, 8, options={"eig": True})
    assert s.max_result.status == Status.CONVERGED
    assert 1e-6 < s.eps_max < 1e-5
    assert np.all(s.force_n >= 0.0) and np.all(s.second_order)
    assert np.all(np.diff(s.force_n) < 0.0)  # F falls from rest to 0 at eps_max


@pytest.mark.parametrize("law", [LinearElastic(), Superelastic()])
def test_elastic_fibers_at_negligible_pressure_do_not_contract(law):
    # h/r 22.3, alpha 86, t 2.4, 3e-5 kPa, N 22: a cold start near rest landed on a branch of
    # buckled rubber on stretched fibers (F = 5.2 N at eps 0, f below the relaxed state's) and
    # max_contraction raised 'branch from rest not found'. From the relaxed shape F = 8e-6 N at
    # eps 0 and F < 0 from eps ~1e-9: no measurable contraction, as with inextensible fibers
    spec = ModelSpec(_design(22.3318, 86.174, 2.4207, 22, False), law)
    p = 3.045e-05
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = max_contraction(spec, p)
        s = sweep(spec, p, 4)
    assert r.status == Status.NO_CONTRACTION and r.eps == 0.0 and r.force_n == 0.0
    assert s.eps_max == 0.0 and np.all(s.force_n == 0.0)
    from hpam_core import solve

    rest = solve(spec, p, eps=0.0, x0=spec.design.relaxed_joints())
    assert rest.success and 0.0 < rest.force_n < 1e-4
    assert rest.f >= relaxed_objective(spec, p)  # the branch from rest: f* >= f_rest


@pytest.mark.parametrize("law", [None, pytest.param(LinearElastic(), marks=pytest.mark.slow)])
def test_the_walk_from_rest_does_not_continue_across_a_jump(law):
    # h/r 17.6, alpha 36.8, t 9.2, 0.53 kPa, bending on, N 30 (the LHS case had N 243 and
    # elastic fibers; N 30 fails the same way, for both laws): the walk's step past the zero
    # of F failed warm and the cold retry landed on another branch with F > 0 but f lower
    # (along one branch f rises while F > 0); the walk went on from there and raised 'branch
    # from rest not found'. N = 61: eps_max 4.17e-4 (inextensible), 4.12e-4 (elastic)
    d = _design(17.5895, 36.777, 9.1835, 30, True)
    spec = ModelSpec(d) if law is None else ModelSpec(d, law)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = max_contraction(spec, 0.5268)
    assert r.success and r.status == Status.CONVERGED
    assert 3.5e-4 < r.eps < 4.5e-4
    assert r.f > relaxed_objective(spec, 0.5268)


def test_elastic_fibers_at_the_roundoff_floor_of_stiff_links():
    # h/r 2.2, alpha 21.9, t 8.2, 5.4e-6 kPa, N 15: the gradient (~1e-6 N) is below what the
    # links' stiffness (~1e4 N/mm) resolves in one ulp of the coordinates; the solve at eps 0
    # from the relaxed shape stopped at its floor (line search failed), the walk fell back to
    # a cold probe on another branch (F = 36 N, f 0.97 N mm below the relaxed state's) and
    # raised 'branch from rest not found'. At the floor (kkt.stationarity_floor of the Hessian
    # with the links' stiffness) it converges: F(0) < 0, no contraction
    spec = ModelSpec(_design(2.2104, 21.885, 8.2163, 15, False), LinearElastic())
    p = 5.43e-06
    from hpam_core import solve

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rest = solve(spec, p, eps=0.0, x0=spec.design.relaxed_joints())
        r = max_contraction(spec, p)
    assert rest.success and rest.stationarity <= max(1e-6, rest.stationarity_floor)
    assert rest.stationarity_floor > 1e-6  # the floor decided it
    assert abs(rest.f - relaxed_objective(spec, p)) < 1e-9
    assert r.status == Status.NO_CONTRACTION


def test_cold_elastic_solve_near_rest_of_a_degenerate_chain():
    # h/r 0.2, alpha 179, t 0, 1e-6 kPa, N 3, superelastic (a corner of the LHS box): the one
    # interior joint sits on the axis at rest; the cold half-stroke solve (eps 5.5e-5) spun
    # to the iteration limit from the default start and the continuation from rest failed.
    # From the inextensible equilibrium at the same height it converges with F >= 0
    from hpam_core import solve

    spec = ModelSpec(_design(0.2, 179.0, 0.0, 3, True), Superelastic())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = sweep(spec, 1e-6, 8)
        r = solve(spec, 1e-6, eps=0.5 * s.eps_max)
    assert r.success and r.force_n >= 0.0
    assert r.stationarity <= max(1e-6, r.stationarity_floor)
