"""Data flows one way: hpam_core's sub-packages are layers (model -> solver -> continuation ->
table -> ...), each importing only lower ones, and hpam_core never imports hpam_robot.

An import is any of: ``import``/``from`` statements at any depth of a file (an import inside a
function is the usual way round a cycle), names taken from the package's front door
(``from hpam_core import solve`` is an import of ``hpam_core.solver``), a string that names a
module (``importlib.import_module("hpam_core.cli.commands.solve")``, a table of such names), and
the entry points of pyproject.toml."""

import ast
import functools
import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "hpam_core"
# lowest first; a sub-package may import only sub-packages of a lower rank (and itself); equal
# ranks are independent of each other. README.md's Layout line lists the same groups.
RANK = {"infra": 0, "model": 0, "solver": 1, "muscles": 1, "continuation": 2, "derivatives": 2,
        "table": 3, "drawing": 3, "calibration": 4, "maps": 4, "inverse": 5, "cli": 6}
FRONT = ("__init__.py", "__main__.py")  # the front door and ``python -m hpam_core``: above all
LOADER = "installed_entry_points"  # hpam_core.cli's reader of an entry-point group
MODULE_NAME = re.compile(r"hpam_(core|robot)(\.\w+)+(:\w+)?")


def _lazy_names() -> dict[str, str]:
    """The front door's lazy names (``hpam_core._LAZY``: name -> module under hpam_core), read
    from its source (nothing imported)."""
    for node in ast.parse((CORE / "__init__.py").read_text()).body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "_LAZY":
            return ast.literal_eval(node.value)
    raise AssertionError("hpam_core/__init__.py has no _LAZY table")


LAZY = _lazy_names()


def _prose(tree: ast.AST) -> set[int]:
    """ids of the string constants that are statements (docstrings): prose, not module names."""
    return {id(n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant)}


def imported_modules(path: Path, tree: ast.AST | None = None) -> list[str]:
    """Every absolute module name ``path`` imports or names (see the module docstring)."""
    tree = tree or ast.parse(path.read_text())
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    pkg = parts[:-1]  # a relative import starts from here (also for __init__.py)
    prose = _prose(tree)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = pkg[: len(pkg) - node.level + 1] if node.level else []
            mod = ".".join(base + (node.module.split(".") if node.module else []))
            if mod == "hpam_core":  # the front door: its lazy names, or its sub-packages
                out += [f"hpam_core.{LAZY.get(a.name, a.name)}" for a in node.names
                        if a.name != "__version__"]
            else:
                out += [mod] + [f"{mod}.{a.name}" for a in node.names]  # a name may be a module
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str)
              and id(node) not in prose and MODULE_NAME.fullmatch(node.value)):
            out.append(node.value.partition(":")[0])
    return out


def _unit(module: str) -> str | None:
    """The hpam_core sub-package of an absolute module name (None outside hpam_core)."""
    parts = module.split(".")
    return parts[1] if parts[0] == "hpam_core" and len(parts) > 1 else None


def layer_offenders(files) -> list[str]:
    offenders = []
    for path in files:
        rel = path.relative_to(CORE).parts
        if rel in [(f,) for f in FRONT]:
            continue
        own = rel[0]
        for mod in imported_modules(path):
            top = _unit(mod)
            if top in RANK and top != own and RANK[top] >= RANK[own]:
                offenders.append(f"{'/'.join(rel)} imports {mod}")
    return sorted(set(offenders))


def test_the_top_is_sub_packages_only():
    # the top of hpam_core is its front door and its layers, no flat module beside them
    tops = {p.name for p in CORE.iterdir() if p.suffix == ".py"} - set(FRONT)
    packages = {p.name for p in CORE.iterdir() if (p / "__init__.py").exists()}
    assert tops == set()
    assert packages == set(RANK)


def test_layers_import_downwards_only():
    assert layer_offenders(sorted(CORE.rglob("*.py"))) == []


def test_the_front_door_names_exist():
    # every lazy name of hpam_core lives where _LAZY says (a module moved without it: an error
    # at first use, not at import)
    for name, module in LAZY.items():
        path = CORE.joinpath(*module.split("."))
        path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
        assert path.is_file(), (name, module)
        assert name in _defined(path), (name, module)


@functools.cache
def _defined(path: Path) -> set[str]:
    """Names bound at the top of a module (def, class, assignment, import)."""
    out = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            out |= {t.id for t in targets if isinstance(t, ast.Name)}
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            out |= {(a.asname or a.name).split(".")[0] for a in node.names}
    return out


@pytest.mark.parametrize("bad, where", [
    ("from ..solver import solve", "model/bad.py"),                 # model under the solver
    ("from hpam_core import sweep", "solver/bad.py"),               # through the front door
    ("importlib.import_module('hpam_core.table.cache')", "continuation/bad.py"),  # a string
    ("from ...maps import store", "table/sub/bad.py"),              # deeper, relative
    ("from .. import inverse", "maps/bad.py"),                      # a sub-package by name
])
def test_a_wrong_way_import_is_seen(monkeypatch, bad, where):
    # each file is parsed from ``bad`` (the paths need not exist)
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: bad)
    assert layer_offenders([CORE / where]) != []
    assert layer_offenders([CORE / "cli/bad.py"]) == []  # the top may import anything


