import numpy as np
import pytest

from hpam_core import preset, solve, sweep, sweep_pressures


def test_sweep_matches_direct_solves_and_is_monotone():
    d = preset("table1-a60")
    s = sweep(d, 50.0, 12, keep_joints=True)
    assert s.eps[-1] == pytest.approx(s.eps_max) and s.force_n[-1] == 0.0
    assert np.all(np.diff(s.force_n) < 0) and np.all(s.force_n >= 0)
    assert np.all(np.diff(s.r_max_mm) >= -1e-9)
    for i in (0, 5, 10):
        r = solve(d, 50.0, eps=s.eps[i])
        assert s.force_n[i] == pytest.approx(r.force_n, rel=1e-8)
        np.testing.assert_allclose(s.joints[i], r.joints, atol=1e-6)
    assert s.joints.shape == (12, 30, 3)


def test_sweep_pressures_and_fraction_validation():
    d = preset("table1-a90")
    a, b = sweep_pressures(d, [10.0, 40.0], np.array([0.25, 0.5, 1.0]))
    assert a.p_kpa == 10.0 and b.p_kpa == 40.0
    assert b.eps_max > a.eps_max  # rubber strain matters less at higher pressure
    with pytest.raises(ValueError, match="strictly increasing"):
        sweep(d, 10.0, fractions=np.array([0.5, 0.2]))
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        sweep(d, 10.0, fractions=np.array([0.0, 0.5]))
