"""The branch from rest (issue 13's failure classes): low pressure, mis-branched maxima, long
symmetry-breaking chains. Each test asserts physics: F >= 0 below eps_max, F's sign change at
eps_max, f above the relaxed value along the branch, second-order conditions."""

import numpy as np
import pytest

from hpam_core import MuscleDesign, Status, preset, solve, sweep
from hpam_core.continuation.branch import (
    EPS_RESOLVED,
    max_contraction,
    relaxed_objective,
    rest_branch_max,
    solve_by_pressure,
)
from hpam_core.model.design import paper_design
from hpam_core.model.energy import volume


def test_pressure_too_low_to_contract_is_reported_not_failed():
    # 1e-6 kPa against 1 mm of rubber and bending fibers: eps_max ~ (p / stiffness)^2 << 1e-6.
    # The free-height solve alone lands on a rubber-buckled maximum (eps 1.6 %, F < 0 from rest).
    d = preset("table1-a60")
    s = sweep(d, 1e-6, 8)
    m = s.max_result
    assert m.success and m.status == Status.NO_CONTRACTION and "no measurable" in m.message
    assert s.eps_max == 0.0 and m.eps == 0.0 and m.force_n == 0.0
    assert np.all(s.force_n == 0.0) and np.all(s.eps == 0.0)
    assert m.volume_mm3 == pytest.approx(float(volume(d.relaxed_joints())))
    # the reason, measured: on the branch from rest F <= 0 already at EPS_RESOLVED
    assert solve(d, 1e-6, eps=EPS_RESOLVED).force_n <= 0.0


def test_low_pressure_maximum_is_the_first_zero_of_force_from_rest():
    # r = 10, h/r = 20, t = 2 at 0.1 kPa: a second branch crosses the one from rest; the cold
    # free-height solve finds its maximum (eps 3.9e-4, F < 0 on the grid below it)
    d = paper_design(20, 60, t_mm=2.0)
    s = sweep(d, 0.1, 8)
    assert s.max_result.success and s.max_result.status == Status.CONVERGED
    assert s.eps_max < 3.5e-4
    assert np.all(s.force_n >= 0.0) and np.all(s.force_n[:-1] > 0.0)
    # just beyond eps_max, continuing from the maximum's shape, the force has turned negative
    h = d.h_max_mm * (1.0 - 1.05 * s.eps_max)
    beyond = solve(d, 0.1, h, x0=s.max_result.joints)
    assert beyond.success and beyond.force_n < 0.0
    # f* rose from rest along the branch
    assert s.max_result.f > relaxed_objective(d, 0.1)


def test_rest_branch_continuation_agrees_with_the_direct_solve():
    d = preset("table1-a90")
    direct = solve(d, 20.0)
    walked = rest_branch_max(d, 20.0)
    assert direct.success and walked.success
    assert walked.eps == pytest.approx(direct.eps, abs=1e-9)
    assert max_contraction(d, 20.0).eps == pytest.approx(direct.eps, abs=1e-9)


@pytest.mark.parametrize("n", [45, 60])
def test_symmetry_breaking_chain_converges_at_many_joints(n):
    # r = 10, h_max = 30, alpha = 150, t = 0, no bending: the symmetric shape loses stability
    # and the maximum is asymmetric; it hit the iteration limit at N = 60 (issue 13)
    d = MuscleDesign(r_mm=10, h_max_mm=30, alpha_deg=150, t_mm=0, fiber_bending=False,
                     n_joints=n)
    free = solve(d, 50.0, options={"eig": True})
    assert free.success and free.second_order and free.tangent_max_eig < 0
    assert 0.340943 < free.eps < 0.3440  # N = 30 gives 0.340943; converging as N^-2
    fixed = solve(d, 50.0, eps=0.16, options={"eig": True})
    assert fixed.success and fixed.second_order
    assert fixed.force_n == pytest.approx(14.93, rel=2e-3)


