"""Design-space maps: entries against direct solves and physics, the Parquet round trip, the
cache (repeat and resume), and the same map from every engine (serial, process pool, Dask)."""

import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import Executor

import numpy as np
import pytest

from hpam_core import max_contraction, preset, solve
from hpam_core.cli import main
from hpam_core.infra.executors import SerialExecutor, open_executor
from hpam_core.maps import DesignCache, DesignMap, MapSpec, build_map, evaluate_design, grid, sample
from hpam_core.maps.analysis import pareto_front, plane, stroke_force

BASE = preset("table1-a60").with_(n_joints=10)
SPEC = MapSpec(p_kpa=(20.0, 50.0), eps=(0.05, 0.1, 0.3))


def small_grid():
    return grid(BASE, {"h_over_r": [1.0, 2.0], "alpha_deg": [30.0, 90.0], "t_mm": [0.0, 1.0]})


class NoSubmit(Executor):
    def submit(self, fn, /, *args, **kwargs):
        raise AssertionError("a fully cached map must not run anything")


def test_grid_and_sample_make_validated_designs():
    ds = small_grid()
    assert len(ds) == 8
    assert {d.h_max_mm for d in ds} == {25.0, 50.0}  # h_over_r * r with r = 25
    s1 = sample(BASE, {"alpha_deg": (0, 150), "n_fibers": (20, 80), "h_over_r": (1, 4)}, 16,
                seed=3)
    s2 = sample(BASE, {"alpha_deg": (0, 150), "n_fibers": (20, 80), "h_over_r": (1, 4)}, 16,
                seed=3)
    assert [d.design_hash() for d in s1] == [d.design_hash() for d in s2]
    assert all(isinstance(d.n_fibers, int) and 20 <= d.n_fibers <= 80 for d in s1)
    # a Latin hypercube puts one sample in each of the 16 strata of every axis
    strata = np.floor(np.array([d.alpha_deg for d in s1]) / 150 * 16)
    assert sorted(strata) == list(range(16))
    with pytest.raises(ValueError, match="unknown design axis 'alpha'"):
        grid(BASE, {"alpha": [1, 2]})
    with pytest.raises(ValueError, match="alpha_deg must be in"):
        grid(BASE, {"alpha_deg": [200]})
    with pytest.raises(ValueError, match="eps values must be in"):
        MapSpec(eps=(0.0, 0.1))


def test_entry_matches_direct_solves():
    d = BASE.with_(alpha_deg=90.0)
    rec = evaluate_design(d, SPEC)
    rows = rec["rows"]
    assert len(rows) == len(SPEC.p_kpa) * (1 + len(SPEC.eps))
    for p in SPEC.p_kpa:
        mx = next(r for r in rows if r["p_kpa"] == p and r["point"] == "max")
        ref = max_contraction(d, p)
        assert mx["eps_max"] == pytest.approx(ref.eps, rel=1e-8)
        assert mx["r_max_mm"] == pytest.approx(ref.r_max_mm, rel=1e-8)
        assert mx["volume_mm3"] == pytest.approx(ref.volume_mm3, rel=1e-8)
        for r in rows:
            if r["p_kpa"] != p or r["point"] != "eps":
                continue
            if r["eps"] < ref.eps:
                direct = solve(d, p, eps=r["eps"])
                assert r["reached"] and r["ok"]
                assert r["force_n"] == pytest.approx(direct.force_n, rel=1e-7)
                assert r["r_max_mm"] == pytest.approx(direct.r_max_mm, rel=1e-7)
            else:  # beyond eps_max the muscle cannot pull: F = 0, size at eps_max
                assert not r["reached"] and r["force_n"] == 0.0
                assert r["r_max_mm"] == mx["r_max_mm"]


