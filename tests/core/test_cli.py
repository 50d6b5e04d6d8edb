import re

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
