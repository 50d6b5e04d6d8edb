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
    assert main(["replay", str(path)]) == 0
    assert "no display" in capsys.readouterr().out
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
    assert "hpam_core.commands" not in out and "``" not in out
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

    from hpam_core.design import PRESETS, preset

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
    import hpam_core.commands.solve as solve_cmd
    from hpam_core import figures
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
        assert "pip install 'hpam[plot]'" in err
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
    import hpam_core.commands.solve as solve_cmd
    from hpam_core import ConvergenceError

    def failing(*a, **k):  # what `hpam solve --preset table1-a60 --method slsqp` hits (~20 s)
        raise ConvergenceError("sweep point eps=0.002258 failed from both ends")

    monkeypatch.setattr(solve_cmd, "sweep", failing)
    assert main(["solve", "--method", "slsqp"]) == 1
    err = _one_line_error(capsys, "hpam solve: error: sweep point")
    assert "--method newton" in err
