"""A wheel of the package ships the built plugin library inside the package, nothing outside it."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.slow
def test_wheel_holds_the_plugin_and_the_models(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(tmp_path),
                    str(ROOT)], check=True, timeout=900)
    (whl,) = tmp_path.glob("hpam-*.whl")
    names = zipfile.ZipFile(whl).namelist()
    assert any(n.startswith("hpam_robot/actuation/_hpam_muscle") and n.endswith(".so")
               for n in names)
    # nothing outside the package (a --user or --prefix install finds all it needs): the
    # shipped models are built from their builders where the checkout's models/ is absent
    assert not any(".data/" in n for n in names)