@pytest.mark.parametrize(
    "design,p_kpa",
    [
        # tiny, nearly planar (alpha 3.5 deg): round-off floor of the stationarity at 2e-9
        (MuscleDesign(r_mm=2.0544, h_max_mm=3.2615, alpha_deg=3.471, t_mm=1.0), 1.602),
        (MuscleDesign(r_mm=3.5697, h_max_mm=2.6675, alpha_deg=8.048, t_mm=0.5), 3.016),
        # a 3-joint chain (one free joint) with the paper's stretch: a second branch's F > 0
        (MuscleDesign(r_mm=4.4968, h_max_mm=38.103, alpha_deg=169.05, t_mm=1.0, n_joints=3,
                      stretch="paper"), 1.277),
    ],
    ids=["tiny-planar", "tiny-a8", "three-joints"],
)
def test_fuzz_failures_sweep_from_rest_with_nonnegative_force(design, p_kpa):
    s = sweep(design, p_kpa, 8)
    m = s.max_result
    assert m.success and m.status == Status.CONVERGED and 0.0 < s.eps_max < 0.01
    assert np.all(s.force_n >= 0.0) and np.all(s.force_n[:-1] > 0.0)
    assert m.f > relaxed_objective(design, p_kpa)
    # the force changes sign at eps_max, continuing from the maximum's shape
    beyond = solve(design, p_kpa, design.h_max_mm * (1.0 - 1.1 * s.eps_max), x0=m.joints)
    assert beyond.success and beyond.force_n < 0.0


def test_pressure_continuation_decides_a_probe_newton_cannot_solve_cold():
    # a short wide planar muscle (h/r = 0.2, alpha = 0), rubber only, 1e-6 kPa: no fixed-height
    # solve converges cold; at 1e-5 kPa it does (F > 0), carried down to 1e-6 kPa F < 0
    d = MuscleDesign(r_mm=10.0, h_max_mm=2.0, alpha_deg=0.0, t_mm=1.0, fiber_bending=False)
    h = d.h_max_mm * (1.0 - EPS_RESOLVED)
    r = solve_by_pressure(d, 1e-6, h)
    assert r is not None and r.success and r.p_kpa == pytest.approx(1e-6) and r.force_n < 0.0
    m = max_contraction(d, 1e-6)
    assert m.success and m.status == Status.NO_CONTRACTION and m.eps == 0.0


def test_warm_options_cap_only_long_newton_chains():
    from hpam_core.continuation.branch import WARM_MAXITER, warm_options

    long, short = preset("table1-a60").with_(n_joints=100), preset("table1-a60")
    assert warm_options(long, None, "newton") == {"maxiter": WARM_MAXITER}
    assert warm_options(long, {"tol": 1e-10, "maxiter": 7}, "newton") == {"tol": 1e-10,
                                                                           "maxiter": 7}
    opts = {"eig": True}
    assert warm_options(short, opts, "newton") is opts
    assert warm_options(long, opts, "slsqp") is opts
    assert opts == {"eig": True}  # the caller's dict is not modified


def test_warm_start_off_its_basin_falls_back_to_the_cold_branch():
    # Table 1 alpha = 120 at 5 kPa, N = 500, the sweep's second height from the first one's
    # shape: uncapped, 188 shifted steps reach a maximum of f below the branch's (another
    # branch: F 17.8 N instead of 16.9 N, which N = 241 gives); capped at WARM_MAXITER, the
    # solve falls back to the nested cold start, which is on the branch
    from hpam_core.continuation.branch import WARM_MAXITER, solve_fixed

    d = preset("table1-a120").with_(n_joints=500)
    eps_max = solve(d, 5.0).eps  # 0.18001
    h1, h2 = d.h_max_mm * (1 - eps_max / 8), d.h_max_mm * (1 - eps_max / 4)
    x0 = solve(d, 5.0, h1).joints
    cold = solve(d, 5.0, h2)
    capped = solve_fixed(d, 5.0, h2, x0)
    assert cold.success and capped.success and capped.nit < WARM_MAXITER
    assert capped.f == pytest.approx(cold.f, rel=1e-12)
    assert capped.force_n == pytest.approx(cold.force_n, rel=1e-9)
    ref = solve(d.with_(n_joints=241), 5.0, h2)
    assert capped.force_n == pytest.approx(ref.force_n, rel=2e-3)  # smooth in N
    jump = solve(d, 5.0, h2, x0=x0)  # uncapped
    assert jump.success and jump.nit > WARM_MAXITER
    assert jump.f < cold.f and abs(jump.force_n - ref.force_n) > 0.02 * ref.force_n


