"""Every ```python block of the README runs as written (each on its own, in a fresh namespace
and an empty working directory), so the README cannot drift from the code."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
BLOCKS = re.findall(r"^```python\n(.*?)^```", README.read_text(), re.DOTALL | re.MULTILINE)


def test_the_readme_has_python_blocks():
    assert len(BLOCKS) >= 4


@pytest.mark.parametrize("i", range(len(BLOCKS)))
def test_readme_python_block_runs_as_written(i, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a block may write files (a recording)
    namespace = {"__name__": f"readme_block_{i}"}
    exec(compile(BLOCKS[i], f"README.md python block {i}", "exec"), namespace)  # noqa: S102
    # each block ends in something it computed, not in an error
    assert len(namespace) > 2


def test_readme_cli_lines_say_where_hpam_lives():
    text = README.read_text()
    assert ".venv/bin/hpam" in text and "source .venv/bin/activate" in text
