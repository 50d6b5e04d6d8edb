import pytest

from hpam_core.model import reference as ref


def test_values_from_the_notes():
    assert ref.eps_max(2.0) == pytest.approx(0.223693, abs=1e-6)
    assert ref.eps_max(4.0) == pytest.approx(0.345741, abs=1e-6)
    assert ref.eps_max(1e7) == pytest.approx(0.543053, abs=2e-6)  # thin straight-fiber muscle


def test_force_vanishes_at_max_contraction_and_is_positive_before():
    e = ref.eps_max(2.0)
    assert ref.force_n(2.0, e * 0.999, 50.0) > 0
    assert ref.force_n(2.0, e * 0.999, 50.0) < ref.force_n(2.0, e * 0.5, 50.0)
    assert abs(ref.force_n(2.0, e, 50.0)) < 1e-8
    assert ref.force_n(2.0, e * 1.05, 50.0) < 0


def test_force_linear_in_pressure_and_bad_input():
    assert ref.force_n(3.0, 0.1, 80.0) == pytest.approx(2 * ref.force_n(3.0, 0.1, 40.0), rel=1e-12)
    with pytest.raises(ValueError, match="h_over_r"):
        ref.eps_max(-1.0)
    with pytest.raises(ValueError, match="eps"):
        ref.force_n(2.0, 0.0, 1.0)
