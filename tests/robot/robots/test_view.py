"""``hpam view``: an hpam_robot command reached through the hpam.commands entry point."""

import pytest

from hpam_core.cli import main
from hpam_robot.robots.view import model_path, shipped_models_dir


def test_view_loads_the_model_and_says_there_is_no_display(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    for model in ("worm", str(shipped_models_dir() / "arm.xml")):
        assert main(["view", model]) == 2
        out, err = capsys.readouterr()
        assert "in-engine muscles" in out and "kPa" in out
        assert "no display" in err


def test_view_refuses_a_missing_model(capsys):
    assert main(["view", "no/such/model.xml"]) == 2
    assert "neither an MJCF file" in capsys.readouterr().err
    with pytest.raises(ValueError, match="neither"):
        model_path("snake")
