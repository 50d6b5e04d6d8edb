import math

import numpy as np
import pytest

from hpam_core.model.design import MuscleDesign, preset
from hpam_core.model.energy import energy_terms, objective, volume


def _perturbed(d, seed=0, scale=0.3):
    rng = np.random.default_rng(seed)
    P = d.relaxed_joints()
    P[:, 2] *= 0.85
    P[1:-1, :2] *= 1.15
    P[1:-1] += rng.normal(scale=scale, size=P[1:-1].shape)
    return P


DESIGNS = [
    preset("table1-a60").with_(n_joints=9),
    preset("table1-a120").with_(n_joints=8, stretch="paper"),
    MuscleDesign(alpha_deg=0.0, n_joints=7),
    MuscleDesign(alpha_deg=150.0, n_joints=10, r_mm=10, h_max_mm=5),
]


@pytest.mark.parametrize("d", DESIGNS, ids=lambda d: f"a{d.alpha_deg:g}-{d.stretch}")
def test_gradient_and_hessian_match_finite_differences(d):
    P = _perturbed(d)
    p = 0.05
    _f, g, H = objective(P, d, p, 2)
    h = 1e-6
    n = P.size
    gfd = np.empty(n)
    Hfd = np.empty((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        fp, gp, _ = objective(P + e.reshape(P.shape), d, p, 1)
        fm, gm, _ = objective(P - e.reshape(P.shape), d, p, 1)
        gfd[i] = (fp - fm) / (2 * h)
        Hfd[i] = (gp - gm).ravel() / (2 * h)
    assert np.max(np.abs(g.ravel() - gfd)) <= 1e-6 * np.max(np.abs(gfd))
    assert np.max(np.abs(H - Hfd)) <= 1e-6 * np.max(np.abs(Hfd))
    np.testing.assert_allclose(H, H.T, atol=1e-12 * np.max(np.abs(H)))


def test_batched_objective_matches_single():
    d = DESIGNS[0]
    Ps = np.stack([_perturbed(d, s) for s in range(3)])
    ps = np.array([0.01, 0.05, 0.2])
    fb, gb, Hb = objective(Ps, d, ps, 2)
    for i in range(3):
        f, g, H = objective(Ps[i], d, ps[i], 2)
        assert fb[i] == pytest.approx(f, rel=1e-14)
        np.testing.assert_allclose(gb[i], g, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(Hb[i], H, rtol=1e-13, atol=1e-12)


def test_volume_of_cylinder_and_cone_exact():
    z = np.linspace(0, 7, 5)
    cyl = np.stack([np.full(5, 3.0), np.zeros(5), z], -1)
    assert volume(cyl) == pytest.approx(math.pi * 9 * 7, rel=1e-14)
    r = np.linspace(1, 4, 6)
    zc = np.linspace(0, 3, 6)
    cone = np.stack([r, np.zeros(6), zc], -1)
    assert volume(cone) == pytest.approx(math.pi * 3 / 3 * (1 + 4 + 16), rel=1e-14)


def test_relaxed_state_has_zero_elastic_energy():
    for d in DESIGNS:
        t = energy_terms(d.relaxed_joints(), d, 0.05)
        assert t.e_rubber == pytest.approx(0.0, abs=1e-12)
        assert t.e_fiber == pytest.approx(0.0, abs=1e-12)
        assert t.f == pytest.approx(0.05 * t.volume_mm3)


def test_objective_parts_add_up():
    d = DESIGNS[0]
    P = _perturbed(d)
    t = energy_terms(P, d, 0.03)
    assert t.e_rubber > 0 and t.e_fiber > 0
    assert t.f == pytest.approx(0.03 * t.volume_mm3 - t.e_rubber - t.e_fiber, rel=1e-14)
    f0, _, _ = objective(P, d, 0.03, 0)
    assert f0 == pytest.approx(t.f, rel=1e-14)


def test_horizontal_and_folded_links_never_nan():
    # a link turned horizontal, then folded back (dz < 0): the "meridian" stretch stays finite,
    # the "paper" stretch (eq. 12) is +inf energy (f = -inf), never NaN
    for stretch in ("meridian", "paper"):
        d = MuscleDesign(alpha_deg=90.0, n_joints=6, stretch=stretch)
        P = d.relaxed_joints()
        for dz in (0.0, -1.0):
            Q = P.copy()
            Q[3, 2] = Q[2, 2] + dz
            f, g, H = objective(Q, d, 0.05, 2)
            assert not np.isnan(f)
            assert not np.any(np.isnan(g)) and not np.any(np.isnan(H))
            if stretch == "meridian":
                assert np.isfinite(f)
            else:
                assert f == -np.inf


def test_vertical_link_bending_finite():
    # alpha = 0: the relaxed fiber is vertical, atan2 elevation pi/2; derivatives stay finite
    d = MuscleDesign(alpha_deg=0.0, n_joints=6)
    f, g, H = objective(d.relaxed_joints(), d, 0.05, 2)
    assert np.isfinite(f) and np.all(np.isfinite(g)) and np.all(np.isfinite(H))