def test_force_is_pressure_times_geometry_without_rubber_or_bending():
    # t = 0 and no bending: the shape does not depend on p, F = p g(eps) (model notes)
    d = BASE.with_(t_mm=0.0, fiber_bending=False)
    rows = evaluate_design(d, SPEC)["rows"]
    at = {(r["p_kpa"], r["point"], r["eps"]): r for r in rows}
    for e in (0.05, 0.1):
        assert at[(50.0, "eps", e)]["force_n"] / at[(20.0, "eps", e)]["force_n"] == \
            pytest.approx(2.5, rel=1e-7)
    em = [r["eps_max"] for r in rows if r["point"] == "max"]
    assert em[0] == pytest.approx(em[1], rel=1e-7)


def test_failed_solves_are_rows_that_say_so():
    rec = evaluate_design(BASE, MapSpec(p_kpa=(50.0,), eps=(0.05,), options={"maxiter": 1}))
    assert all(not r["ok"] and r["message"] for r in rec["rows"])
    assert all(np.isnan(r["force_n"]) for r in rec["rows"])


def test_parquet_round_trip_with_provenance(tmp_path):
    ds = small_grid()
    m = build_map(ds, SPEC, engine="serial", cache_dir=False)
    assert len(m) == len(ds) * 2 * 4 and m.n_designs == len(ds)
    path = m.save(tmp_path / "map.parquet")
    back = DesignMap.load(path)
    assert back.equals(m) and back.meta == m.meta
    assert [d.design_hash() for d in back.designs()] == [d.design_hash() for d in ds]
    assert set(back.columns["design_hash"]) == {d.design_hash() for d in ds}
    meta = back.meta
    from hpam_core import __version__
    from hpam_core.solver import DEFAULT_OPTIONS

    assert meta["package_version"] == __version__
    assert meta["spec"]["options"] == {**DEFAULT_OPTIONS, "eig": False}
    assert meta["spec"]["p_kpa"] == [20.0, 50.0] and meta["spec_key"] == SPEC.key()
    import pyarrow.parquet as pq

    raw = json.loads(pq.read_schema(path).metadata[b"hpam"])  # readable without hpam
    assert raw["spec_key"] == SPEC.key()
    (tmp_path / "bad.parquet").write_bytes(b"not parquet")
    with pytest.raises(ValueError, match="not a readable design map"):
        DesignMap.load(tmp_path / "bad.parquet")


def test_repeat_costs_nothing_and_interrupted_map_resumes(tmp_path):
    ds = small_grid()
    ref = build_map(ds, SPEC, engine="serial", cache_dir=False)

    def stop_after_3(done, total):
        if done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        build_map(ds, SPEC, executor=SerialExecutor(), cache_dir=tmp_path,
                  progress=stop_after_3)
    cache = DesignCache(tmp_path, SPEC)
    assert len(cache) == 3  # every design finished before the interrupt is kept
    m = build_map(ds, SPEC, engine="serial", cache_dir=tmp_path)
    assert m.meta["cached"] == 3 and m.meta["evaluated"] == len(ds) - 3
    assert m.equals(ref)
    again = build_map(ds, SPEC, executor=NoSubmit(), cache_dir=tmp_path)
    assert again.meta["evaluated"] == 0 and again.equals(ref)
    # a half-written cache file is recomputed, not trusted
    cache.path(ds[0].design_hash()).write_text('{"design_hash": ')
    m2 = build_map(ds, SPEC, engine="serial", cache_dir=tmp_path)
    assert m2.meta["evaluated"] == 1 and m2.equals(ref)
    # another spec does not reuse these entries
    other = MapSpec(p_kpa=(50.0,), eps=(0.05,))
    assert build_map(ds[:1], other, engine="serial", cache_dir=tmp_path).meta["evaluated"] == 1


