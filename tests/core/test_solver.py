import numpy as np
import pytest

from hpam_core.model import reference as ref
from hpam_core.model.design import paper_design, preset
from hpam_core.solver import ConvergenceError, solve, solve_or_raise


def straight(h_over_r, n_joints=30):
    return paper_design(h_over_r, 0.0, fiber_bending=False, n_joints=n_joints)


@pytest.mark.parametrize("x", [1.0, 2.0, 4.0])
def test_straight_fiber_eps_max_against_closed_form(x):
    err = solve(straight(x), 1.0).eps - ref.eps_max(x)
    assert abs(err) <= 5e-4
    assert err < 0  # the inscribed chain holds less volume than the smooth meridian


def test_discretisation_error_falls_as_n_squared():
    x = 2.0
    e = ref.eps_max(x)
    e20 = abs(solve(straight(x, 20), 1.0).eps - e)
    e40 = abs(solve(straight(x, 40), 1.0).eps - e)
    assert 3.6 < e20 / e40 < 4.4


def test_straight_fiber_force_against_closed_form():
    d = straight(2.0, 40)
    for eps in (0.05, 0.15):
        F = solve(d, 1.0, eps=eps).force_n
        assert F == pytest.approx(ref.force_n(2.0, eps, 1.0, 10.0), rel=2e-3)


def test_force_is_the_envelope_derivative():
    # F from the multiplier of eq. (20) equals -df*/dh by central differences of the optimum
    d = preset("table1-a60")
    res = solve(d, 50.0, eps=0.1)
    dh = 1e-4
    fp = solve(d, 50.0, res.h_mm + dh, x0=res.joints).f
    fm = solve(d, 50.0, res.h_mm - dh, x0=res.joints).f
    assert res.force_n == pytest.approx(-(fp - fm) / (2 * dh), rel=1e-5)


def test_bending_free_rubber_free_force_is_linear_in_pressure():
    d = paper_design(3.0, 90.0, fiber_bending=False)
    a, b = solve(d, 1.0, eps=0.1), solve(d, 137.0, eps=0.1)
    assert b.force_n == pytest.approx(137.0 * a.force_n, rel=1e-8)
    np.testing.assert_allclose(a.joints, b.joints, atol=1e-7)


def test_force_changes_sign_at_max_contraction():
    d = preset("table1-a90")
    m = solve(d, 50.0)
    assert m.success and m.max_contraction and m.force_n == 0.0
    before = solve(d, 50.0, m.h_mm + 0.05, x0=m.joints)
    after = solve(d, 50.0, m.h_mm - 0.05, x0=m.joints)
    assert before.force_n > 0 > after.force_n  # beyond eps_max the bladder resists
    assert before.f < m.f and after.f < m.f  # the free-height optimum is the largest f


def test_result_is_a_certified_local_maximum():
    r = solve(preset("table1-a120"), 50.0, eps=0.1, options={"eig": True})
    assert r.success and r.second_order
    assert r.tangent_max_eig < 0
    assert r.stationarity < 1e-8 and r.constraint_residual < 1e-9
    links = np.linalg.norm(np.diff(r.joints, axis=0), axis=1)
    np.testing.assert_allclose(links, preset("table1-a120").link_mm, rtol=1e-9)


def test_answer_independent_of_start_and_tolerance():
    d = preset("table1-a60")
    base = solve(d, 50.0, eps=0.12)
    rng = np.random.default_rng(1)
    moved = base.joints.copy()
    moved[1:-1] += rng.normal(scale=0.2, size=moved[1:-1].shape)
    other = solve(d, 50.0, eps=0.12, x0=moved)
    tight = solve(d, 50.0, eps=0.12, options={"tol": 1e-12, "ctol": 1e-13})
    for r in (other, tight):
        assert r.success
        assert r.force_n == pytest.approx(base.force_n, rel=1e-9)
        np.testing.assert_allclose(r.joints, base.joints, atol=1e-7)


def test_slsqp_baseline_agrees():
    d = preset("table1-a60")
    new = solve(d, 50.0)
    old = solve(d, 50.0, method="slsqp", options={"jac": "exact"})
    assert old.method == "slsqp" and old.success
    assert old.f == pytest.approx(new.f, rel=1e-9)
    assert old.eps == pytest.approx(new.eps, abs=1e-6)
    # the paper's recipe (finite-difference gradients), on a coarse chain to stay quick
    dc = d.with_(n_joints=10)
    fd = solve(dc, 50.0, eps=0.1, method="slsqp")
    assert fd.success
    assert fd.force_n == pytest.approx(solve(dc, 50.0, eps=0.1).force_n, rel=1e-4)


