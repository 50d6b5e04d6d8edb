"""Exact design sensitivities (implicit function theorem on the KKT system, issue 13)."""

import contextlib
import dataclasses
import math
import warnings

import numpy as np
import pytest

from hpam_core import PARAMETERS, MuscleDesign, paper_design, preset, sensitivities, solve
from hpam_core.derivatives.sensitivity import (
    DIFFERENCE_OPTIONS,
    REL_TOL,
    ZERO_TOL,
    agreement,
    difference_sensitivities,
    parameter_scale,
    tangents,
)
from hpam_core.model.design import OgdenMaterial
from hpam_core.model.energy import (
    DESIGN_TANGENT_FIELDS,
    constants_tangent,
    gradient_tangent,
    objective,
)


def _shape(d, seed=0):
    rng = np.random.default_rng(seed)
    P = d.relaxed_joints()
    P[:, 2] *= 0.85
    P[1:-1, :2] *= 1.15
    P[1:-1] += rng.normal(scale=0.3, size=P[1:-1].shape)
    return P


def _with(d, name, v):
    if name == "ogden_scale":
        return d.with_(ogden=OgdenMaterial(tuple(m * v for m in d.ogden.mu_mpa), d.ogden.alpha))
    return d.with_(**{name: v})


SMALL = [
    preset("table1-a60").with_(n_joints=9),
    preset("table1-a120").with_(n_joints=8, stretch="paper"),
    MuscleDesign(alpha_deg=150.0, n_joints=10, r_mm=10, h_max_mm=5),
]


@pytest.mark.parametrize("d", SMALL, ids=lambda d: f"a{d.alpha_deg:g}-{d.stretch}")
@pytest.mark.parametrize("name", DESIGN_TANGENT_FIELDS)
def test_gradient_tangent_is_the_derivative_of_the_gradient(d, name):
    P = _shape(d)
    exact = gradient_tangent(P, d, 0.05, 0.0, constants_tangent(d, name))
    v0 = 1.0 if name == "ogden_scale" else getattr(d, name)
    h = 1e-2 if name == "alpha_deg" else 1e-4 * v0

    def grad(v):
        return objective(P, _with(d, name, v), 0.05, 1)[1]

    d1 = (grad(v0 + h) - grad(v0 - h)) / (2 * h)
    d2 = (grad(v0 + h / 2) - grad(v0 - h / 2)) / h
    fd = (4 * d2 - d1) / 3
    assert np.max(np.abs(exact - fd)) <= 1e-7 * np.max(np.abs(fd))


def test_gradient_tangent_at_t0_is_the_one_sided_rubber_gradient():
    d = SMALL[0].with_(t_mm=0.0)
    P = _shape(d)
    per_mm = objective(P, d.with_(t_mm=1.0), 0.0, 1)[1] - objective(P, d, 0.0, 1)[1]
    exact = gradient_tangent(P, d, 0.0, 0.0, constants_tangent(d, "t_mm"))
    np.testing.assert_allclose(exact, per_mm, rtol=1e-12, atol=1e-15)


def test_pressure_tangent_is_the_volume_gradient():
    d = SMALL[0]
    P = _shape(d)
    g0 = objective(P, d.with_(t_mm=0.0, fiber_bending=False), 1.0, 1)[1]
    np.testing.assert_allclose(gradient_tangent(P, d, 0.05, dp_mpa=1.0), g0, rtol=1e-14)


CASES = [
    ("table1-a60", preset("table1-a60")),
    ("t0-no-bending", paper_design(2.0, 60.0, fiber_bending=False)),  # t = 0: one-sided
    ("alpha0", MuscleDesign(alpha_deg=0.0)),  # alpha = 0: one-sided, derivative 0
]


@pytest.mark.parametrize("eps", [None, 0.1], ids=["free", "fixed"])
@pytest.mark.parametrize("d", [c[1] for c in CASES], ids=[c[0] for c in CASES])
def test_sensitivities_match_differences_of_the_solver(d, eps):
    res = solve(d, 50.0, eps=eps, options=DIFFERENCE_OPTIONS)
    assert res.success
    exact = sensitivities(res, d)
    assert list(exact) == list(PARAMETERS)
    fd = difference_sensitivities(res, d)
    value = res.eps if eps is None else res.force_n
    for name in PARAMETERS:
        zero, err = agreement(exact[name], fd[name], value, parameter_scale(d, 50.0, name))
        assert err <= (ZERO_TOL if zero else REL_TOL), (name, exact[name], fd[name])


