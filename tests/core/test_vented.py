"""The vented muscle's elastic constants (hpam_core.model.vented) against exact geometry and closed
forms."""

import math

import numpy as np
import pytest

from hpam_core import preset
from hpam_core.model.vented import relaxed_radius_mm, vented_stiffness


def _fiber_ends(d):
    """Fiber end points (N, 3) at the lids, fibers spaced evenly in azimuth."""
    phi = 2 * np.pi * np.arange(d.n_fibers) / d.n_fibers
    a = d.alpha_rad
    A = np.stack([d.r_mm * np.cos(phi), d.r_mm * np.sin(phi), np.zeros_like(phi)], axis=1)
    B = np.stack([d.r_mm * np.cos(phi + a), d.r_mm * np.sin(phi + a),
                  np.full_like(phi, d.h_max_mm)], axis=1)
    return A, B


def _fiber_energy(d, B_new, A):
    k_f = d.fiber_modulus_mpa * math.pi * d.fiber_diameter_mm**2 / 4 / d.fiber_length_mm
    dl = np.linalg.norm(B_new - A, axis=1) - d.fiber_length_mm
    return 0.5 * k_f * np.sum(dl**2)


def test_shell_axial_stiffness_is_the_energy_curvature_of_a_stretch():
    d = preset("table1-a60")
    v = vented_stiffness(d)
    A, B = _fiber_ends(d)
    dz = 1e-4
    e = _fiber_energy(d, B + [0, 0, dz], A)
    assert v.fiber_axial_n_per_mm == pytest.approx(2 * e / dz**2, rel=1e-4)
    assert v.fiber_axial_n_per_mm == pytest.approx(227.6, rel=1e-3)  # issue 11's "about 2e5 N/m"


def test_taut_bending_is_the_energy_curvature_of_a_lid_rotation():
    d = preset("table1-a60")
    v = vented_stiffness(d)
    A, B = _fiber_ends(d)
    th = 1e-6
    top = np.array([0, 0, d.h_max_mm])
    R = np.array([[1, 0, 0], [0, math.cos(th), -math.sin(th)], [0, math.sin(th), math.cos(th)]])
    e = _fiber_energy(d, (B - top) @ R.T + top, A)
    assert v.taut_bending_nmm_per_rad == pytest.approx(2 * e / th**2, rel=1e-3)


def test_cylinder_tube_is_a_thin_walled_beam():
    """alpha = 0: the relaxed tube is a cylinder; E I / h and E A / h exactly (E = 3 mu0)."""
    d = preset("table1-a60").with_(alpha_deg=0.0)
    v = vented_stiffness(d)
    E = 3 * d.ogden.mu0_mpa
    r, t, h = d.r_mm, d.t_mm, d.h_max_mm
    assert v.rubber_bending_nmm_per_rad == pytest.approx(E * math.pi * r**3 * t / h, rel=1e-12)
    assert v.rubber_axial_n_per_mm == pytest.approx(E * 2 * math.pi * r * t / h, rel=1e-12)


def test_waist_radius_and_vented_muscle_is_floppy():
    d = preset("table1-a60")
    assert relaxed_radius_mm(d, 0.5) == pytest.approx(d.waist_mm, rel=1e-12)
    assert relaxed_radius_mm(d, [0.0, 1.0]) == pytest.approx([d.r_mm, d.r_mm], rel=1e-12)
    v = vented_stiffness(d)
    # untensioned bending is some 1e4 times below the taut value; the fibers buckle at ~mN
    assert v.bending_nmm_per_rad < 1e-3 * v.taut_bending_nmm_per_rad
    assert v.fiber_buckling_n < 0.1
    assert vented_stiffness(d.with_(t_mm=0.0)).rubber_bending_nmm_per_rad == 0.0
    with pytest.raises(ValueError, match="design"):
        vented_stiffness("table1-a60")
