"""The banded KKT algebra (solver/banded.py) against the dense reference, piece by piece."""

import numpy as np
import pytest

from hpam_core import paper_design, preset, solve
from hpam_core.model.energy import HESS_KD, objective
from hpam_core.solver.banded import BandedLinalg
from hpam_core.solver.kkt import DenseLinalg
from hpam_core.solver.problem import ChainProblem

DESIGNS = [
    ("a60 fixed h", preset("table1-a60"), 0.1),
    ("a120 free h", preset("table1-a120"), None),
    ("planar free h, no bending, t = 1", paper_design(2.0, 0.0, t_mm=1.0, fiber_bending=False),
     None),
]


def _dense_from_band(B):
    n = B.shape[-1]
    A = np.zeros((n, n))
    for k in range(B.shape[0]):
        i = np.arange(k, n)
        A[i, i - k] = A[i - k, i] = B[k, : n - k]
    return A


@pytest.mark.parametrize("name,design,eps", DESIGNS)
def test_banded_hessian_is_the_dense_one(name, design, eps):
    P = solve(design, 50.0, eps=eps).joints
    _, g, H = objective(P, design, 0.05, 2)
    _, gb, B = objective(P, design, 0.05, 2, banded=True)
    assert B.shape == (HESS_KD + 1, 3 * design.n_joints)
    np.testing.assert_array_equal(g, gb)
    np.testing.assert_allclose(_dense_from_band(B), H, rtol=0, atol=1e-13 * np.abs(H).max())
    # nothing outside the band, and a batch gives the same bands
    assert np.all(np.triu(H, HESS_KD + 1) == 0)
    _, _, Bb = objective(np.stack([P, P]), design, np.array([0.05, 0.05]), 2, banded=True)
    np.testing.assert_array_equal(Bb[1], B)


@pytest.mark.parametrize("active", [[], [(3, 0), (7, 1)]])
@pytest.mark.parametrize("name,design,eps", DESIGNS)
def test_banded_kkt_pieces_match_the_dense_ones(name, design, eps, active):
    if active and design.alpha_deg == 0.0:
        pytest.skip("alpha = 0 has no y variables: its bounds (16) hold by construction")
    h = None if eps is None else design.h_max_mm * (1 - eps)
    P = solve(design, 50.0, eps=eps).joints.copy()
    P[1:-1] += 1e-3 * np.random.default_rng(1).normal(size=P[1:-1].shape)  # off the solution
    prob = ChainProblem(design, 50.0, h)
    prob.active[:] = active
    bl, dl = BandedLinalg(), DenseLinalg()
    _, Gp, H = objective(P, design, prob.p_mpa, 2)
    _, _, B = objective(P, design, prob.p_mpa, 2, banded=True)
    G = -Gp.ravel()
    fd, fb = dl.first_order(prob, P, G), bl.first_order(prob, P, G)
    np.testing.assert_allclose(fb.J.dense(), fd.J, atol=1e-15)
    np.testing.assert_allclose(fb.c, fd.c, atol=1e-15)
    np.testing.assert_allclose(fb.lam, fd.lam, rtol=1e-9, atol=1e-12 * fd.gscale)
    assert fb.stat == pytest.approx(fd.stat, rel=1e-6, abs=1e-13)
    Wd = dl.lagrangian_hessian(prob, -H, fd.lam)
    Wb = bl.lagrangian_hessian(prob, -B, fd.lam)
    np.testing.assert_allclose(Wb.dense(), Wd, atol=1e-12 * np.abs(Wd).max())
    cd, cb = dl.certify(prob, Wd, fd), bl.certify(prob, Wb, fb)
    assert (cd is None) == (cb is None)
    ct = fd.c + 1e-4
    np.testing.assert_allclose(bl.correction(prob, fb, ct), dl.correction(prob, fd, ct),
                               atol=1e-12)
    if cd is not None:
        Gx = G[prob.cols]
        (db, lb), (dd, ld) = bl.newton_step(prob, cb, fb, Gx), dl.newton_step(prob, cd, fd, Gx)
        np.testing.assert_allclose(db, dd, rtol=1e-7, atol=1e-9 * np.abs(dd).max())
        np.testing.assert_allclose(lb, ld, rtol=1e-7, atol=1e-9 * np.abs(ld).max())
        # the step solves the KKT conditions: J d = -c and W d + grad g + J^T l = 0 (the
        # certificate's rho J^T J term vanishes on J d = -c)
        np.testing.assert_allclose(fd.J @ db, -fd.c, atol=1e-10)
        np.testing.assert_allclose(Wd @ dd + Gx + fd.J.T @ ld, 0.0,
                                   atol=1e-8 * np.abs(Gx).max())


@pytest.mark.parametrize("name,design,eps", DESIGNS)
def test_banded_and_dense_newton_find_the_same_equilibrium(name, design, eps):
    rb = solve(design, 20.0, eps=eps, options={"eig": True})
    rd = solve(design, 20.0, eps=eps, options={"linalg": "dense", "eig": True})
    assert rb.success and rd.success
    assert rb.eps == pytest.approx(rd.eps, abs=1e-12)
    assert rb.force_n == pytest.approx(rd.force_n, rel=1e-9, abs=1e-12)
    assert rb.tangent_max_eig == pytest.approx(rd.tangent_max_eig, rel=1e-6)


def test_unknown_linalg_is_refused():
    with pytest.raises(ValueError, match="linalg"):
        solve(preset("table1-a60"), 50.0, options={"linalg": "sparse"})