def test_h_max_held_at_eps_or_at_height():
    """At fixed eps the lid moves with h_max by (1 - eps): the two holds differ by that much
    of dF/dh."""
    d = preset("table1-a90")
    res = solve(d, 50.0, eps=0.1, options=DIFFERENCE_OPTIONS)
    at_eps = sensitivities(res, d)
    at_h = sensitivities(res, d, hold="h_mm")
    h = 1e-3

    def force(hh):
        return solve(d, 50.0, hh, x0=res.joints, options=DIFFERENCE_OPTIONS).force_n

    dF_dh = (force(res.h_mm + h) - force(res.h_mm - h)) / (2 * h)
    assert at_eps["h_max_mm"] - at_h["h_max_mm"] == pytest.approx(0.9 * dF_dh, rel=1e-6)
    for name in PARAMETERS:
        if name != "h_max_mm":
            assert at_eps[name] == at_h[name]


@pytest.mark.parametrize("eps", [None, 0.15], ids=["free", "fixed"])
def test_scaling_laws_hold_exactly(eps):
    """f is homogeneous of degree 3 in the lengths (r, h_max, t, d) and of degree 1 in the
    stiffnesses (p, Ogden moduli, E): eps is invariant under both, F (at fixed eps) scales as
    length^2 and stiffness^1. Euler's theorem then ties the derivatives together."""
    d = preset("table1-a120")
    res = solve(d, 50.0, eps=eps, options=DIFFERENCE_OPTIONS)
    s = sensitivities(res, d)
    length = (d.r_mm * s["r_mm"] + d.h_max_mm * s["h_max_mm"] + d.t_mm * s["t_mm"]
              + d.fiber_diameter_mm * s["fiber_diameter_mm"])
    stiff = 50.0 * s["p_kpa"] + s["ogden_scale"] + d.fiber_modulus_mpa * s["fiber_modulus_mpa"]
    if eps is None:
        big = max(abs(d.r_mm * s["r_mm"]), abs(d.h_max_mm * s["h_max_mm"]))
        assert abs(length) <= 1e-12 * big
        assert abs(stiff) <= 1e-12 * abs(50.0 * s["p_kpa"])
    else:
        assert length == pytest.approx(2.0 * res.force_n, rel=1e-12)
        assert stiff == pytest.approx(res.force_n, rel=1e-12)


def test_linear_entries_are_tied():
    """t and the Ogden scale enter only as their product; E and d only as E d^4."""
    d = preset("table1-a60")
    s = sensitivities(solve(d, 50.0, eps=0.2), d)
    assert s["ogden_scale"] == pytest.approx(d.t_mm * s["t_mm"], rel=1e-12)
    assert d.fiber_diameter_mm * s["fiber_diameter_mm"] == pytest.approx(
        4.0 * d.fiber_modulus_mpa * s["fiber_modulus_mpa"], rel=1e-12)


def test_bending_free_rubber_free_force_is_linear_in_pressure():
    d = paper_design(4.0, 90.0, fiber_bending=False)
    res = solve(d, 30.0, eps=0.2)
    s = sensitivities(res, d)
    assert s["p_kpa"] == pytest.approx(res.force_n / 30.0, rel=1e-10)
    assert s["ogden_scale"] == s["fiber_modulus_mpa"] == s["fiber_diameter_mm"] == 0.0
    free = sensitivities(solve(d, 30.0), d)
    assert abs(free["p_kpa"]) <= 1e-12


def test_joint_tangents_keep_the_link_lengths():
    """The shape response keeps every link at the length L: d|d_k| = dL."""
    d = preset("table1-a90")
    res = solve(d, 50.0)
    t = tangents(res, d)
    D = np.diff(res.joints, axis=0)
    for i, name in enumerate(t.names):
        dD = np.diff(t.joints[i], axis=0)
        dlen = np.einsum("ij,ij->i", D, dD) / d.link_mm
        dL = 0.0 if name == "p_kpa" else constants_tangent(d, name).link
        np.testing.assert_allclose(dlen, dL, atol=1e-9 * max(abs(dL), 1e-3))


