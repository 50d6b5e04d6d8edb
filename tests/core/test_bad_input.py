"""Bad input is a ValueError naming the argument (never a raw TypeError, OverflowError or
AttributeError), and a malformed table file is a ValueError that get_table answers by
rebuilding."""

import json

import numpy as np
import pytest

from hpam_core import MuscleDesign, max_contraction, preset, solve, sweep
from hpam_core.cli import main
from hpam_core.table import ForceTable, get_table, table_filename


@pytest.mark.parametrize("field, value", [
    ("fiber_bending", "False"), ("fiber_bending", 0), ("fiber_bending", None),
    ("n_joints", float("inf")), ("n_joints", None), ("n_joints", float("nan")),
    ("n_joints", "30"), ("n_joints", 2.5), ("n_joints", True),
    ("n_fibers", float("inf")), ("n_fibers", -1),
    # a length given as a string or a flag is a mistake, not a number to convert
    ("r_mm", "25"), ("r_mm", True), ("h_max_mm", b"50"), ("alpha_deg", "60"),
    ("t_mm", np.True_), ("fiber_modulus_mpa", "29000"),
])
def test_design_fields_of_the_wrong_kind_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        MuscleDesign(**{field: value})


def test_negative_zero_is_zero_one_hash_one_cache_entry():
    a, b = MuscleDesign(alpha_deg=-0.0), MuscleDesign(alpha_deg=0.0)
    assert a == b and a.design_hash() == b.design_hash()
    assert table_filename(a) == table_filename(b)
    assert MuscleDesign(t_mm=-0.0).design_hash() == MuscleDesign(t_mm=0.0).design_hash()
    assert MuscleDesign(n_joints=30.0).n_joints == 30  # an integral float is that integer
    assert MuscleDesign(fiber_bending=np.bool_(False)).fiber_bending is False


@pytest.mark.parametrize("kw, name", [
    ({"eps": [0.1]}, "eps"), ({"eps": np.array([0.1])}, "eps"), ({"eps": "0.1"}, "eps"),
    ({"h_mm": [40.0]}, "h_mm"),
    ({"options": {"tol": "1e-9"}}, "options tol"), ({"options": {"maxiter": "50"}}, "maxiter"),
    ({"options": {"maxiter": 0}}, "maxiter"), ({"options": {"eig": "yes"}}, "options eig"),
    ({"options": {"ctol": float("nan")}}, "ctol"), ({"options": {"jac": "3-point"}}, "jac"),
    ({"options": {"linalg": "sparse"}}, "linalg"), ({"options": "tol=1e-9"}, "options"),
])
def test_solve_names_the_bad_argument(kw, name):
    with pytest.raises(ValueError, match=name):
        solve(preset("table1-a60").with_(n_joints=8), 50.0, **kw)


@pytest.mark.parametrize("call, name", [
    (lambda d: sweep(d, 50.0, n="4"), "^n must be an integer"),
    (lambda d: sweep(d, 50.0, n=float("inf")), "^n must be an integer"),
    (lambda d: sweep(d, 50.0, n=0), "^n must be an integer"),
    (lambda d: sweep(d, "50", n=4), "^p_kpa must be a real number"),
    (lambda d: sweep(d, float("nan"), n=4), "^p_kpa must be finite"),
    (lambda d: sweep(d, 50.0, n=4, options="tol=1e-9"), "^options must be a dict"),
    (lambda d: max_contraction(d, "x"), "^p_kpa must be a real number"),
    (lambda d: solve(d, "50"), "^p_kpa must be a real number"),
    (lambda d: get_table(d, options="fiber_compliance"), "^options must be a dict"),
])
def test_sweeps_and_tables_name_the_bad_argument(call, name):
    """What solve names, the sweep, the maximum contraction and the table cache name too, before
    any solve (not a TypeError from inside it)."""
    with pytest.raises(ValueError, match=name):
        call(preset("table1-a60").with_(n_joints=8))


def test_numpy_scalars_are_still_accepted():
    d = preset("table1-a60").with_(n_joints=8)
    r = solve(d, 50.0, eps=np.float64(0.1), options={"maxiter": np.int64(100), "eig": np.True_})
    assert r.success and r.tangent_max_eig is not None
    assert r.eps == pytest.approx(0.1)
    assert MuscleDesign(r_mm=np.float32(25.0), n_joints=np.int64(30)).r_mm == 25.0
    s = sweep(d, np.float64(50.0), n=np.int64(3))
    assert s.eps.shape == (3,)


