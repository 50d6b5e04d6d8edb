"""Muscle types behind the MuscleModel protocol: closed forms against their references."""

import math

import numpy as np
import pytest

from hpam_core import preset
from hpam_core.model import reference
from hpam_core.muscles import ChouHannafordMuscle, MuscleModel, StraightFiberMuscle
from hpam_core.table import ForceTable, get_table


@pytest.fixture(scope="module")
def straight():
    return StraightFiberMuscle(r_mm=10.0, h_max_mm=20.0, p_kpa_max=100.0)


def test_every_type_conforms(straight):
    table = get_table(preset("table1-a60"))  # shipped
    for m in (straight, ChouHannafordMuscle(), table):
        assert isinstance(m, MuscleModel)
    assert isinstance(table, ForceTable) and table.r_mm == table.design.r_mm


@pytest.mark.parametrize("eps", [0.002, 0.03, 0.12, 0.2, 0.223])
def test_straight_fiber_matches_the_root_finding_reference(straight, eps):
    F = float(straight.lookup(eps, 40.0)[0])
    assert F == pytest.approx(reference.force_n(2.0, eps, 40.0, 10.0), rel=1e-6)


def test_straight_fiber_stiffness_volume_and_limits(straight):
    e = np.array([0.01, 0.1, 0.2])
    F, dF, R = straight.lookup(e, 50.0)
    h = 1e-6
    fd = (straight.lookup(e + h, 50.0)[0] - straight.lookup(e - h, 50.0)[0]) / (2 * h)
    np.testing.assert_allclose(dF, fd, rtol=1e-5)
    assert straight.eps_max(50.0) == pytest.approx(reference.eps_max(2.0), rel=1e-12)
    F, dF, R = straight.lookup(reference.eps_max(2.0) + 0.01, 50.0)
    assert F == 0.0 and dF == 0.0
    assert R == pytest.approx(reference.r_max_at_max_contraction(2.0, 10.0), rel=1e-9)
    # volume: dV/dh = -F/p at equilibrium (virtual work), V(eps) from the quadrature
    V = lambda x: float(straight.volume_mm3(x, 50.0))
    for x in (0.05, 0.15):
        dVdh = -(V(x + h) - V(x - h)) / (2 * h * 20.0)
        assert -dVdh * 50e-3 == pytest.approx(float(straight.lookup(x, 50.0)[0]), rel=1e-5)
    F0, _, R0 = straight.lookup(0.1, 0.0)
    assert F0 == 0.0 and R0 == 10.0
    assert float(straight.volume_mm3(0.1, 0.0)) == pytest.approx(math.pi * 100 * 20)


def test_chou_hannaford_closed_form_and_virtual_work():
    m = ChouHannafordMuscle(r_mm=25.0, h_max_mm=50.0, theta0_deg=25.0)
    c0 = math.cos(math.radians(25.0))
    # eps = 0: F = (pi D0^2 p / 4)(3 cos^2 - 1)/sin^2 theta0 (model-notes)
    F0 = math.pi * 50.0 ** 2 * 50e-3 / 4 * (3 * c0 ** 2 - 1) / math.sin(math.radians(25.0)) ** 2
    assert float(m.lookup(0.0, 50.0)[0]) == pytest.approx(F0, rel=1e-12)
    assert m.eps_max_value == pytest.approx(1 - 1 / (math.sqrt(3) * c0), rel=1e-15)
    assert float(m.lookup(m.eps_max_value, 50.0)[0]) == 0.0
    # F = -p dV/dL and dF/deps from finite differences
    h = 1e-6
    for x in (0.05, 0.2, 0.3):
        dV = (float(m.volume_mm3(x + h, 50.0)) - float(m.volume_mm3(x - h, 50.0))) / (2 * h)
        F, dF, _R = (float(v) for v in m.lookup(x, 50.0))
        assert F == pytest.approx(dV / 50.0 * 50e-3, rel=1e-7)
        fd = (float(m.lookup(x + h, 50.0)[0]) - float(m.lookup(x - h, 50.0)[0])) / (2 * h)
        assert dF == pytest.approx(fd, rel=1e-6)
    assert float(m.lookup(0.0, 50.0)[2]) == pytest.approx(25.0, rel=1e-12)


@pytest.mark.parametrize("make", [lambda: ChouHannafordMuscle(), lambda: StraightFiberMuscle()])
def test_bad_input_names_the_field(make):
    m = make()
    with pytest.raises(ValueError, match="p_kpa"):
        m.lookup(0.1, 101.0)
    with pytest.raises(ValueError, match="eps"):
        m.lookup(np.nan, 10.0)
    with pytest.raises(ValueError, match="r_mm"):
        type(m)(r_mm=-1.0)
    with pytest.raises(ValueError, match="theta0_deg"):
        ChouHannafordMuscle(theta0_deg=60.0)
