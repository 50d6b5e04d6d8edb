"""Force tables: accuracy against direct solves, lookup conventions, persistence, cache, CLI."""

from __future__ import annotations

import json
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from hpam_core import paper_design, preset, solve
from hpam_core.model.spec import ModelSpec
from hpam_core.table import (
    FORMAT_VERSION,
    ForceTable,
    get_table,
    shipped_tables_dir,
    table_filename,
)

SMALL = {"n_p": 8, "n_eps": 8}


@pytest.fixture(scope="module")
def design():
    return preset("table1-a60")


@pytest.fixture(scope="module")
def table(design):
    with ThreadPoolExecutor(max_workers=1) as ex:
        return ForceTable.build(design, executor=ex, **SMALL)


# ---- accuracy against the solver ------------------------------------------------------------


@pytest.mark.parametrize("p, frac", [(7.0, 0.15), (23.0, 0.5), (41.0, 0.8), (12.0, 0.3)])
def test_lookup_matches_direct_solve(table, design, p, frac):
    em = solve(design, p).eps
    assert float(table.eps_max(p)) == pytest.approx(em, rel=5e-3)
    ref = solve(design, p, eps=frac * em)
    F, dF, r = table.lookup(frac * em, p)
    # a coarse 8 x 8 table is still within about 1 %
    assert float(F) == pytest.approx(ref.force_n, rel=1e-2)
    assert float(r) == pytest.approx(ref.r_max_mm, rel=1e-2)
    assert float(table.volume_mm3(frac * em, p)) == pytest.approx(ref.volume_mm3, rel=1e-2)
    assert dF < 0


def test_nodes_are_reproduced(table):
    # at the grid nodes the interpolant is the tabulated value (to rounding)
    p = table.p_nodes_kpa[1:-1][:, None]
    em = table.eps_max_nodes[1:-1][:, None]
    eps = em * table.u_nodes[None, :-1] ** 2
    F, _, r = table.lookup(eps, p)
    np.testing.assert_allclose(F * np.sqrt(eps) / p, table.g_nodes[1:-1, :-1], rtol=1e-9)
    np.testing.assert_allclose(r, table.r_max_nodes[1:-1, :-1], rtol=1e-12)
    np.testing.assert_allclose(table.eps_max(p[:, 0]), em[:, 0], rtol=1e-12)


def test_stiffness_is_the_derivative_of_force(table):
    rng = np.random.default_rng(3)
    p = rng.uniform(0.5, 50.0, 50)
    eps = rng.uniform(0.05, 0.95, 50) * table.eps_max(p)
    h = 1e-7
    F, dF, _ = table.lookup(eps, p)
    fd = (table.lookup(eps + h, p)[0] - table.lookup(eps - h, p)[0]) / (2 * h)
    np.testing.assert_allclose(dF, fd, rtol=1e-5)
    assert np.all(F > 0) and np.all(dF < 0)


def test_force_decreases_with_contraction_and_rises_with_pressure(table):
    p = np.linspace(1.0, 50.0, 25)[:, None]
    u = np.linspace(0.15, 0.99, 60)[None, :]
    F = table.force_n(u**2 * table.eps_max(p), p)
    assert np.all(np.diff(F, axis=1) < 0)
    F2 = table.force_n(0.05, p[:, 0])
    assert np.all(np.diff(F2) > 0)
    em = table.eps_max(np.linspace(0.0, 50.0, 400))
    assert em[0] == 0.0 and np.all(np.diff(em) > 0)


# ---- conventions ------------------------------------------------------------------------------


def test_no_push_beyond_eps_max(table):
    p = np.array([5.0, 20.0, 50.0])
    em = table.eps_max(p)
    for e in (em, em * 1.01, em + 0.1, np.full(3, 0.99)):
        F, dF, r = table.lookup(e, p)
        assert np.all(F == 0.0) and np.all(dF == 0.0)
        np.testing.assert_allclose(r, table.lookup(em, p)[2])
    # just below eps_max the force is small and positive
    F = table.force_n(em * 0.999, p)
    assert np.all(F > 0) and np.all(F < 0.01 * table.force_n(0.5 * em, p))


def test_zero_pressure(table, design):
    F, dF, r = table.lookup(np.array([-0.05, 0.0, 0.01, 0.3]), 0.0)
    assert np.all(F == 0.0) and np.all(dF == 0.0)
    np.testing.assert_allclose(r, design.r_mm)
    assert float(table.eps_max(0.0)) == 0.0
    # continuity from above
    assert float(table.force_n(0.001, 1e-4)) < 0.05
    assert float(table.lookup(0.001, 1e-4)[2]) == pytest.approx(design.r_mm, abs=0.05)


