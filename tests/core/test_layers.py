"""Data flows one way: hpam_core (model -> solver -> table) never imports hpam_robot."""

import ast
from pathlib import Path

CORE = Path(__file__).resolve().parents[2] / "hpam_core"


def test_hpam_core_never_imports_hpam_robot():
    offenders = []
    for path in CORE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offenders += [f"{path.name}: {n}" for n in names if n.split(".")[0] == "hpam_robot"]
    assert offenders == []