@pytest.mark.parametrize("active", [[], [(3, 0), (7, 1)]])
@pytest.mark.parametrize("name,design,eps", DESIGNS)
def test_banded_tangent_eigenvalue_is_the_dense_one(name, design, eps, active):
    # Lanczos on banded KKT solves against the dense QR + eigvalsh of Z^T W Z, at a solution
    # (W positive definite on null(J)), with and without held bounds
    if active and design.alpha_deg == 0.0:
        pytest.skip("alpha = 0 has no y variables: its bounds (16) hold by construction")
    from hpam_core.solver.banded import tangent_max_eig_banded
    from hpam_core.solver.kkt import tangent_max_eig

    h = None if eps is None else design.h_max_mm * (1 - eps)
    P = solve(design, 50.0, eps=eps).joints
    prob = ChainProblem(design, 50.0, h)
    prob.active[:] = active
    _, Gp, H = objective(P, design, 0.05, 2)
    _, _, B = objective(P, design, 0.05, 2, banded=True)
    bl, dl = BandedLinalg(), DenseLinalg()
    G = -Gp.ravel()
    fb, fd = bl.first_order(prob, P, G), dl.first_order(prob, P, G)
    Wb = bl.lagrangian_hessian(prob, -B, fd.lam)
    Wd = dl.lagrangian_hessian(prob, -H, fd.lam)
    assert bl.certify(prob, Wb, fb) is not None
    dense_eig = tangent_max_eig(Wd, fd.J)
    assert dense_eig < 0.0
    assert tangent_max_eig_banded(prob, Wb, fb.J.vals) == pytest.approx(dense_eig, rel=1e-8)


def _indefinite_point():
    """A long planar chain (N = 80) at its generic start, free height: W is indefinite on
    null(J) there (the case of the shifted step), with the banded and dense KKT pieces."""
    from hpam_core import MuscleDesign
    from hpam_core.solver.problem import guess_h_min, initial_shape

    d = MuscleDesign(r_mm=10.0, h_max_mm=300.0, alpha_deg=0.0, t_mm=1.0, n_joints=80,
                     fiber_bending=False)
    prob = ChainProblem(d, 10.0, None)
    P = initial_shape(d, guess_h_min(d))
    _, Gp, H = objective(P, d, prob.p_mpa, 2)
    _, _, B = objective(P, d, prob.p_mpa, 2, banded=True)
    G = -Gp.ravel()
    bl, dl = BandedLinalg(), DenseLinalg()
    fb, fd = bl.first_order(prob, P, G), dl.first_order(prob, P, G)
    Wb = bl.lagrangian_hessian(prob, -B, fb.lam)
    Wd = dl.lagrangian_hessian(prob, -H, fd.lam)
    assert bl.certify(prob, Wb, fb) is None  # indefinite on null(J)
    return prob, G[prob.cols], bl, fb, fd, Wb, Wd


def test_definite_shift_brackets_the_most_negative_tangent_curvature():
    # the band Cholesky bracket against the dense eigenvalues of Z^T W Z (Z: an orthonormal
    # basis of null(J) from a complete QR)
    from hpam_core.solver.banded import definite_shift
    from hpam_core.solver.options import SHIFT_RATIO

    prob, _, _, fb, fd, Wb, Wd = _indefinite_point()
    Q, _ = np.linalg.qr(fd.J.T, mode="complete")
    Z = Q[:, prob.m:]
    lam_min = np.linalg.eigvalsh(Z.T @ Wd @ Z)[0]
    assert lam_min < 0.0
    tau = definite_shift(prob, Wb, fb.J.vals)[0]
    assert -lam_min <= tau <= SHIFT_RATIO * -lam_min


def test_shifted_step_solves_the_shifted_kkt_system_and_is_capped():
    from hpam_core.solver.banded import definite_shift
    from hpam_core.solver.options import SHIFT_FACTOR, STEP_CAP_L

    prob, Gx, bl, fb, fd, Wb, Wd = _indefinite_point()
    n, m = prob.n, prob.m
    tau = definite_shift(prob, Wb, fb.J.vals)[0]
    # uncapped (a trust factor too large to bind): the dense solve of
    # [[W + SHIFT_FACTOR tau I, J^T], [J, 0]] [d; l] = [-grad g; -c]
    K = np.block([[Wd + SHIFT_FACTOR * tau * np.eye(n), fd.J.T], [fd.J, np.zeros((m, m))]])
    ref = np.linalg.solve(K, np.concatenate([-Gx, -fd.c]))[:n]
    d = bl.shifted_step(prob, Wb, fb, Gx, trust=1e9)
    np.testing.assert_allclose(d, ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    # capped: J d = -c still, the tangent part moves no coordinate by more than the cap, and
    # along the same direction as the uncapped one
    dn = -bl.correction(prob, fb, fb.c)
    dc = bl.shifted_step(prob, Wb, fb, Gx, trust=0.01)
    np.testing.assert_allclose(fd.J @ dc, -fd.c, atol=1e-12 * prob.L)
    cap = 0.01 * STEP_CAP_L * prob.L
    assert np.abs(ref - dn).max() > cap  # the cap binds here
    assert np.abs(dc - dn).max() == pytest.approx(cap, rel=1e-12)
    np.testing.assert_allclose((dc - dn) / cap, (ref - dn) / np.abs(ref - dn).max(),
                               atol=1e-9)
