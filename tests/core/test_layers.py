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


def _imports(path: Path) -> list[tuple[str, int]]:
    """(module, level) of every import in one file (level > 0: relative)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, 0) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            out.append((node.module or "", node.level))
    return out


def test_library_never_imports_the_cli():
    # hpam_core.cli and hpam_core.commands sit on top: nothing below them imports them
    offenders = []
    for path in CORE.rglob("*.py"):
        rel = path.relative_to(CORE)
        if rel.parts[0] in ("commands", "cli.py", "__main__.py"):  # __main__ is the CLI entry
            continue
        for mod, level in _imports(path):
            absolute = mod if level == 0 else ".".join(
                ("hpam_core", *rel.parts[:-1])[: len(rel.parts) - level + 1] + ((mod,) if mod else ())
            )
            if absolute.startswith(("hpam_core.commands", "hpam_core.cli")):
                offenders.append(f"{rel}: {absolute}")
    assert offenders == []
