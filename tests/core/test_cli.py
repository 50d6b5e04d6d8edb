import re
import sys

import pytest

from hpam_core import preset, solve
from hpam_core.cli import main


def test_solve_command_prints_the_max_contraction(capsys):
    assert main(["solve", "--preset", "table1-a60", "--p-kpa", "50"]) == 0
    out = capsys.readouterr().out
    m = re.search(r"eps_max = ([0-9.]+)", out)
    assert m is not None
    assert float(m.group(1)) == round(solve(preset("table1-a60"), 50.0).eps, 5)
    assert "F_N" in out and "r_max_mm" in out and "expansion" in out


def test_bad_input_is_a_clear_error_not_a_traceback(capsys):
    assert main(["solve", "--alpha-deg", "200"]) == 2
    err = capsys.readouterr().err
    assert "alpha_deg must be in [0, 180)" in err
    assert main(["solve", "--p-kpa", "-5"]) == 2
    assert "p_kpa must be finite and > 0" in capsys.readouterr().err


def test_solve_rrd_and_replay_without_display(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    path = tmp_path / "fig8.rrd"
    assert main(["solve", "--n-joints", "10", "--rrd", str(path), "--frames", "3"]) == 0
    assert path.is_file()
    capsys.readouterr()
    assert main(["replay", str(path)]) == 2  # as hpam view: the viewer was asked for, not shown
    err = _one_line_error(capsys, "hpam replay: error: no display here")
    assert f"rerun {path}" in err and "--serve-web" in err
    assert main(["replay", str(tmp_path / "missing.rrd")]) == 2


# ---- help, version, entry points -------------------------------------------------------------
def test_version_flag_and_python_dash_m(capsys):
    import subprocess
    import sys
    from importlib.metadata import version

    import hpam_core

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"hpam {hpam_core.__version__}"
    assert version("hpam") == hpam_core.__version__  # one version, pyproject reads it from here
    r = subprocess.run([sys.executable, "-m", "hpam_core", "--version"], capture_output=True,
                       text=True, check=True)
    assert r.stdout.strip() == f"hpam {hpam_core.__version__}"


def test_top_level_help_lists_commands_without_internal_notes(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "hpam_core.cli.commands" not in out and "``" not in out
    for cmd in ("solve", "table", "plot", "replay"):
        assert cmd in out


@pytest.mark.parametrize("argv, shown", [
    (["solve"], ["(default: 50.0)", "(default: newton)", "(default: table1-a60)",
                 "(default: 40)"]),
    (["table", "build"], ["(default: 20)", "(default: 32)", "(default: 0.5)"]),
    (["plot"], ["(default: figures)", "(default: 40)"]),
])
def test_option_help_shows_defaults(argv, shown, capsys):
    with pytest.raises(SystemExit):
        main(argv + ["--help"])
    out = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    for s in shown:
        assert s in out
    assert "(default: None)" not in out and "(default: False)" not in out


def _all_parsers(parser, name="hpam"):
    """(name, parser) of every command and sub-command of ``parser``."""
    import argparse

    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _all_parsers(sub, f"{name} {sub_name}")


def test_every_command_shows_its_option_defaults():
    """Each option of each command that has a default shows it in ``--help`` (a parser with its
    own formatter_class, such as argparse's RawDescriptionHelpFormatter, would drop them)."""
    import argparse

    from hpam_core.cli import build_parser

    checked = 0
    for name, parser in _all_parsers(build_parser()):
        text = " ".join(parser.format_help().split())
        assert "(default: None)" not in text and "(default: [])" not in text, name
        for a in parser._actions:
            if (not a.option_strings or isinstance(a.default, bool) or a.default is None
                    or a.default == [] or a.default == argparse.SUPPRESS):
                continue
            shown = f"(default: {a.default})" in text or "default" in (a.help or "")
            assert shown, (name, a.option_strings, a.default)  # or the help says it in words
            checked += 1
    assert checked >= 20


def test_design_help_gives_the_default_limits():
    """``hpam design``'s limit options are None on the command line (a --spec may set them);
    their help gives the values used without either, from :class:`Limits` itself."""
    from hpam_core.cli import build_parser
    from hpam_core.inverse import DesignProblem, Limits

    parser = dict(_all_parsers(build_parser()))["hpam design"]
    text = " ".join(parser.format_help().split())
    lim = Limits()
    for value in (lim.r_max_mm, lim.h_max_mm, lim.p_kpa_max, lim.r_min_mm, lim.h_min_mm):
        assert f"default: {value:g}" in text, value
    for lo, hi in (lim.alpha_deg, lim.t_mm, lim.fiber_diameter_mm):
        assert f"default: {lo:g}:{hi:g}" in text, (lo, hi)
    assert "default: " + ",".join(str(n) for n in lim.n_fibers) in text
    from dataclasses import fields

    from hpam_core.model.design import PRESETS, preset

    base = next(f for f in fields(DesignProblem) if f.name == "base").default_factory()
    assert f"default: {next(k for k in PRESETS if preset(k) == base)}" in text


# ---- user errors: one line, non-zero exit, before the long work --------------------------------
def _one_line_error(capsys, prefix: str) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(prefix), err
    return err


@pytest.fixture
def no_long_work(monkeypatch):
    """Make the solve, the table build and the figures fail the test if they start."""
    import hpam_core.cli.commands.solve as solve_cmd
    from hpam_core.drawing import figures
    from hpam_core.table import ForceTable

    def started(*a, **k):
        raise AssertionError("the long work started before the path was checked")

    monkeypatch.setattr(solve_cmd, "sweep", started)
    monkeypatch.setattr(ForceTable, "build", started)
    monkeypatch.setattr(figures, "make_figures", started)


def test_unwritable_outputs_fail_before_the_work_starts(tmp_path, capsys, no_long_work):
    a_file = tmp_path / "file.rrd"
    a_file.write_bytes(b"x")
    a_dir = tmp_path / "dir.rrd"
    a_dir.mkdir()
    cases = [
        (["solve", "--rrd", str(a_dir)], "is a directory"),
        (["solve", "--rrd", str(a_file / "x.rrd")], "is not a directory"),
        (["solve", "--rrd", str(tmp_path / "x.txt")], "must end in .rrd"),
        (["solve", "--rrd", str(tmp_path / "x.rrd"), "--frames", "1"], "--frames must be >= 2"),
        (["table", "build", "--out", str(a_dir / "t")], "must end in .npz"),
        (["table", "build", "--out", str(a_file / "t.npz")], "is not a directory"),
        (["plot", "fig10", "--out", str(a_file)], "is not a directory"),
        (["plot", "workspace", "--out", str(a_file / "sub")], "is not a directory"),
        (["map", "build", "--out", str(a_file / "m.parquet")], "is not a directory"),
        (["design", "--stroke", "0.2@50", "--out", str(a_file)], "is not a directory"),
    ]
    for argv, msg in cases:
        assert main(argv) == 2, argv
        name = " ".join(argv[:2] if argv[0] in ("table", "map") else argv[:1])
        err = _one_line_error(capsys, f"hpam {name}: error: ")
        assert msg in err and "--" in err, (argv, err)
    npz_dir = tmp_path / "t.npz"
    npz_dir.mkdir()
    assert main(["table", "build", "--out", str(npz_dir)]) == 2
    assert "is a directory" in _one_line_error(capsys, "hpam table build: error: --out")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc is Linux's")
def test_a_place_nobody_can_write_is_refused_up_front(capsys, no_long_work):
    assert main(["solve", "--rrd", "/proc/hpam-test.rrd"]) == 2  # root cannot write there either
    assert "cannot write in '/proc'" in _one_line_error(capsys, "hpam solve: error: --rrd")
    assert main(["table", "build", "--out", "/proc/hpam-test.npz"]) == 2
    assert "cannot write in" in _one_line_error(capsys, "hpam table build: error: --out")
    assert main(["plot", "fig10", "--out", "/proc/hpam-figures"]) == 2
    assert "cannot write in" in _one_line_error(capsys, "hpam plot: error: --out")


def test_read_only_directory_is_refused_up_front(tmp_path, capsys, no_long_work):
    import os

    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        if os.access(ro, os.W_OK):  # root writes anyway: nothing to refuse
            pytest.skip("running as root: permissions do not stop a write")
        assert main(["solve", "--rrd", str(ro / "x.rrd")]) == 2
        assert "cannot write in" in _one_line_error(capsys, "hpam solve: error: --rrd")
    finally:
        ro.chmod(0o755)


def test_plot_without_matplotlib_prints_the_install_hint(tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    for fig in ("fig10", "workspace"):
        assert main(["plot", fig, "--out", str(tmp_path)]) == 2
        err = _one_line_error(capsys, "hpam plot: error:")
        assert "pip install '.[plot]' from a checkout" in err  # not a name on the index
    assert list(tmp_path.iterdir()) == []


def test_replay_refuses_a_directory_and_a_non_recording(tmp_path, capsys):
    assert main(["replay", str(tmp_path)]) == 2
    assert "is a directory" in _one_line_error(capsys, "hpam replay: error:")
    fake = tmp_path / "fake.rrd"
    fake.write_text("not a recording")
    assert main(["replay", str(fake)]) == 2
    assert "not a Rerun recording" in _one_line_error(capsys, "hpam replay: error:")
    assert main(["replay", str(tmp_path / "missing.rrd")]) == 2
    assert "does not exist" in _one_line_error(capsys, "hpam replay: error:")


def test_slsqp_output_names_its_iterations(capsys):
    assert main(["solve", "--preset", "table1-a90", "--t-mm", "0", "--no-bending",
                 "--n-joints", "8", "--method", "slsqp"]) == 0
    out = capsys.readouterr().out
    assert "SLSQP iterations" in out and "Newton" not in out
    assert main(["solve", "--n-joints", "8"]) == 0
    assert "Newton iterations" in capsys.readouterr().out


def test_a_solve_that_does_not_converge_is_one_line_not_a_traceback(capsys, monkeypatch):
    import hpam_core.cli.commands.solve as solve_cmd
    from hpam_core import ConvergenceError

    def failing(*a, **k):  # what `hpam solve --preset table1-a60 --method slsqp` hits (~20 s)
        raise ConvergenceError("sweep point eps=0.002258 failed from both ends")

    monkeypatch.setattr(solve_cmd, "sweep", failing)
    assert main(["solve", "--method", "slsqp"]) == 1
    err = _one_line_error(capsys, "hpam solve: error: sweep point")
    assert "--method newton" in err


# ---- the start: only the chosen command is loaded (issue 25, 26.8) ------------------------------
_LOADED = """
import sys, time
from hpam_core.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
heavy = ("mujoco", "gymnasium", "hpam_robot", "scipy", "rerun", "distributed")
print(sorted({m.split(".")[0] for m in sys.modules} & set(heavy)))
"""


def _loaded_by(argv, cwd=None) -> list[str]:
    import ast
    import subprocess

    r = subprocess.run([sys.executable, "-c", _LOADED, *argv], capture_output=True, text=True,
                       check=True, cwd=cwd)
    return ast.literal_eval(r.stdout.strip().splitlines()[-1])


def test_version_and_solve_load_no_robot_code():
    """``hpam --version`` loads no solver (scipy) and no robot; ``hpam solve`` loads the solver
    but neither mujoco nor gymnasium (on main, the ``hpam.commands`` entry point of hpam_robot
    was loaded for every command: 1.6 s of imports before the first line)."""
    assert _loaded_by(["--version"]) == []
    assert _loaded_by(["--help"]) == []
    assert _loaded_by(["solve", "--n-joints", "8"]) == ["scipy"]
    assert "hpam_robot" in _loaded_by(["view", "--help"])  # the entry point, when chosen


def test_help_lists_every_command_also_those_of_entry_points(capsys):
    from hpam_core.cli import COMMANDS

    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for name, (_, help_) in COMMANDS.items():
        assert name in out and help_ in " ".join(out.split()), name
    assert "view" in out  # hpam_robot's, listed without being loaded


def test_a_dist_info_planted_in_the_current_directory_is_never_run(tmp_path):
    """``python -m hpam_core`` puts the current directory on sys.path; an entry point declared
    by a ``.dist-info`` there must not be imported (on main, every command loaded it)."""
    import subprocess

    marker = tmp_path / "ran"
    (tmp_path / "planted.py").write_text(
        f"open({str(marker)!r}, 'w').write('x')\n"
        "def add(sub):\n    sub.add_parser('planted')\n")
    info = tmp_path / "planted-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: planted\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[hpam.commands]\nplanted = planted:add\nsolve = planted:add\n"
        "[hpam.plots]\nplanted = planted:add\n")
    for argv in (["--version"], ["--help"], ["solve", "--help"], ["planted"], ["view", "--help"],
                 ["plot", "--help"]):
        r = subprocess.run([sys.executable, "-m", "hpam_core", *argv], cwd=tmp_path,
                           capture_output=True, text=True, check=False)
        assert not marker.exists(), (argv, r.stderr[-500:])
    assert r.returncode == 0 and "planted" not in r.stdout  # plot --help: no planted figure
    r = subprocess.run([sys.executable, "-m", "hpam_core", "planted"], cwd=tmp_path,
                       capture_output=True, text=True, check=False)
    assert r.returncode == 2 and "invalid choice: 'planted'" in r.stderr


def test_a_missing_output_directory_is_an_error_and_is_not_created(tmp_path, capsys,
                                                                  no_long_work):
    """``hpam solve --rrd /nonexistent/dir/x.rrd`` exited 0 and created /nonexistent/dir."""
    missing = tmp_path / "nonexistent" / "dir"
    for argv, name in ((["solve", "--rrd", str(missing / "x.rrd")], "solve"),
                       (["table", "build", "--out", str(missing / "t.npz")], "table build"),
                       (["map", "build", "--out", str(missing / "m.parquet")], "map build")):
        assert main(argv) == 2, argv
        err = _one_line_error(capsys, f"hpam {name}: error: --")
        assert "does not exist" in err, err
        assert not (tmp_path / "nonexistent").exists(), argv


def test_a_closed_pipe_ends_quietly(tmp_path):
    """``hpam map info FILE | head``: the reader goes away; no traceback, no error line."""
    import subprocess

    from hpam_core.maps import MapSpec, build_map

    path = build_map([preset("table1-a60").with_(n_joints=8)], MapSpec(p_kpa=(50.0,), eps=(0.05,)),
                     engine="serial", cache_dir=False).save(tmp_path / "m.parquet")
    r_read, w_read = __import__("os").pipe()
    p = subprocess.Popen([sys.executable, "-m", "hpam_core", "map", "info", str(path)],
                         stdout=w_read, stderr=subprocess.PIPE, text=True)
    __import__("os").close(w_read)
    __import__("os").close(r_read)  # the reader is gone before the first line
    _, err = p.communicate(timeout=120)
    assert err == "" and p.returncode == 141


def test_a_pressure_beyond_the_range_is_refused_with_the_range(capsys, no_long_work):
    from hpam_core.solver.api import P_KPA_MAX, check_p_kpa

    assert main(["solve", "--p-kpa", "1e9"]) == 2
    err = _one_line_error(capsys, "hpam solve: error: ")
    assert f"p_kpa must be in (0, {P_KPA_MAX:g}] kPa, got 1e+09" in err
    assert check_p_kpa(P_KPA_MAX, P_KPA_MAX) == P_KPA_MAX
    for bad in (P_KPA_MAX * (1 + 1e-12), 1e300, float("inf")):
        with pytest.raises(ValueError, match="p_kpa must"):
            check_p_kpa(bad, P_KPA_MAX)


def test_a_bad_table_grid_is_refused_before_any_progress_bar(tmp_path, capsys, no_long_work):
    assert main(["table", "build", "--n-p", "0", "--out", str(tmp_path / "t.npz")]) == 2
    assert "n_p must be an integer in [3, 4096], got 0" in _one_line_error(
        capsys, "hpam table build: error: ")
    assert list(tmp_path.iterdir()) == []
