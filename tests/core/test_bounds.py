"""Bounded work (issue 26, point 5): sizes that would run for hours or exhaust memory are refused
up front with a ValueError naming the field and its range (each was accepted and ran on)."""

import time

import pytest

from hpam_core import preset, sweep
from hpam_core.cli import main
from hpam_core.continuation.sweep import MAX_SWEEP_POINTS
from hpam_core.maps import grid, sample
from hpam_core.maps.space import MAX_DESIGNS
from hpam_core.model.design import MAX_N_JOINTS, MuscleDesign


@pytest.mark.parametrize("n", [MAX_N_JOINTS + 1, 10**6, 2**63, 1e8])
def test_n_joints_has_an_upper_bound(n):
    with pytest.raises(ValueError, match=rf"n_joints must be an integer in \[3, {MAX_N_JOINTS}\]"):
        preset("table1-a60").with_(n_joints=n)
    assert MuscleDesign(n_joints=MAX_N_JOINTS).n_joints == MAX_N_JOINTS  # the cap is allowed


def test_solve_cli_refuses_absurd_n_joints_before_the_work(capsys):
    t0 = time.perf_counter()
    assert main(["solve", "--preset", "table1-a60", "--p-kpa", "50", "--n-joints",
                 "100000000"]) != 0
    assert "n_joints" in capsys.readouterr().err
    assert time.perf_counter() - t0 < 30  # ran for minutes before


@pytest.mark.parametrize("n", [MAX_SWEEP_POINTS + 1, 10**7])
def test_sweep_size_has_an_upper_bound(n):
    with pytest.raises(ValueError, match=rf"n must be an integer in \[1, {MAX_SWEEP_POINTS}\]"):
        sweep(preset("table1-a60"), 50.0, n)
    with pytest.raises(ValueError, match="fractions must have at most"):
        sweep(preset("table1-a60"), 50.0, fractions=[0.5] * (MAX_SWEEP_POINTS + 1))


def test_map_sizes_have_an_upper_bound():
    base = preset("table1-a60")
    axes = {"h_over_r": list(range(1, 100_001)), "alpha_deg": list(range(100_000))}  # 1e10
    with pytest.raises(ValueError, match=rf"1000000000\d designs, at most {MAX_DESIGNS}"):
        grid(base, axes)
    with pytest.raises(ValueError, match=rf"n must be an integer in \[1, {MAX_DESIGNS}\]"):
        sample(base, {"alpha_deg": (30.0, 90.0)}, 10**10)


def test_design_cli_refuses_an_absurd_coarse_size(capsys, tmp_path):
    assert main(["design", "--stroke", "0.2@50", "--coarse", "100000000", "--no-progress",
                 "--out", str(tmp_path / "out")]) == 2
    assert f"coarse must be an integer in [1, {MAX_DESIGNS}]" in capsys.readouterr().err