def test_killed_map_redoes_only_the_designs_in_flight(tmp_path):
    ds = grid(BASE, {"h_over_r": [1.0, 1.5, 2.0, 2.5, 3.0], "alpha_deg": np.linspace(0, 150, 12)})
    spec = MapSpec(p_kpa=(20.0, 50.0), eps=(0.05, 0.1))
    cache = DesignCache(tmp_path / "cache", spec)
    cmd = [sys.executable, "-m", "hpam_core", "map", "build", "--out",
           str(tmp_path / "m.parquet"), "--n-joints", "10", "--h-over-r", "1:3:5",
           "--alpha-deg", "0:150:12", "--p-kpa", "20,50", "--eps", "0.05,0.1", "--engine",
           "process", "--workers", "1", "--cache", str(tmp_path / "cache"), "--no-progress"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while len(cache) < 5 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)  # the map and its worker, mid-run
    finally:
        proc.wait()
    done = len(cache)
    assert 5 <= done < len(ds), "the map was not stopped midway"
    m = build_map(ds, spec, engine="serial", cache_dir=tmp_path / "cache")
    assert m.meta["cached"] == done and m.meta["evaluated"] == len(ds) - done
    assert m.equals(build_map(ds, spec, engine="serial", cache_dir=False))


def test_serial_process_pool_and_dask_maps_are_identical():
    ds = small_grid()
    ref = build_map(ds, SPEC, engine="serial", cache_dir=False)
    pool = build_map(ds, SPEC, engine="process", workers=2, cache_dir=False)
    assert pool.meta["engine"] == "process" and pool.equals(ref)
    local = build_map(ds, SPEC, engine="dask", workers=1, cache_dir=False, batch=3)
    assert local.meta["engine"] == "dask" and local.equals(ref)
    # a running cluster reached by its scheduler address (loopback only)
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0", silence_logs=40) as cluster:
        remote = build_map(ds, SPEC, scheduler=cluster.scheduler_address, cache_dir=False)
    assert remote.meta["workers"] == 2 and remote.equals(ref)


def test_executor_choice_is_validated():
    for kw, msg in (({"engine": "threads"}, "engine must be one of"),
                    ({"engine": "process", "workers": 0}, "workers must be an integer >= 1"),
                    ({"engine": "process", "scheduler": "tcp://127.0.0.1:8786"},
                     "needs engine 'dask'")):
        with pytest.raises(ValueError, match=msg), open_executor(**kw):
            pass


def test_pareto_front_is_the_non_dominated_set():
    s = np.array([1.0, 2.0, 3.0, 2.0, 0.5, 3.0])
    f = np.array([5.0, 4.0, 1.0, 3.0, 6.0, 0.5])
    front = pareto_front(s, f)
    assert front.tolist() == [4, 0, 1, 2]  # ordered by stroke; 3 and 5 are dominated
    rng = np.random.default_rng(0)
    s, f = rng.random(200), rng.random(200)
    front = set(pareto_front(s, f).tolist())
    for k in range(200):  # brute force: dominated iff some point is >= in both, > in one
        dom = np.any((s >= s[k]) & (f >= f[k]) & ((s > s[k]) | (f > f[k])))
        assert (k in front) == (not dom)


def test_plane_and_stroke_force_read_the_map():
    m = build_map(small_grid(), SPEC, engine="serial", cache_dir=False)
    pl = plane(m, "eps_max", p_kpa=50.0, t_mm=1.0)
    assert pl.z.shape == (2, 2)
    w = m.where(point="max", p_kpa=50.0, t_mm=1.0, h_over_r=2.0, alpha_deg=90.0)
    assert pl.z[1, 1] == w["eps_max"][0]
    with pytest.raises(ValueError, match="several designs"):
        plane(m, "eps_max", p_kpa=50.0)  # t_mm varies and is not fixed
    with pytest.raises(ValueError, match="not in the map"):
        plane(m, "force_n", p_kpa=50.0, eps=0.07, t_mm=0.0)
    sf = stroke_force(m, p_kpa=50.0, eps=0.05, h_max_limit_mm=30.0)
    assert np.all(sf.h_max_mm[sf.inside] <= 30.0) and sf.inside.sum() == 4
    assert np.allclose(sf.stroke_mm, sf.eps_max * sf.h_max_mm)