def test_stretched_and_tiny_contraction_clamp_to_floor(table):
    p = 30.0
    floor = float(table.eps_floor(p))
    assert floor == pytest.approx(float(table.eps_max(p)) / table.n_eps**2)
    at_floor = table.lookup(floor, p)
    for e in (-0.2, 0.0, 0.5 * floor):
        got = table.lookup(e, p)
        for a, b in zip(got, at_floor):
            assert float(a) == pytest.approx(float(b), rel=1e-12)
    assert float(at_floor[0]) > float(table.force_n(2 * floor, p))
    assert np.isfinite(at_floor[1]) and float(at_floor[1]) < 0


def test_shapes_broadcast(table):
    F, dF, r = table.lookup(0.05, 10.0)
    assert F.shape == dF.shape == r.shape == ()
    eps = np.linspace(0.01, 0.2, 4)
    p = np.array([[1.0], [10.0], [50.0]])
    F, dF, r = table.lookup(eps, p)
    assert F.shape == dF.shape == r.shape == (3, 4)
    assert table.volume_mm3(eps, p).shape == (3, 4)
    assert table.eps_max(p).shape == (3, 1)
    np.testing.assert_allclose(F[1], table.force_n(eps, np.full(4, 10.0)))
    F16 = table.lookup(np.full(16, 0.1), np.full(16, 20.0))[0]
    assert F16.shape == (16,) and np.all(F16 == F16[0])


@pytest.mark.parametrize(
    "eps, p, match",
    [
        (np.nan, 10.0, "eps"),
        (np.inf, 10.0, "eps"),
        ([0.1, np.nan], 10.0, "eps"),
        (0.1, np.nan, "p_kpa"),
        (0.1, -1.0, "p_kpa"),
        (0.1, 50.5, "p_kpa"),
        (np.zeros(3), np.zeros(4), "eps shape"),
        ("a", 1.0, "eps"),
    ],
)
def test_bad_input_raises(table, eps, p, match):
    with pytest.raises(ValueError, match=match):
        table.lookup(eps, p)


def test_p_kpa_max_itself_is_allowed(table):
    F, _dF, _r = table.lookup(0.1, table.p_kpa_max)
    F2 = table.force_n(0.1, table.p_kpa_max * (1 - 1e-9))
    assert float(F) == pytest.approx(float(F2), rel=1e-6)


def test_rigid_design_force_is_proportional_to_pressure():
    # t = 0, no bending: the shape does not depend on p and F = p g(eps) exactly
    d = paper_design(3.0, 60.0, fiber_bending=False)
    with ThreadPoolExecutor(max_workers=1) as ex:
        t = ForceTable.build(d, n_p=4, n_eps=6, executor=ex)
    np.testing.assert_allclose(t.eps_max_nodes, t.eps_max_nodes[1], rtol=1e-8)
    eps = np.array([0.05, 0.1, 0.2])
    f10, f40 = t.force_n(eps, 10.0), t.force_n(eps, 40.0)
    np.testing.assert_allclose(f40 / 40.0, f10 / 10.0, rtol=2e-3)
    ref = solve(d, 25.0, eps=0.1).force_n
    assert float(t.force_n(0.1, 25.0)) == pytest.approx(ref, rel=2e-3)


def test_build_validates_resolution(design):
    for kw, name in (({"n_p": 2}, "n_p"), ({"n_eps": 1.5}, "n_eps"), ({"p_kpa_max": -1}, "p_kpa_max"),
                     ({"p_scale_kpa": 0}, "p_scale_kpa")):
        with pytest.raises(ValueError, match=name):
            ForceTable.build(design, **kw)
    with pytest.raises(ValueError, match="design"):
        ForceTable.build("table1-a60")


def test_keep_joints_and_progress():
    d = paper_design(2.0, 90.0, fiber_bending=False)
    calls = []
    with ThreadPoolExecutor(max_workers=1) as ex:
        t = ForceTable.build(d, n_p=3, n_eps=4, executor=ex, keep_joints=True,
                             progress=lambda a, b: calls.append((a, b)), chunks=3)
    assert calls[-1] == (3, 3) and len(calls) == 3
    assert t.joints.shape == (4, 4, d.n_joints, 3)
    h = d.h_max_mm * (1 - t.eps_max_nodes[1:, None] * t.u_nodes[None, :] ** 2)
    np.testing.assert_allclose(t.joints[1:, :, -1, 2], h, rtol=1e-9)
    # t = 0 without bending: the shape does not depend on p, so the p = 0 row is the p_1 row
    np.testing.assert_array_equal(t.joints[0], t.joints[1])


