"""The minor faults of issue 26 (point 8): each a ValueError or a one-line CLI error naming the
field, before any work (each was a traceback, a silent acceptance, or an error after the work)."""

import json
import re

import numpy as np
import pytest

import hpam_core.inverse
from hpam_core import preset
from hpam_core.calibration.fit import PAPER_HPAM, Measurement, calibrate
from hpam_core.cli import main
from hpam_core.table import get_table


@pytest.mark.parametrize("spec,message", [
    ({"strokes": [{"p_kpa": 50, "eps_min": 0.2}], "base": {"ogden": [1, 2]}},
     "base is not a design"),
    ({"strokes": {"p_kpa": 50, "eps_min": 0.2}}, "strokes must be a list of objects"),
    ({"strokes": [{"p_kpa": 50, "eps": 0.2}]}, r"strokes\[0\] must be like"),
    ({"strokes": [{"p_kpa": 50, "eps_min": 0.2}], "limits": None}, "limits must be an object"),
    ({"forces": ["x"]}, "forces must be a list of objects"),
])
def test_design_spec_shapes_are_one_line_errors(tmp_path, capsys, spec, message):
    f = tmp_path / "s.json"
    f.write_text(json.dumps(spec))
    assert main(["design", "--spec", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert re.search(message, err), err


def _no_search(*a, **k):
    raise AssertionError("the search ran")


@pytest.mark.parametrize("flags,message", [
    (["--table-n-p", "1"], "--table-n-p/--table-n-eps: n_p must be"),
    (["--n-fibers", "0"], r"limits.n_fibers must be integers >= 1"),
    (["--n-fibers", "0,60"], r"limits.n_fibers must be integers >= 1"),
])
def test_design_refuses_before_the_search(tmp_path, capsys, monkeypatch, flags, message):
    monkeypatch.setattr(hpam_core.inverse, "design_search", _no_search)
    assert main(["design", "--stroke", "0.2@50", "--out", str(tmp_path / "o"), "--no-progress",
                 *flags]) == 2
    assert message in capsys.readouterr().err


def test_fibers_that_cannot_fit_around_the_lid_are_refused():
    with pytest.raises(ValueError, match=r"n_fibers \* fiber_diameter_mm = 1000000 x 0.05 mm "
                                         r"must be <= 2 pi r_mm = 125.664"):
        preset("table1-a60").with_(r_mm=20.0, n_fibers=10**6, fiber_diameter_mm=0.05)
    assert preset("table1-a60").with_(r_mm=20.0, n_fibers=400).n_fibers == 400  # 30 mm fits


def test_get_table_refuses_an_executor_that_is_not_one():
    with pytest.raises(ValueError, match="executor must be a concurrent.futures.Executor"):
        get_table(preset("table1-a60"), executor="x")


@pytest.mark.parametrize("force", [-5.0, 1e300])
def test_a_negative_or_absurd_measured_force_is_refused(force):
    """A negative force raised RuntimeError from inside the fit; 1e300 returned the start."""
    with pytest.raises(ValueError, match=r"force_n must be in \[0, 1e\+06\] N"):
        Measurement(p_kpa=50.0, eps=0.05, force_n=force)


def test_a_fit_pinned_at_its_bound_is_reported_as_failed():
    """A free contraction the muscle cannot reach with any rubber: the scale ends at its 1e-6
    bound, scipy says 'gtol satisfied'; the calibration says FAILED and success is False."""
    base = preset("table1-a60").with_(n_joints=12)
    c = calibrate(base, [Measurement(p_kpa=50.0, eps=0.45, sigma=0.005)], ["ogden_scale"])
    assert not c.success and c.message.startswith("FAILED")
    assert "ogden_scale ended at the lower bound" in c.message
    assert c.values[0] == pytest.approx(1e-6)
    ok = calibrate(base, PAPER_HPAM, ["ogden_scale"])
    assert ok.success and not ok.message.startswith("FAILED")
    assert np.max(np.abs(ok.residuals_after)) < 1e-6
