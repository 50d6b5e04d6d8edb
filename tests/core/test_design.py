import math
import re

import numpy as np
import pytest

from hpam_core.model.design import MuscleDesign, OgdenMaterial, paper_design, preset


def test_table1_presets():
    for a in (60, 90, 120):
        d = preset(f"table1-a{a}")
        assert (d.r_mm, d.h_max_mm, d.alpha_deg, d.t_mm, d.n_joints) == (25, 50, a, 1, 30)
        assert (d.n_fibers, d.fiber_diameter_mm, d.fiber_modulus_mpa) == (60, 0.075, 60e3)


def test_ogden_small_strain_modulus():
    # Table 1: mu0 = 1/2 sum mu_n alpha_n = 0.00225 MPa
    assert OgdenMaterial().mu0_mpa == pytest.approx(0.00225, abs=2e-6)


def test_ogden_energy_positive_over_used_range():
    og = OgdenMaterial()
    l1, l2 = np.meshgrid(np.linspace(0.5, 4.0, 60), np.linspace(0.5, 4.0, 60))
    w = og.strain_energy_density(l1, l2, 1.0 / (l1 * l2))
    away = (np.abs(l1 - 1) > 1e-9) | (np.abs(l2 - 1) > 1e-9)
    assert np.all(w[away] > 0.0)
    assert og.strain_energy_density(1.0, 1.0, 1.0) == pytest.approx(0.0, abs=1e-15)


def test_relaxed_geometry():
    d = preset("table1-a60")
    P = d.relaxed_joints()
    assert P.shape == (30, 3)
    np.testing.assert_allclose(P[0], [25, 0, 0])
    a = math.radians(60)
    np.testing.assert_allclose(P[-1], [25 * math.cos(a), 25 * math.sin(a), 50], atol=1e-12)
    links = np.linalg.norm(np.diff(P, axis=0), axis=1)
    np.testing.assert_allclose(links, d.link_mm, rtol=1e-12)
    r = np.hypot(P[:, 0], P[:, 1])
    assert r.min() == pytest.approx(d.waist_mm, rel=2e-3)  # r cos(a/2) at mid-height
    assert d.waist_mm == pytest.approx(25 * math.cos(a / 2))
    # eq. (2) with atan2: elevation of the straight fiber
    assert d.elevation_rad == pytest.approx(math.atan(50 / (2 * 25 * math.sin(a / 2))))


@pytest.mark.parametrize(
    "field,value,needle",
    [
        ("r_mm", 0.0, "r_mm must be > 0"),
        ("r_mm", float("nan"), "r_mm must be finite"),
        ("h_max_mm", -1.0, "h_max_mm must be > 0"),
        ("alpha_deg", 180.0, "alpha_deg must be in [0, 180)"),
        ("alpha_deg", -1.0, "alpha_deg must be in [0, 180)"),
        ("t_mm", -0.1, "t_mm must be >= 0"),
        ("n_joints", 2, "n_joints must be an integer in [3, 1000]"),
        ("n_joints", 3.5, "n_joints must be an integer in [3, 1000]"),
        ("n_fibers", -1, "n_fibers must be an integer >= 0"),
        ("fiber_modulus_mpa", float("inf"), "fiber_modulus_mpa must be finite"),
        ("stretch", "dz", "stretch must be one of"),
    ],
)
def test_invalid_fields_raise_with_name(field, value, needle):
    with pytest.raises(ValueError, match=re.escape(needle)):
        MuscleDesign(**{field: value})


def test_ogden_validation():
    with pytest.raises(ValueError, match="same non-zero length"):
        OgdenMaterial((0.1,), (2.0, 3.0))
    with pytest.raises(ValueError, match="shear modulus"):
        OgdenMaterial((-0.1,), (2.0,))


def test_hash_and_round_trip():
    d = preset("table1-a90")
    assert MuscleDesign.from_dict(d.to_dict()) == d
    assert d.design_hash() == MuscleDesign.from_dict(d.to_dict()).design_hash()
    assert d.design_hash() != d.with_(t_mm=0.5).design_hash()
    with pytest.raises(ValueError, match="unknown MuscleDesign fields"):
        MuscleDesign.from_dict({**d.to_dict(), "colour": "red"})


def test_paper_design_and_unknown_preset():
    d = paper_design(3.0, 120.0)
    assert (d.r_mm, d.h_max_mm, d.t_mm, d.alpha_deg) == (10.0, 30.0, 0.0, 120.0)
    with pytest.raises(ValueError, match="unknown preset"):
        preset("nope")


def test_wall_thicker_than_the_radius_is_refused():
    # the thin-shell rubber model ends at t = r (issue 13: t_mm = 1e6 used to "solve" to F < 0)
    with pytest.raises(ValueError, match=re.escape("t_mm must be in [0, min(1 r_mm, 10 r_mm")):
        MuscleDesign(t_mm=1e6)
    with pytest.raises(ValueError, match=re.escape("= [0, 2] mm")):
        MuscleDesign(r_mm=2.0, t_mm=2.5)
    assert MuscleDesign(r_mm=2.0, t_mm=2.0).t_mm == 2.0  # the bound itself is a design
    # a wall ten times the relaxed waist r cos(alpha/2): alpha = 179 deg pinches it to 0.087 mm
    with pytest.raises(ValueError, match="t_mm must be in"):
        MuscleDesign(r_mm=10.0, h_max_mm=30.0, alpha_deg=179.0, t_mm=1.0)
    assert MuscleDesign(r_mm=10.0, h_max_mm=30.0, alpha_deg=178.0, t_mm=1.0).t_mm == 1.0