def test_bad_input():
    d = preset("table1-a60")
    res = solve(d, 50.0, eps=0.1)
    with pytest.raises(ValueError, match="hold"):
        sensitivities(res, d, hold="p")
    with pytest.raises(ValueError, match="MuscleDesign"):
        sensitivities(res, "table1-a60")
    with pytest.raises(ValueError, match="differs"):
        sensitivities(res, d.with_(r_mm=24.0))
    bare = dataclasses.replace(res, design=None)  # a result that does not carry its design
    with pytest.raises(ValueError, match="pass design"):
        sensitivities(bare)
    with pytest.raises(ValueError, match="N = 20"):
        sensitivities(bare, d.with_(n_joints=20))
    with pytest.raises(ValueError, match="lids"):
        sensitivities(bare, d.with_(r_mm=24.0))
    assert sensitivities(bare, d) == sensitivities(res) == sensitivities(res, d)
    bad = solve(d, 50.0, eps=0.1, options={"maxiter": 1})
    assert not bad.success
    with pytest.raises(ValueError, match="converged"):
        sensitivities(bad, d)
    assert math.isfinite(sensitivities(res, d)["r_mm"])


def _held_resolve(design, p_kpa, h_mm, P0, active):
    """Newton on the KKT equations with the azimuth bounds ``active`` held (a reference the
    solver cannot give: warm-started, it leaves the bound for another maximum)."""
    import scipy.linalg as sla

    from hpam_core.solver.kkt import kkt_point
    from hpam_core.solver.problem import ChainProblem

    prob = ChainProblem(design, p_kpa, h_mm)
    prob.active[:] = list(active)
    x = prob.pack(P0)
    for _ in range(30):
        P = prob.joints(x)
        pt = kkt_point(prob, P)
        n, m = pt.J.shape[1], pt.J.shape[0]
        K = np.block([[pt.W, pt.J.T], [pt.J, np.zeros((m, m))]])
        r = np.concatenate([pt.G[prob.cols] + pt.J.T @ pt.lam, prob.cons(P)[0]])
        dx = sla.solve(K, -r)[:n]
        x = x + dx
        if np.max(np.abs(dx)) <= 1e-15 * design.h_max_mm:
            break
    P = prob.joints(x)
    pt = kkt_point(prob, P)
    assert pt.stat < 1e-12 and pt.cres < 1e-12
    if h_mm is None:
        return 1.0 - P[-1, 2] / design.h_max_mm
    return prob.force(pt.G, pt.lam, P)


def test_held_azimuth_bound_terms_match_differences_of_the_held_kkt_solution():
    """Results with links held on the bound theta = alpha + pi, whose direction turns with alpha
    (the bound terms of the tangent system). Which such result the solver returns depends on its
    path, so the first of a few candidates that holds one is taken."""
    candidates = [
        (paper_design(5.0, 179.0, t_mm=0.5, fiber_bending=False), None),  # t <= 10 r cos(a/2)
        (paper_design(5.0, 170.0, t_mm=1.0), 0.05),
        (paper_design(5.0, 179.0, fiber_bending=False), 0.05),
        (paper_design(5.0, 179.0, fiber_bending=False), None),
    ]
    for d, eps in candidates:
        res = solve(d, 50.0, eps=eps, options=DIFFERENCE_OPTIONS)
        if res.success and any(side == 1 for _, side in res.active_bounds):
            break
    else:
        pytest.fail("no candidate holds a theta = alpha + pi bound any more: pick new ones")
    t = tangents(res)
    assert t.active == res.active_bounds
    exact = dict(zip(t.names, t.output))
    names = ["alpha_deg", "r_mm", "h_max_mm", "p_kpa"]

    def answer(dd, p):
        h = None if eps is None else dd.h_max_mm * (1.0 - res.eps)
        return _held_resolve(dd, p, h, res.joints, t.active)

    fd = difference_sensitivities(res, names=names, expected=exact, answer=answer)
    for name in names:
        assert exact[name] == pytest.approx(fd[name], rel=REL_TOL), name