def test_non_convergence_is_reported_not_returned_as_answer():
    r = solve(preset("table1-a60"), 50.0, options={"maxiter": 1})
    assert not r.success and r.status == 1 and "iteration limit" in r.message
    with pytest.raises(ConvergenceError, match="did not converge") as ei:
        solve_or_raise(preset("table1-a60"), 50.0, options={"maxiter": 1})
    assert ei.value.result is not None


@pytest.mark.parametrize(
    "kw,needle",
    [
        ({"p_kpa": 0.0}, "p_kpa must be finite and > 0"),
        ({"p_kpa": float("nan")}, "p_kpa must be finite and > 0"),
        ({"p_kpa": 50.0, "eps": 0.0}, "eps must be in (0, 1)"),
        ({"p_kpa": 50.0, "eps": 1.5}, "eps must be in (0, 1)"),
        ({"p_kpa": 50.0, "h_mm": 50.0}, "h_mm must be in (0, h_max_mm = 50.0)"),
        ({"p_kpa": 50.0, "h_mm": 10.0, "eps": 0.1}, "not both"),
        ({"p_kpa": 50.0, "method": "bfgs"}, "unknown method 'bfgs'"),
        ({"p_kpa": 50.0, "x0": np.zeros((3, 3))}, "x0 must be a finite array of shape (30, 3)"),
    ],
)
def test_bad_input(kw, needle):
    import re

    with pytest.raises(ValueError, match=re.escape(needle)):
        solve(preset("table1-a60"), **kw)


def test_unknown_option_warns():
    with pytest.warns(UserWarning, match="unknown solver option 'tolerance'"):
        solve(preset("table1-a60"), 50.0, eps=0.1, options={"tolerance": 1})


def test_symmetry_is_not_imposed_saddle_is_left():
    # alpha = 0 with bending: the mirror-symmetric shape has a vertical middle link where the
    # elevation has a (smoothed) kink, and is a saddle of f; the solver must step off it to a
    # certified, mirror-asymmetric maximum
    d = paper_design(2.0, 0.0, t_mm=1.0)
    r = solve(d, 50.0, eps=0.012869, options={"eig": True})
    assert r.success and r.second_order and r.tangent_max_eig < 0
    P = r.joints
    rad = np.hypot(P[:, 0], P[:, 1])
    assert np.max(np.abs(rad - rad[::-1])) > 1e-4  # not mirror-symmetric about mid-height
    mid = np.diff(P, axis=0)[(d.n_joints - 1) // 2]
    assert abs(mid[0]) > 1e-3 * d.link_mm  # the middle link is tilted off vertical


def test_every_status_has_a_message_and_results_carry_the_enum():
    from hpam_core import Status
    from hpam_core.solver import STATUS_MESSAGES

    assert set(STATUS_MESSAGES) == set(Status)
    r = solve(preset("table1-a60"), 50.0, options={"maxiter": 1})
    assert r.status is Status.MAX_ITER and r.message == Status.MAX_ITER.message


@pytest.mark.parametrize("name,eps", [("table1-a60", None), ("table1-a120", None), ("table1-a90", 0.05)])
def test_long_chain_from_the_coarse_solution_finds_the_same_maximum(name, eps):
    # nested iteration (COARSE_N joints, resampled) against the generic start at N = 121
    from hpam_core.solver.problem import guess_h_min, initial_shape

    d = preset(name).with_(n_joints=121)
    nested = solve(d, 50.0, eps=eps)
    h = d.h_max_mm * (1 - eps) if eps else guess_h_min(d)
    generic = solve(d, 50.0, eps=eps, x0=initial_shape(d, h))
    assert nested.success and generic.success and nested.second_order
    assert nested.eps == pytest.approx(generic.eps, abs=1e-9)
    assert nested.force_n == pytest.approx(generic.force_n, rel=1e-7, abs=1e-9)
    np.testing.assert_allclose(nested.joints, generic.joints, atol=1e-5)


def test_resampled_chain_keeps_its_ends_and_nearly_its_link_length():
    from hpam_core.solver.problem import resample_chain

    d = preset("table1-a60")
    P = solve(d, 50.0).joints
    Q = resample_chain(P, 121)
    np.testing.assert_array_equal(Q[[0, -1]], P[[0, -1]])
    links = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    L = d.with_(n_joints=121).link_mm
    assert np.max(np.abs(links / L - 1)) < 1e-3