# ---- persistence ------------------------------------------------------------------------------


def test_save_load_round_trip(table, design, tmp_path):
    path = table.save(tmp_path / "t.npz")
    assert [p.name for p in tmp_path.iterdir()] == ["t.npz"]  # no temporary file left
    back = ForceTable.load(path, design=design)
    assert back.content_hash == table.content_hash
    eps, p = np.array([0.0, 0.02, 0.1, 0.2]), np.array([0.0, 3.0, 25.0, 50.0])
    for a, b in zip(back.lookup(eps, p), table.lookup(eps, p)):
        np.testing.assert_array_equal(a, b)
    assert back.design == design and back.resolution == table.resolution
    with np.load(path, allow_pickle=False) as z:  # nothing pickled in the file
        meta = json.loads(str(z["meta_json"]))
    assert meta["format_version"] == FORMAT_VERSION
    assert meta["design_hash"] == design.design_hash()
    assert meta["package_version"] and meta["solver"]["method"] == "newton"


def test_load_rejects_other_design(table, tmp_path):
    path = table.save(tmp_path / "t.npz")
    with pytest.raises(ValueError, match="built for design"):
        ForceTable.load(path, design=preset("table1-a90"))


def _rewrite(path: Path, change):
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    np.savez(path, **arrays)


def test_load_rejects_other_format_version(table, tmp_path):
    path = table.save(tmp_path / "t.npz")

    def bump(a):
        meta = json.loads(str(a["meta_json"]))
        meta["format_version"] = FORMAT_VERSION + 1
        a["meta_json"] = np.array(json.dumps(meta))

    _rewrite(path, bump)
    with pytest.raises(ValueError, match="format version"):
        ForceTable.load(path)


def test_load_rejects_tampered_content(table, tmp_path):
    path = table.save(tmp_path / "t.npz")

    def tamper(a):
        a["g_nodes"] = a["g_nodes"] * 1.01

    _rewrite(path, tamper)
    with pytest.raises(ValueError, match="content hash"):
        ForceTable.load(path)


