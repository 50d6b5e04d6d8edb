import numpy as np
import pytest

from hpam_robot import units


def test_length_conversions_round_trip():
    assert units.mm_to_m(50.0) == pytest.approx(0.05, rel=1e-15)
    assert units.m_to_mm(0.025) == pytest.approx(25.0, rel=1e-15)
    x = np.array([0.0, 1.0, 123.456])
    np.testing.assert_allclose(units.m_to_mm(units.mm_to_m(x)), x, rtol=1e-15)
    assert isinstance(units.mm_to_m(3), float)
    assert units.mm2_to_m2(1e6) == pytest.approx(1.0)
    assert units.kpa_to_pa(50.0) == pytest.approx(5e4)


def test_contraction_and_length_are_inverse():
    h_mm = 50.0
    eps = np.array([0.0, 0.1, 0.2258])
    L = units.muscle_length_m(eps, h_mm)
    np.testing.assert_allclose(L, [0.05, 0.045, 0.05 * (1 - 0.2258)], rtol=1e-14)
    np.testing.assert_allclose(units.contraction(L, h_mm), eps, atol=1e-15)
    assert units.contraction(0.0505, h_mm) == pytest.approx(-0.01)  # stretched: negative


def test_worm_model_dimensions_follow_the_design(design):
    """The compiled worm's lengths are the design's mm values in m (the one conversion point)."""
    import mujoco

    from hpam_robot.robots.worm import WormConfig, build_spec

    cfg = WormConfig(n_muscles=3)
    m = build_spec(cfg).compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    muscles = [m.tendon(f"muscle{k}").id for k in range(3)]  # (the floor tendons are others)
    np.testing.assert_allclose(d.ten_length[muscles], design.h_max_mm * 1e-3, rtol=1e-12)
    np.testing.assert_allclose(m.tendon_range[muscles, 1], design.h_max_mm * 1e-3, rtol=1e-12)
    # lid radius and pad outer surface at the muscle's end radius r
    assert m.geom("lid0").size[0] == pytest.approx(design.r_mm * 1e-3)
    pad = m.geom("pad0_0")
    assert np.linalg.norm(pad.pos) + pad.size[0] == pytest.approx(design.r_mm * 1e-3)