@pytest.mark.parametrize("d,eps", [
    (preset("table1-a60"), None),
    (preset("table1-a120"), 0.1),
    (MuscleDesign(alpha_deg=0.0), 0.1),  # planar
    (paper_design(5.0, 179.0, t_mm=0.5, fiber_bending=False), None),  # may hold bounds
    (paper_design(3.0, 90.0, n_joints=91), None),  # a long chain
], ids=["a60-free", "a120-fixed", "a0-fixed", "a179-free", "N91-free"])
def test_banded_and_dense_tangent_systems_agree(d, eps):
    res = solve(d, 50.0, eps=eps)
    b = tangents(res, linalg="banded")
    a = tangents(res, linalg="dense")
    np.testing.assert_allclose(b.output, a.output, rtol=1e-9, atol=1e-12 * abs(
        res.eps if eps is None else res.force_n))
    np.testing.assert_allclose(b.joints, a.joints, rtol=0, atol=1e-9 * np.max(np.abs(a.joints)))
    with pytest.raises(ValueError, match="linalg"):
        tangents(res, linalg="lu")


def test_no_contraction_has_zero_sensitivities():
    from hpam_core import Status, max_contraction

    res = max_contraction(preset("table1-a60"), 1e-4)
    assert res.status == Status.NO_CONTRACTION and res.eps == 0.0
    assert set(sensitivities(res).values()) == {0.0}


@pytest.mark.parametrize("d", SMALL + [SMALL[0].with_(t_mm=0.0), MuscleDesign(alpha_deg=0.0,
                                                                           n_joints=7)],
                         ids=["a60", "a120-paper", "a150", "t0", "a0"])
def test_batched_gradient_tangents_match_one_at_a_time(d):
    from hpam_core.model.energy import gradient_tangents

    P = _shape(d)
    dks = [None] + [constants_tangent(d, n) for n in DESIGN_TANGENT_FIELDS]
    dps = np.r_[1e-3, np.zeros(len(DESIGN_TANGENT_FIELDS))]
    batch = gradient_tangents(P, d, 0.05, dps, dks)
    for i, (dp, dk) in enumerate(zip(dps, dks)):
        one = gradient_tangent(P, d, 0.05, dp, dk)
        np.testing.assert_allclose(batch[i], one, rtol=1e-12, atol=1e-14 * np.max(np.abs(one)))




@pytest.mark.parametrize("eps", [0.0, pytest.param(0.1, marks=pytest.mark.slow), None],
                         ids=["rest", "fixed", "free"])
def test_compliant_fiber_sensitivities_match_richardson_differences(eps):
    """Elastic fibers (ModelSpec with LinearElastic): the link rows c - D lam = 0 with
    D = L / (N_f E A) add -D to the KKT matrix and -(dD/dtheta) lam to the right-hand side; at
    the relaxed height (eps = 0, the paper's 184 N point) as elsewhere, every derivative agrees
    with Richardson-extrapolated central differences of the compliant solver to 1e-6. The
    differences solve the result's own model: on main they solved the inextensible one unless
    the deprecated option fiber_compliance was given again (and then warned at every solve)."""
    from hpam_core import ModelSpec
    from hpam_core.model.fiber import LinearElastic

    d = preset("table1-a60").with_(n_joints=16)
    with pytest.warns(UserWarning, match="exceeds the NiTi strength") if eps == 0.0 else \
            contextlib.nullcontext():  # 50 kPa at rest: the fibers above their strength
        res = solve(ModelSpec(d, LinearElastic()), 50.0, eps=eps, options=DIFFERENCE_OPTIONS)
    assert res.success and res.fiber_compliance
    exact = sensitivities(res)
    with warnings.catch_warnings():
        # the differences around the rest point are over the strength too (as the solve)
        warnings.filterwarnings("ignore", "fiber stress .* exceeds", UserWarning)
        warnings.simplefilter("error", DeprecationWarning)  # no deprecated option anywhere
        fd = difference_sensitivities(res, expected=exact)
    value = res.eps if eps is None else res.force_n
    for name in PARAMETERS:
        zero, err = agreement(exact[name], fd[name], value, parameter_scale(d, 50.0, name))
        assert err <= (ZERO_TOL if zero else REL_TOL), (name, exact[name], fd[name])
    # the fibers' modulus now sets the stretch: its derivative is far above the bending-only one
    plain = sensitivities(solve(d, 50.0, eps=0.1)) if eps == 0.1 else None
    if plain is not None:
        assert exact["fiber_modulus_mpa"] > 10.0 * abs(plain["fiber_modulus_mpa"])
