"""The paper's qualitative results (Figs. 10-12) over a small grid: r = 10 mm, t = 0, N = 30.

Figs. 10-12 are p-independent in shape: the rubber-free, bending-free model (with the Table 1
fibers' bending at 1 kPa the 60 NiTi fibers dominate and small muscles barely contract).
"""

import numpy as np
import pytest

from hpam_core import paper_design, solve

P = 1.0  # kPa (Fig. 12)


def design(x, a):
    return paper_design(x, float(a), fiber_bending=False)


@pytest.fixture(scope="module")
def grid():
    out = {}
    for x in (1.0, 2.0, 4.0):
        for a in (0, 60, 90, 150):
            r = solve(design(x, a), P)
            assert r.success
            out[x, a] = r
    return out


def test_contraction_rises_with_aspect_ratio(grid):
    for a in (0, 60, 90, 150):
        e = [grid[x, a].eps for x in (1.0, 2.0, 4.0)]
        assert e[0] < e[1] < e[2]


def test_contraction_barely_depends_on_alpha_for_moderate_offsets(grid):
    for x in (1.0, 2.0, 4.0):
        e = [grid[x, a].eps for a in (0, 60, 90)]
        assert max(e) - min(e) < 0.05 * max(e) + 0.02


def test_contraction_tends_to_straight_fiber_limit():
    e = solve(design(10.0, 120), P).eps
    assert 0.45 < e < 0.543053


def test_expansion_falls_with_alpha_and_vanishes_for_short_muscles(grid):
    for x in (2.0, 4.0):
        ex = [grid[x, a].expansion for a in (0, 60, 90)]
        assert ex[0] > ex[1] > ex[2]
    assert grid[1.0, 90].expansion == pytest.approx(0.0, abs=1e-9)  # r_max at the lids
    assert grid[1.0, 0].expansion > 0.1


def test_hourglass_short_muscles_contract_more_at_large_alpha(grid):
    assert grid[1.0, 150].eps > grid[1.0, 90].eps + 0.05


def test_force_rises_with_aspect_ratio_falls_with_alpha_and_contraction():
    F = {(x, a): solve(design(x, a), P, eps=0.05).force_n for x in (1.0, 2.0, 4.0) for a in (0, 90)}
    for a in (0, 90):
        assert F[1.0, a] < F[2.0, a] < F[4.0, a]
    for x in (2.0, 4.0):
        assert F[x, 0] > F[x, 90]
    d = design(2.0, 60)
    f = [solve(d, P, eps=e).force_n for e in (1e-4, 1e-2, 0.1, 0.2)]
    assert np.all(np.diff(f) < 0)
    assert f[0] > 5 * f[1]  # unbounded as eps -> 0 (about eps^-1/2)
