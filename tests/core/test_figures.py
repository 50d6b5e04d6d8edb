"""Figures: the data behind Figs. 10-12, 15-16 on tiny parameter sets, and that PNGs get written."""

from __future__ import annotations

import numpy as np
import pytest

from hpam_core.drawing import figures
from hpam_core.drawing.figures import (
    contraction_map,
    force_curves,
    make_figures,
    plot_fig10,
    plot_fig11,
    plot_fig12,
    plot_prototype,
    prototype_cases,
)

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def cmap():
    return contraction_map((2.0, 4.0), (0.0, 90.0))


def test_contraction_map_matches_straight_fiber_limit(cmap):
    # alpha = 0, t = 0, no bending: the straight-fiber muscle (exact values from the notes;
    # the N = 30 chain is within a fraction of a percent)
    assert cmap.eps_max.shape == (2, 2) and not cmap.failures
    assert cmap.eps_max[0, 0] == pytest.approx(0.223693, rel=5e-3)
    assert cmap.eps_max[1, 0] == pytest.approx(0.345741, rel=5e-3)
    # contraction rises with h/r, expansion falls with alpha
    assert np.all(cmap.eps_max[1] > cmap.eps_max[0])
    assert np.all(cmap.expansion[:, 1] < cmap.expansion[:, 0])
    assert np.all(cmap.expansion >= 0)


def test_force_curves_and_plots(cmap, tmp_path):
    a = [("h/r = 2", figures.paper_design(2.0, 60.0, fiber_bending=False), 1.0)]
    curves, fails = force_curves(a, n=6)
    assert not fails and len(curves) == 1
    c = curves[0]
    assert np.all(np.diff(c.force_n) < 0) and c.force_n[-1] == 0.0
    paths = [
        plot_fig10(cmap, tmp_path / "f10.png"),
        plot_fig11(cmap, tmp_path / "f11.png"),
        plot_fig12(curves, curves, tmp_path / "f12.png"),
        plot_prototype(curves, 60.0, tmp_path / "f15.png", 15),
    ]
    for p in paths:
        assert p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_prototype_cases_are_the_table1_designs():
    cases = prototype_cases(90.0, (10.0, 50.0))
    d = cases[0][1]
    assert (d.r_mm, d.h_max_mm, d.alpha_deg, d.t_mm, d.n_joints) == (25.0, 50.0, 90.0, 1.0, 30)
    assert d.stretch == "paper"  # the paper's eq. (12), as the paper computed these curves
    assert [c[2] for c in cases] == [10.0, 50.0]


def test_make_figures_rejects_unknown_names(tmp_path):
    with pytest.raises(ValueError, match="fig99"):
        make_figures(["fig99"], tmp_path)


@pytest.mark.slow
def test_all_figures(tmp_path):
    paths = make_figures(list(figures.FIGURES), tmp_path, n=16, log=lambda s: None)
    assert sorted(paths) == sorted(figures.FIGURES)