def _entry_points() -> dict[str, dict[str, str]]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return {"scripts": project.get("scripts", {}), **project.get("entry-points", {})}


def _resolve(target: str) -> tuple[Path, str]:
    module, _, attr = target.partition(":")
    path = ROOT.joinpath(*module.split("."))
    return (path / "__init__.py" if path.is_dir() else path.with_suffix(".py")), attr


def test_entry_points_resolve_and_respect_the_layers():
    # installed scripts and plugins name module paths: a module moved without its entry point
    # breaks every installed ``hpam``
    groups = _entry_points()
    assert groups["scripts"], "pyproject.toml declares no scripts"
    loaded = set()  # the groups hpam_core loads by name (never the modules: those are plugins)
    for path in CORE.rglob("*.py"):
        tree = ast.parse(path.read_text())
        loaded |= {n.args[0].value for n in ast.walk(tree) if isinstance(n, ast.Call)
                   and getattr(n.func, "id", getattr(n.func, "attr", "")) == LOADER
                   and n.args and isinstance(n.args[0], ast.Constant)}
    assert loaded and loaded <= set(groups), (loaded, sorted(groups))
    for group, eps in groups.items():
        for name, target in eps.items():
            path, attr = _resolve(target)
            assert path.is_file(), (group, name, target)
            assert attr in _defined(path), (group, name, target)
            unit = _unit(target.partition(":")[0])
            if group in loaded:  # a plugin: code of a higher package, loaded by the CLI
                assert unit is None, (group, name, target)
            elif unit is not None:  # a script into hpam_core: only its top layer
                assert unit == "cli", (group, name, target)


def test_hpam_core_never_imports_hpam_robot():
    offenders = []
    for path in CORE.rglob("*.py"):
        offenders += [f"{path.relative_to(CORE)}: {m}" for m in imported_modules(path)
                      if m.split(".")[0] == "hpam_robot"]
    assert offenders == []


def test_a_robot_import_is_seen(monkeypatch):
    fake = CORE / "table/bad.py"
    for bad in ("import hpam_robot", "from hpam_robot.envs import worm",
                "m = importlib.import_module('hpam_robot.robots.view')"):
        monkeypatch.setattr(Path, "read_text", lambda self, *a, bad=bad, **k: bad)
        assert [m for m in imported_modules(fake) if m.startswith("hpam_robot")], bad
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: '"""See hpam_robot.envs."""')
    assert imported_modules(fake) == []  # prose is not an import


def test_the_import_table_of_the_cli_is_seen():
    # cli/__init__.py imports its commands through strings only (importlib.import_module)
    mods = imported_modules(CORE / "cli/__init__.py")
    assert "hpam_core.cli.commands.solve" in mods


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


def _module_file(module: str) -> Path | None:
    path = ROOT.joinpath(*module.split("."))
    for p in (path / "__init__.py", path.with_suffix(".py")):
        if p.is_file():
            return p
    return None


def stale_imports(files) -> list[str]:
    """Imports of a hpam_core/hpam_robot module that does not exist (a module moved, an import
    left at its old path): ``from X import n`` needs X, and n a module of X or a name bound in
    it; ``import X`` needs X. Any depth of the file (an import inside a function fails only when
    called)."""
    out = []
    for path in files:
        tree = ast.parse(path.read_text())
        pkg = list(path.relative_to(ROOT).with_suffix("").parts)[:-1]
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                mods = [(a.name, None) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = pkg[: len(pkg) - node.level + 1] if node.level else []
                mod = ".".join(base + (node.module.split(".") if node.module else []))
                mods = [(mod, a.name) for a in node.names]
            else:
                continue
            for mod, name in mods:
                if mod.split(".")[0] not in ("hpam_core", "hpam_robot"):
                    continue
                f = _module_file(mod)
                ok = f is not None and (name is None or _module_file(f"{mod}.{name}") is not None
                                        or name in _defined(f)
                                        or (mod == "hpam_core" and name in LAZY))
                if not ok:
                    out.append(f"{path.relative_to(ROOT)}:{node.lineno}: {mod} {name or ''}")
    return out


def test_every_import_of_the_packages_resolves():
    files = [p for d in ("hpam_core", "hpam_robot", "tests", "benchmarks", "examples")
             for p in sorted((ROOT / d).rglob("*.py"))]
    assert stale_imports(files) == []


def test_a_stale_import_is_seen(monkeypatch):
    for bad in ("from hpam_core.sweep import sweep", "from ..design import MuscleDesign",
                "import hpam_core.commands.solve", "from hpam_core.model import nothing_here"):
        monkeypatch.setattr(Path, "read_text", lambda self, *a, bad=bad, **k: bad
                            if self.name == "bad.py" else Path.read_bytes(self).decode())
        assert stale_imports([CORE / "solver/bad.py"]) != [], bad