def test_map_cli_build_info_plot(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "m.parquet"
    args = ["map", "build", "--out", str(out), "--n-joints", "10", "--h-over-r", "1,2",
            "--alpha-deg", "30,90", "--p-kpa", "50", "--eps", "0.05", "--engine", "serial",
            "--no-cache", "--no-progress"]
    assert main(args) == 0
    assert "4 designs" in capsys.readouterr().out
    assert main(["map", "info", str(out)]) == 0
    assert "spec key" in capsys.readouterr().out
    assert main(["map", "plot", str(out), "--p-kpa", "50", "--out", str(tmp_path / "f"),
                 "--h-max-limit-mm", "40"]) == 0
    assert len(list((tmp_path / "f").glob("*.png"))) == 4
    assert main(["map", "build", "--out", str(tmp_path / "s.parquet"), "--sample", "3",
                 "--alpha-deg", "0:150", "--n-fibers", "30:90", "--n-joints", "10", "--p-kpa",
                 "50", "--eps", "0.05", "--engine", "serial", "--no-cache", "--no-progress"]) == 0
    s = DesignMap.load(tmp_path / "s.parquet")
    assert s.n_designs == 3 and set(s.columns["n_joints"]) == {10}
    capsys.readouterr()
    assert main(["map", "build", "--out", str(out), "--alpha-deg", "0:x:3"]) == 2
    assert "axis values must be" in capsys.readouterr().err
    assert main(["map", "plot", str(out), "--p-kpa", "30", "--out", str(tmp_path)]) == 2
    assert "not in the map" in capsys.readouterr().err


def test_auto_engine_is_serial_or_the_pool_on_one_machine(monkeypatch):
    """``auto`` started a Dask LocalCluster whenever Dask was installed: 2 designs took 5.7 s
    against well under 1 s serially. Now Dask only for a scheduler address; a small map stays in
    this process; a long one goes to the pool after its first designs, with the same rows."""
    from hpam_core.infra.executors import resolve_engine
    from hpam_core.maps import run

    assert resolve_engine("auto", workers=2) == "process"
    assert resolve_engine("auto", workers=1) == "serial"
    assert resolve_engine("auto", scheduler="tcp://127.0.0.1:8786") == "dask"
    ds = small_grid()
    ref = build_map(ds, SPEC, engine="serial", cache_dir=False)
    small = build_map(ds[:2], SPEC, workers=2, cache_dir=False)
    assert small.meta["engine"] == "serial" and small.meta["workers"] == 1
    assert small.equals(build_map(ds[:2], SPEC, engine="serial", cache_dir=False))
    # the pool when the rest is estimated long: here forced (any estimate exceeds 0 s), on a
    # machine whose other CPUs the probe found idle
    monkeypatch.setattr(run, "AUTO_PROBE_S", 0.0)
    monkeypatch.setattr(run, "POOL_START_S", 0.0)
    ncpu = run.os.cpu_count() or 1
    idle = iter(range(0, 10**9, 10**6))  # every read: another 1e6 s idle, all CPUs free
    monkeypatch.setattr(run, "_idle_cpu_s", lambda: float(next(idle)))
    seen = []
    long = build_map(ds, SPEC, workers=2, cache_dir=False, progress=lambda d, n: seen.append(d))
    assert long.meta["engine"] == "serial+process" and long.meta["workers"] == min(2, ncpu)
    assert long.meta["evaluated"] == len(ds) and long.equals(ref)
    assert seen[:2] == [0, 1] and seen[-1] == len(ds)  # the first design here, then the pool
    # a machine whose cores are busy (nothing idle during the probe): no pool (it would only
    # queue behind the others)
    monkeypatch.setattr(run, "_idle_cpu_s", lambda: 5.0)
    busy = build_map(ds, SPEC, workers=2, cache_dir=False)
    assert busy.meta["engine"] == "serial" and busy.equals(ref)
    # without /proc/stat: the load average
    monkeypatch.setattr(run, "_idle_cpu_s", lambda: None)
    monkeypatch.setattr(run.os, "getloadavg", lambda: (2.0 * ncpu, 0, 0))
    assert build_map(ds, SPEC, workers=2, cache_dir=False).meta["engine"] == "serial"
    monkeypatch.setattr(run.os, "getloadavg", lambda: (1.0, 0.0, 0.0))  # only this process
    assert run._free_cpus_by_load() == ncpu
    assert small.meta["engine"] == "serial"


def test_auto_takes_the_pool_when_it_saves_more_than_its_start():
    """``auto`` kept 400 designs serial though the pool was 2x faster: it wanted more than 3 s
    of estimated work, and it read free CPUs off the 1-minute load average, which a previous
    build's workers keep up for a minute. Now the saving x (1 - 1/k) is weighed against the
    pool's measured start (POOL_START_S) and the free CPUs are measured during the probe."""
    from hpam_core.maps import run

    per = 0.02  # s a design (N = 4, one pressure, one contraction, this machine)
    assert run.choose_engine(per, 375, 2, 2.0) == ("process", 2)  # 400 designs less the probe
    assert run.choose_engine(per, 60, 2, 2.0) == ("process", 2)  # 1.2 s: on main serial
    assert run.choose_engine(per, 7, 2, 2.0) == ("serial", 1)  # saves 0.07 s < 2 x start
    assert run.choose_engine(per, 375, 2, 1.4) == ("serial", 1)  # no second CPU free
    assert run.choose_engine(per, 375, 1, 2.0) == ("serial", 1)  # one worker asked
    assert run.choose_engine(per, 10_000, 8, 3.0) == ("process", 3)  # as many as are free
    assert run.choose_engine(per, 2, 8, 8.0) == ("serial", 1)  # 2 designs never pay
    saving = 60 * per * (1 - 1 / 2)
    assert saving > run.POOL_GAIN_MARGIN * run.POOL_START_S  # the 60-design case, by the rule


def test_a_sampled_map_is_plotted_as_scattered_designs_never_as_failures(monkeypatch, tmp_path):
    """``map build --sample 12`` then ``map plot``: on main no contours and 132 red crosses "no
    converged solve" on the outer product of the sampled values, cells never evaluated (0 failed
    in the map). Checked on the drawn data: the figure's artists, not its pixels."""
    pytest.importorskip("matplotlib")
    from matplotlib.tri import TriContourSet

    from hpam_core.maps import plots

    ds = sample(BASE.with_(n_joints=8), {"h_over_r": (1.0, 4.0), "alpha_deg": (30.0, 120.0)},
                12, seed=0)
    m = build_map(ds, MapSpec(p_kpa=(50.0,), eps=(0.05,)), engine="serial", cache_dir=False)
    pl = plane(m, "eps_max", p_kpa=50.0)
    assert not pl.is_grid and pl.evaluated.sum() == 12 and pl.z.size == 144
    n_failed = int((~m.where(point="max", p_kpa=50.0)["ok"]).sum())
    assert int(pl.failed.sum()) == n_failed  # never evaluated is not failed
    assert np.isfinite(pl.points_z).sum() == 12 - n_failed
    figs = []
    monkeypatch.setattr(plots, "save_figure", lambda fig, path, **kw: figs.append(fig) or path)
    plots.plot_plane(m, tmp_path / "p.png", "eps_max", p_kpa=50.0)
    ax = figs[0].axes[0]
    crosses = [ln for ln in ax.lines if ln.get_label().startswith("no converged solve")]
    assert sum(len(ln.get_xdata()) for ln in crosses) == n_failed
    assert any(isinstance(c, TriContourSet) for c in ax.collections)  # contours over the designs
    dots = [c for c in ax.collections if c.get_label().startswith("designs")]
    np.testing.assert_allclose(np.sort(dots[0].get_offsets()[:, 0]),
                               np.sort(pl.points_alpha_deg[np.isfinite(pl.points_z)]))
    # a grid keeps its contours on the grid, crosses only at designs that failed
    g = build_map(small_grid()[:4], MapSpec(p_kpa=(50.0,), eps=(0.05,)), engine="serial",
                  cache_dir=False)
    gp = plane(g, "eps_max", p_kpa=50.0, t_mm=0.0)
    assert gp.is_grid and not gp.failed.any()
