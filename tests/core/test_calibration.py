"""Calibration: the fit recovers known parameters from measurements the model itself made; the
CSV format; the paper's data set fits one parameter."""

import numpy as np
import pytest

from hpam_core import preset
from hpam_core.calibration.fit import (
    PAPER_HPAM,
    Measurement,
    apply,
    calibrate,
    predict,
    read_measurements,
)


def _synthetic(true, points, noise=None):
    out = []
    for k, (p, e, kind, hold) in enumerate(points):
        m = Measurement(p_kpa=p, eps=e, force_n=None if kind == "free" else 1.0,
                        sigma=0.002 if kind == "free" else 1.0, holdout=hold)
        v = predict(true, m)[0] + (0.0 if noise is None else noise[k] * m.sigma)
        out.append(Measurement(p_kpa=p, eps=v if kind == "free" else e,
                               force_n=None if kind == "free" else v, sigma=m.sigma,
                               holdout=hold))
    return out


def test_fit_recovers_known_parameters_from_synthetic_measurements():
    base = preset("table1-a60")
    # ogden_scale and t_mm enter the thin shell's energy only as a product: fit one of them
    true = apply(base, {"ogden_scale": 1.6, "alpha_deg": 56.0})
    data = _synthetic(true, [(20.0, 0.0, "free", False), (50.0, 0.0, "free", False),
                             (50.0, 0.08, "force", False), (30.0, 0.05, "force", False),
                             (40.0, 0.1, "force", True)])
    c = calibrate(base, data, ["ogden_scale", "alpha_deg"])
    np.testing.assert_allclose(c.values, [1.6, 56.0], rtol=1e-6)
    assert np.max(np.abs(c.residuals_after)) < 1e-6 < np.max(np.abs(c.residuals_before))
    assert abs(c.holdout_after[0]) < 1e-6 < abs(c.holdout_before[0])
    assert np.all(c.ci95[:, 0] < c.values) and np.all(c.values < c.ci95[:, 1])


def test_the_exact_jacobian_matches_differences():
    base = preset("table1-a60")
    m = Measurement(p_kpa=50.0, eps=0.08, force_n=1.0)
    _, g = predict(base, m, ("ogden_scale",))
    h = 1e-4
    vp = predict(apply(base, {"ogden_scale": 1 + h}), m)[0]
    vm = predict(apply(base, {"ogden_scale": 1 - h}), m)[0]
    assert g[0] == pytest.approx((vp - vm) / (2 * h), rel=1e-5)


def test_csv_format_and_refusals(tmp_path):
    f = tmp_path / "lab.csv"
    f.write_text("# a lab's curve\np_kpa,eps,force_n,sigma,set\n50,0.151,,0.005,fit\n"
                 "50,0.05,120.0,5.0,holdout  # held out\n", encoding="utf-8")
    a, b = read_measurements(f)
    assert a.kind == "free" and a.eps == 0.151 and not a.holdout
    assert b.kind == "force" and b.force_n == 120.0 and b.holdout
    f.write_text("p_kpa,eps,force_n,sigma\n-5,0.1,,0.01\n", encoding="utf-8")
    with pytest.raises(ValueError, match="line 2.*p_kpa"):
        read_measurements(f)
    with pytest.raises(ValueError, match="cannot identify"):
        calibrate(preset("table1-a60"), PAPER_HPAM, ["ogden_scale", "t_mm"])
    with pytest.raises(ValueError, match="names"):
        calibrate(preset("table1-a60"), PAPER_HPAM, ["n_joints"])


def test_paper_data_set_fits_one_parameter_exactly():
    c = calibrate(preset("table1-a60"), PAPER_HPAM, ["ogden_scale"])
    assert abs(c.residuals_after[0]) < 1e-6 and c.values[0] > 1.0
    assert c.metadata["data"][0]["eps"] == 0.151