def test_long_chain_near_its_round_off_floor_converges_by_the_dense_end_game():
    # h/r = 0.2, alpha = 0, t = 1 mm at 1e-6 kPa, N = 100: the branch walk's probe is decided by
    # pressure continuation, whose last solves start near an uncertified maximum; the shifted
    # step alone stalled there (stationarity 1e-7-1e-4, 200 iterations) and the sweep raised.
    # Below SHIFTED_STEP_MIN_STAT the dense step finishes: no contraction, as at N = 30.
    d = MuscleDesign(r_mm=10.0, h_max_mm=2.0, alpha_deg=0.0, t_mm=1.0, n_joints=100,
                     fiber_bending=False)
    s = sweep(d, 1e-6, 4)
    assert s.max_result.status == Status.NO_CONTRACTION
    assert s.eps_max == 0.0 and np.all(s.force_n == 0.0)
    assert rest_branch_max(d.with_(n_joints=30), 1e-6).status == Status.NO_CONTRACTION


# ---- issue 24: the hidden grid's failures (r = 10 mm, N = 30, bending on) ---------------------

@pytest.mark.parametrize("h_over_r, alpha, t_mm, p_kpa, eps_max", [
    # max_contraction raised "branch from rest not found": the F <= 0 end of the walk's bracket
    # was a jump; the free-height maximum beyond it is reached with F > 0 all the way
    (8.0, 175.0, 0.5, 0.1, 0.0121628),
    # the free-height solve from the walk's last F > 0 point (eps 0.001) did not converge; the
    # heights past the crossing fail, so the bracket's top comes down to it (eps 0.0018)
    (20.0, 10.0, 0.5, 0.1, 0.0018002),
    # the free-height maximum (eps 0.0717) lay on another branch: the fixed height at half its
    # stroke had F < 0; the branch from rest stops at 0.0064
    (25.0, 37.0, 6.0, 3.0, 0.0064215),
    # the half-stroke fixed-height solve failed cold (MAX_ITER, F < 0): continued from rest
    (25.0, 178.0, 0.0, 0.03, 0.5318712),
    (25.0, 178.0, 1.5, 3.0, 0.0217178),
])
def test_hidden_failures_max_contraction_and_half_stroke_pull(h_over_r, alpha, t_mm, p_kpa,
                                                              eps_max):
    d = paper_design(h_over_r, alpha, t_mm=t_mm)
    mc = max_contraction(d, p_kpa)
    # (near rest, branches of nearly equal f cross: h/r 20 lands within 1 % of 0.0018 by path)
    assert mc.success and mc.eps == pytest.approx(eps_max, rel=1e-2)
    r = solve(d, p_kpa, eps=0.5 * mc.eps)  # cold, as a user asks for it
    assert r.success and r.force_n > 0.0
    if h_over_r < 20:  # the branch from rest pulls all the way to eps_max (a sweep, ~1 s)
        s = sweep(d, p_kpa, 6)
        assert s.eps_max == pytest.approx(mc.eps, rel=1e-2) and np.all(s.force_n[:-1] > 0.0)


@pytest.mark.slow  # ~16 s CPU (its walk from rest at N = 200)
def test_hidden_failure_long_chain_max_contraction_and_half_stroke():
    """h/r 2.5, alpha 178, t 1.5 mm, 3 kPa at N = 200 ("branch from rest not found"): the
    walk's failing steps are halved and a Newton run that hits its iteration limit is restarted
    (its trust factor had shrunk to a crawl); N = 30 gives 0.2123 (the hourglass drifts with N)."""
    d = paper_design(2.5, 178.0, t_mm=1.5, n_joints=200)
    mc = max_contraction(d, 3.0)
    assert mc.success and 0.20 < mc.eps < 0.23
    r = solve(d, 3.0, eps=0.5 * mc.eps)
    assert r.success and r.force_n > 0.0
