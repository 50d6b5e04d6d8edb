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


def _sibling_imports(path: Path) -> set[str]:
    """The modules of ``path``'s own package that it imports, at any depth of the file (an import
    inside a function counts: it is the usual way round a cycle)."""
    siblings = {p.stem for p in path.parent.glob("*.py")} | {
        p.parent.name for p in path.parent.glob("*/__init__.py")}
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                out.add(node.module.split(".")[0])
            else:  # from . import a, b
                out |= {a.name for a in node.names}
    return (out & siblings) - {"__init__", path.stem}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The circles a depth-first walk of ``graph`` (module -> the modules it imports) meets."""
    found, state = [], {}  # state: 1 on the current path, 2 done

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph.get(m, ())):
            if state.get(n) == 1:
                found.append([*path[path.index(n):], n])
            elif n not in state:
                visit(n, [*path, n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    return found


def test_the_modules_of_each_package_form_a_dag():
    # the modules of one package import each other one way only, also through imports inside
    # functions: hpam_core/solver and hpam_core/table each had a circle of three
    cycles = []
    for init in sorted(CORE.parent.glob("hpam_*/**/__init__.py")):
        pkg = init.parent
        graph = {p.stem: _sibling_imports(p) for p in pkg.glob("*.py") if p.name != "__init__.py"}
        cycles += [f"{pkg.relative_to(CORE.parent)}: {' -> '.join(c)}" for c in _cycles(graph)]
    assert cycles == []