def test_empty_lookups_name_the_empty_argument():
    t = get_table(preset("table1-a60"))
    for call, name in [
        (lambda: t.lookup([], 10.0), "eps"), (lambda: t.lookup(0.1, []), "p_kpa"),
        (lambda: t.volume_mm3(np.zeros((0, 3)), 10.0), "eps"),
        (lambda: t.force_n(0.1, np.zeros(0)), "p_kpa"), (lambda: t.eps_max([]), "p_kpa"),
    ]:
        with pytest.raises(ValueError, match=f"^{name} is empty"):
            call()


# ---- malformed table files whose content hash matches ---------------------------------------
def _write(path, meta, arrays):
    """A table file as save_table writes it, with the content hash recomputed over ``meta``."""
    from hpam_core.table.storage import content_hash

    meta = dict(meta) if isinstance(meta, dict) else meta
    if isinstance(meta, dict):
        meta["content_hash"] = content_hash(meta, arrays)
    np.savez(path, meta_json=np.array(json.dumps(meta)), **arrays)


def _small_table():
    return ForceTable.build(preset("table1-a60").with_(n_joints=8), n_p=3, n_eps=4,
                            executor=None)


MALFORMED = {
    "meta is a list": lambda m: [1, 2],
    "no resolution": lambda m: {k: v for k, v in m.items() if k != "resolution"},
    "resolution a string": lambda m: {**m, "resolution": "20x32"},
    "resolution numbers as words": lambda m: {**m, "resolution": {**m["resolution"],
                                                                  "p_kpa_max": "fifty"}},
    "design a string": lambda m: {**m, "design": "table1-a60"},
    "design's ogden a number": lambda m: {**m, "design": {**m["design"], "ogden": 3}},
    "design's n_joints inf": lambda m: {**m, "design": {**m["design"], "n_joints": 1e400}},
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_metadata_is_a_value_error(case, tmp_path):
    t = _small_table()
    path = tmp_path / "t.npz"
    _write(path, MALFORMED[case](dict(t.meta)), t._arrays())
    with pytest.raises(ValueError, match=str(path)):
        ForceTable.load(path)
    assert main(["table", "info", str(path)]) == 2  # one line, not a traceback


def test_a_file_that_is_not_an_archive_says_so(tmp_path, capsys):
    """A text file or a directory given as a table: one line naming the file and what a table
    is (numpy's own message suggests unpickling with allow_pickle, which would be wrong)."""
    text = tmp_path / "notes.npz"
    text.write_text("not a table\n")
    for bad, msg in ((text, "not an .npz archive"), (tmp_path, "is a directory")):
        with pytest.raises(ValueError, match=msg):
            ForceTable.load(bad)
        assert main(["table", "info", str(bad)]) == 2
        err = capsys.readouterr().err
        assert msg in err and "pickle" not in err and len(err.strip().splitlines()) == 1


def test_arrays_that_do_not_fit_the_metadata_are_a_value_error(tmp_path):
    t = _small_table()
    arrays = t._arrays()
    for name, bad in [("missing g_nodes", {k: v for k, v in arrays.items() if k != "g_nodes"}),
                      ("extra array", {**arrays, "extra": np.zeros(3)}),
                      ("g_nodes 1-D", {**arrays, "g_nodes": arrays["g_nodes"].ravel()})]:
        path = tmp_path / f"{name}.npz"
        _write(path, dict(t.meta), bad)
        with pytest.raises(ValueError, match="table"):
            ForceTable.load(path)


def test_odd_but_harmless_metadata_still_prints(tmp_path, capsys):
    t = _small_table()
    path = tmp_path / "t.npz"
    _write(path, {**t.meta, "build_seconds": "slow"}, t._arrays())
    assert main(["table", "info", str(path)]) == 0
    assert "in ? s" in capsys.readouterr().out


def test_get_table_rebuilds_a_malformed_cached_table(tmp_path, monkeypatch):
    monkeypatch.setenv("HPAM_CACHE_DIR", str(tmp_path))
    d = preset("table1-a60").with_(n_joints=8)
    t = get_table(d, n_p=3, n_eps=4)
    path = tmp_path / table_filename(d, n_p=3, n_eps=4)
    _write(path, {**t.meta, "design": "oops"}, t._arrays())
    built = []
    real_build = ForceTable.build

    def counting(*a, **k):
        built.append(1)
        return real_build(*a, **k)

    monkeypatch.setattr(ForceTable, "build", counting)
    t2 = get_table(d, n_p=3, n_eps=4)
    assert built == [1]
    np.testing.assert_array_equal(t2.g_nodes, t.g_nodes)
    assert ForceTable.load(path).design == d  # the rebuilt table replaced the bad file