def test_load_rejects_non_tables(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="not a readable force table"):
        ForceTable.load(bad)
    np.savez(tmp_path / "other.npz", x=np.arange(3))
    with pytest.raises(ValueError, match="not a force table"):
        ForceTable.load(tmp_path / "other.npz")
    # an object array cannot be loaded: nothing is ever unpickled
    np.save(tmp_path / "obj.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    os.replace(tmp_path / "obj.npy", tmp_path / "obj.npz")
    with pytest.raises(ValueError):
        ForceTable.load(tmp_path / "obj.npz")


def test_interrupted_save_keeps_old_file(table, tmp_path, monkeypatch):
    path = table.save(tmp_path / "t.npz")
    before = path.read_bytes()

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(KeyboardInterrupt):
        table.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["t.npz"]


# ---- cache ------------------------------------------------------------------------------------


@pytest.fixture
def builds(tmp_path, monkeypatch):
    """The keyword arguments of every ``ForceTable.build`` (each run on one thread) while the
    cache is ``tmp_path``."""
    monkeypatch.setenv("HPAM_CACHE_DIR", str(tmp_path))
    built = []
    real = ForceTable.build.__func__

    def counting(cls, design, **kw):
        built.append({**kw, "model": design})
        with ThreadPoolExecutor(max_workers=1) as ex:
            return real(cls, design, **{**kw, "executor": ex})

    monkeypatch.setattr(ForceTable, "build", classmethod(counting))
    return built


def test_get_table_builds_once_then_reads_cache(tmp_path, builds):
    d = paper_design(2.0, 30.0, fiber_bending=False)
    built = builds
    t1 = get_table(d, n_p=3, n_eps=4)
    assert len(built) == 1
    assert (tmp_path / table_filename(d, n_p=3, n_eps=4)).is_file()
    t2 = get_table(d, n_p=3, n_eps=4)
    assert len(built) == 1 and t2.content_hash == t1.content_hash
    get_table(d, n_p=3, n_eps=5)  # another resolution is another entry
    assert len(built) == 2
    # a corrupt cache file is rebuilt
    (tmp_path / table_filename(d, n_p=3, n_eps=4)).write_bytes(b"junk")
    get_table(d, n_p=3, n_eps=4)
    assert len(built) == 3
    with pytest.raises(ValueError, match="resolution"):
        get_table(d, n_q=3)


def test_get_table_caches_confined_and_elastic_tables_by_their_options(tmp_path, builds):
    d = paper_design(2.0, 30.0, fiber_bending=False)
    built = builds
    res = {"n_p": 3, "n_eps": 4}
    R = 1.05 * d.r_mm
    free = get_table(d, **res)
    confined = get_table(d, options={"pipe_radius_mm": R}, **res)
    # the former options reach the build as a spec (hpam_core.model.spec.ModelSpec)
    assert [kw["model"] for kw in built] == [ModelSpec(d), ModelSpec(d, pipe_radius_mm=R)]
    assert all(kw.get("options") is None for kw in built)
    assert confined.pipe_radius_mm == R and free.pipe_radius_mm is None
    names = {table_filename(d, **res), table_filename(d, options={"pipe_radius_mm": R}, **res)}
    assert len(names) == 2 and all((tmp_path / n).is_file() for n in names)
    # a second call is a cache hit: same content, nothing built
    again = get_table(d, options={"pipe_radius_mm": R}, **res)
    assert len(built) == 2 and again.content_hash == confined.content_hash
    assert np.array_equal(again.wall_force_n(0.05, 20.0), confined.wall_force_n(0.05, 20.0))
    # a changed option is a miss: another radius, elastic fibers, both
    get_table(d, options={"pipe_radius_mm": R + 0.5}, **res)
    elastic = get_table(d, options={"fiber_compliance": True}, **res)
    get_table(d, options={"fiber_compliance": True, "pipe_radius_mm": R}, **res)
    assert len(built) == 5 and elastic.fiber_compliance and not free.fiber_compliance
    assert get_table(d, options={"fiber_compliance": True}, **res).content_hash == \
        elastic.content_hash and len(built) == 5
    # the defaults spelled out are the free table: its cache entry, not a new one
    plain = get_table(d, options={"fiber_compliance": False, "pipe_radius_mm": None}, **res)
    assert len(built) == 5 and plain.content_hash == free.content_hash
    # a file under the name whose options do not match is rebuilt, not trusted
    (tmp_path / table_filename(d, options={"pipe_radius_mm": R}, **res)).write_bytes(
        (tmp_path / table_filename(d, **res)).read_bytes())
    assert get_table(d, options={"pipe_radius_mm": R}, **res).pipe_radius_mm == R
    assert len(built) == 6
    with pytest.raises(ValueError, match="unknown table options"):
        get_table(d, options={"tol": 1e-6}, **res)
    with pytest.raises(ValueError, match="pipe_radius_mm"):
        get_table(d, options={"pipe_radius_mm": -1.0}, **res)
    with pytest.raises(ValueError, match="fiber_compliance"):
        get_table(d, options={"fiber_compliance": "yes"}, **res)


# ---- shipped tables ---------------------------------------------------------------------------


PRESETS = ("table1-a60", "table1-a90", "table1-a120")


def test_shipped_tables_exist_and_load():
    root = shipped_tables_dir()
    assert root is not None, "hpam_core/table/shipped not found"
    for name in PRESETS:
        d = preset(name)
        t = get_table(d, use_shipped=True)  # found without building: shipped, default resolution
        assert (root / table_filename(d)).is_file()
        assert t.design == d
        assert (root / table_filename(d)).stat().st_size < 200_000


def test_low_resolution_rebuild_agrees_with_shipped(table, design):
    shipped = ForceTable.load(shipped_tables_dir() / table_filename(design), design=design)
    rng = np.random.default_rng(7)
    p = rng.uniform(1.0, 50.0, 300)
    eps = rng.uniform(0.02, 0.9, 300) * shipped.eps_max(p)
    Fs, dFs, rs = shipped.lookup(eps, p)
    Fl, dFl, rl = table.lookup(eps, p)
    np.testing.assert_allclose(Fl, Fs, rtol=1e-2)
    np.testing.assert_allclose(rl, rs, rtol=1e-2)
    np.testing.assert_allclose(dFl, dFs, rtol=5e-2)
    np.testing.assert_allclose(table.eps_max(p), shipped.eps_max(p), rtol=5e-3)


# ---- CLI --------------------------------------------------------------------------------------


def test_cli_build_and_info(tmp_path, capsys):
    from hpam_core.cli import main

    out = tmp_path / "a90.npz"
    rc = main(["table", "build", "--preset", "table1-a90", "--t-mm", "0", "--no-bending",
               "--n-p", "3", "--n-eps", "4", "--out", str(out), "--no-progress"])
    assert rc == 0 and out.is_file()
    rc = main(["table", "info", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and "alpha=90 deg" in text and "3 pressures" in text
    assert main(["table", "info", str(tmp_path / "missing.npz")]) == 2
