"""Without the optional extra ``rl`` the training scripts print the install command and exit
with a non-zero status (stable-baselines3 is hidden from the import system, installed or not)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
HIDE = ("import runpy, sys; sys.modules['stable_baselines3'] = None; sys.modules['torch'] = None; "
        "sys.argv = [sys.argv[1], '--steps', '10', '--out', sys.argv[2]]; "
        "runpy.run_path(sys.argv[0], run_name='__main__')")


@pytest.mark.parametrize("script", ["train_worm.py", "train_arm.py"])
def test_without_the_extra_the_script_says_how_to_install_it(script, tmp_path):
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-c", HIDE, str(ROOT / "examples" / script), str(out)],
                       capture_output=True, text=True, timeout=120, cwd=ROOT, check=False)
    assert p.returncode == 2, p.stderr
    assert "pip install -e '.[rl]'" in p.stderr
    assert not out.exists()  # nothing written