def test_calibrated_table_records_the_fit(tmp_path):
    from hpam_core.calibration.fit import calibrated_table
    from hpam_core.table import ForceTable

    base = preset("table1-a60").with_(n_joints=12)
    c = calibrate(base, PAPER_HPAM, ["ogden_scale"])
    t = calibrated_table(c, p_kpa_max=60.0, n_p=3, n_eps=6)
    assert t.design == c.design and t.meta["calibration"]["fit"]["ogden_scale"] == c.values[0]
    back = ForceTable.load(t.save(tmp_path / "cal.npz"))
    assert back.meta["calibration"]["data"][0]["eps"] == 0.151


@pytest.mark.slow  # ~30 s CPU: compliant solves in every least-squares iteration
def test_slack_and_fiber_compliance_are_recovered_from_synthetic_measurements():
    """Elastic fibers and loose fibers: the model with a 2 mm slack and E = 30 GPa makes the
    points (among them the force at the relaxed height, finite only with compliance); the fit
    of both from the nominal design recovers them, and the held-out point with them."""
    base = preset("table1-a60").with_(n_joints=12)
    true = apply(base, {"fiber_modulus_mpa": 30000.0})
    kw = {"fiber_slack_mm": 2.0, "fiber_compliance": True}
    pts = [Measurement(50.0, 0.0, None, 0.002), Measurement(50.0, 0.0, 1.0, 1.0),
           Measurement(30.0, 0.0, 1.0, 1.0), Measurement(40.0, 0.05, 1.0, 1.0, holdout=True)]
    data = []
    for m in pts:
        v = predict(true, m, **kw)[0]
        data.append(Measurement(m.p_kpa, v if m.kind == "free" else m.eps,
                                None if m.kind == "free" else v, m.sigma, m.holdout))
    c = calibrate(base, data, ["fiber_slack_mm", "fiber_modulus_mpa"], fiber_compliance=True)
    np.testing.assert_allclose(c.values, [2.0, 30000.0], rtol=1e-6)
    assert np.max(np.abs(c.residuals_after)) < 1e-6 < np.max(np.abs(c.residuals_before))
    assert abs(c.holdout_after[0]) < 1e-6 < abs(c.holdout_before[0])
    assert c.design.h_max_mm == pytest.approx(base.h_max_mm + 2.0, rel=1e-9)
    assert c.metadata["fiber_compliance"] and c.metadata["nominal_h_max_mm"] == base.h_max_mm


@pytest.mark.parametrize("m", [Measurement(50.0, 0.0, None, 0.01),
                               Measurement(50.0, 0.0, 1.0, 1.0),
                               Measurement(50.0, 0.06, 1.0, 1.0)], ids=["free", "rest", "force"])
def test_slack_and_modulus_derivatives_match_differences(m):
    base = preset("table1-a60").with_(n_joints=12)
    kw = {"fiber_compliance": True}
    names = ("fiber_slack_mm", "fiber_modulus_mpa")
    s0 = 1.5
    _, g = predict(base, m, names, fiber_slack_mm=s0, **kw)
    for k, h in ((0, 1e-3), (1, 10.0)):
        def v(dv, k=k):
            d = apply(base, {"fiber_modulus_mpa": base.fiber_modulus_mpa + dv}) if k else base
            return predict(d, m, fiber_slack_mm=s0 + (dv if k == 0 else 0.0), **kw)[0]
        d1 = (v(h) - v(-h)) / (2 * h)
        d2 = (v(h / 2) - v(-h / 2)) / h
        assert g[k] == pytest.approx((4 * d2 - d1) / 3, rel=1e-5), names[k]


def test_compliance_and_slack_refusals():
    base = preset("table1-a60").with_(n_joints=12)
    with pytest.raises(ValueError, match="fiber_compliance=True"):
        predict(base, Measurement(50.0, 0.0, 184.0, 9.2))
    with pytest.raises(ValueError, match="fiber_slack_mm"):
        predict(base, Measurement(50.0, 0.1, None, 0.01), fiber_slack_mm=-1.0)
    with pytest.raises(ValueError, match="same length"):
        calibrate(base, PAPER_HPAM * 2, ["h_max_mm", "fiber_slack_mm"])
