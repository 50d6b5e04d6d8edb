"""Packaging: the shipped tables are package data (found wherever the package is installed), and
every cache of the package follows one rule."""

import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from hpam_core import preset
from hpam_core.infra.cachedir import cache_dir
from hpam_core.table import shipped_tables_dir, table_filename

ROOT = Path(__file__).resolve().parents[2]


def test_one_cache_rule_for_every_cache(monkeypatch, tmp_path):
    from hpam_core import table
    from hpam_core.maps import default_cache_dir

    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("HPAM_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert cache_dir() == tmp_path / "home" / ".cache" / "hpam"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "hpam"
    monkeypatch.setenv("HPAM_CACHE_DIR", str(tmp_path / "mine"))
    assert cache_dir() == tmp_path / "mine"
    monkeypatch.setenv("HPAM_CACHE_DIR", "")  # empty counts as unset
    assert cache_dir() == tmp_path / "xdg" / "hpam"
    assert table.cache_dir() == cache_dir() and default_cache_dir() == cache_dir() / "maps"


def test_shipped_tables_are_package_data():
    from importlib.resources import files

    root = shipped_tables_dir()
    assert root == Path(str(files("hpam_core.table") / "shipped"))
    assert root.is_relative_to(Path(__import__("hpam_core").__file__).parent)
    for name in ("table1-a60", "table1-a90", "table1-a120"):
        assert (root / table_filename(preset(name))).is_file()
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "shipped/*.npz" in cfg["package-data"]["hpam_core.table"]
    assert not any("tables" in k for k in cfg.get("data-files", {}))  # not under sys.prefix


def test_license_type_hints_and_citation_ship():
    """MIT as an SPDX expression (PEP 639; the table form ``{text = ...}`` makes setuptools warn,
    unsupported from 2027-02), the LICENSE file it names, PEP 561 markers in both packages, and
    the paper cited by its title."""
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    project = cfg["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert "py.typed" in cfg["tool"]["setuptools"]["package-data"]["*"]
    for pkg in ("hpam_core", "hpam_robot"):
        assert (ROOT / pkg / "py.typed").is_file()
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert "*Hyperboloidal Pneumatic Artificial Muscle with Braided Straight Fibers*" in readme
    assert "M. Watanabe, K. Tadakuma and S. Tadokoro" in readme


CHILD = """
import sys
import hpam_core
from hpam_core import preset
from hpam_core.table import ForceTable, get_table, shipped_tables_dir

def no_build(*a, **k):
    raise SystemExit("rebuilt a shipped table")

ForceTable.build = no_build
for name in ("table1-a60", "table1-a90", "table1-a120"):
    assert get_table(preset(name)).design == preset(name)
print(hpam_core.__file__)
print(shipped_tables_dir())
"""


@pytest.mark.slow
@pytest.mark.parametrize("how", ["--prefix", "--target"])
def test_an_installed_wheel_finds_its_tables_without_rebuilding(how, tmp_path):
    """Build the wheel from a copy of the source tree, install it with ``pip install --prefix``
    (as ``--user`` does, outside sys.prefix) or ``--target``, and load the three shipped tables
    with building disabled and an empty cache."""
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "*.egg-info", "__pycache__", ".pytest_cache", "out", "*.so"))
    pip = [sys.executable, "-m", "pip", "-q"]
    # -v: pip shows the build backend's own output, where setuptools prints its warnings
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "-w",
                            str(tmp_path / "dist"), str(src)], capture_output=True, text=True,
                           check=True)
    # e.g. "BuildBackendWarning: `project.license` as a TOML table is deprecated"
    warned = re.findall(r".*\b[A-Za-z]+Warning\b.*", built.stdout + built.stderr)
    assert warned == []
    wheel = next((tmp_path / "dist").glob("hpam-*.whl"))
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        metadata = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert {"hpam_core/py.typed", "hpam_robot/py.typed"} <= names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "License-Expression: MIT" in metadata.splitlines()
    dest = tmp_path / "inst"
    # --ignore-installed: without it pip uninstalls the hpam of the running environment
    subprocess.run([*pip, "install", "--no-deps", "--ignore-installed", how, str(dest),
                    str(wheel)], check=True)
    site = dest if how == "--target" else next(dest.glob("lib/python3*/site-packages"))
    env = {**os.environ, "PYTHONPATH": str(site), "HPAM_CACHE_DIR": str(tmp_path / "cache")}
    r = subprocess.run([sys.executable, "-c", CHILD], env=env, cwd=tmp_path,
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    module, shipped = r.stdout.split()
    assert Path(module).is_relative_to(site) and Path(shipped).is_relative_to(site)
    assert not (tmp_path / "cache").exists()  # nothing built, nothing cached
    # and the running environment's own hpam is untouched
    subprocess.run([sys.executable, "-c", "import hpam_core"], cwd=tmp_path, check=True)


# ---- dependencies (issue 25) --------------------------------------------------------------------
def _canonical(name: str) -> str:
    """A distribution's name as PEP 503 compares it: the installed stable_baselines3 is the
    declared stable-baselines3 (the rl extra's test failed on the spelling alone)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def _declared():
    from packaging.requirements import Requirement

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    base = {_canonical(Requirement(r).name): Requirement(r) for r in cfg["dependencies"]}
    extras = {_canonical(Requirement(r).name) for reqs in cfg["optional-dependencies"].values()
              for r in reqs}
    return base, extras


def _imported_distributions(*dirs: str) -> dict[tuple, set[str]]:
    """Distributions of an imported name -> the package files that import it (module or
    function level)."""
    import ast
    from importlib.metadata import packages_distributions

    dists = packages_distributions()
    found: dict[str, set[str]] = {}
    for d in dirs:
        for f in (ROOT / d).rglob("*.py"):
            for node in ast.walk(ast.parse(f.read_text())):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for n in names:
                    # one name, the distributions that provide it (mujoco: also mujoco-studio)
                    key = tuple(sorted(_canonical(x) for x in dists.get(n.split(".")[0], [])))
                    if key:
                        found.setdefault(key, set()).add(str(f.relative_to(ROOT)))
    return found


ALIASES = {"distributed": "dask"}  # dask.distributed comes with the extra dask[distributed]


def _ok(dists: tuple, declared: set) -> bool:
    return any(d in declared or ALIASES.get(d) in declared or d == "hpam" for d in dists)


def test_every_imported_distribution_is_declared_and_the_recorder_needs_no_extra():
    """pyarrow was imported by the recorder (core functionality) but declared by no base
    dependency: it came only through rerun-sdk's own requirements."""
    base, extras = _declared()
    used = _imported_distributions("hpam_core", "hpam_robot")
    undeclared = {d: sorted(f) for d, f in used.items() if not _ok(d, set(base) | extras)}
    assert not undeclared, undeclared
    recorder = _imported_distributions("hpam_robot/recording", "hpam_robot/envs")
    assert ("pyarrow",) in recorder
    assert [d for d in recorder if not _ok(d, set(base))] == [], recorder


def test_the_gymnasium_floor_has_autoreset_mode():
    """The vector envs import gymnasium.vector.AutoresetMode: new in Gymnasium 1.1.0 (the 1.0.0
    wheel's gymnasium/vector/__init__.py has no such name; checked with pip download; the side
    venvs of benchmarks/bench_floors.py run the tests at the floor)."""
    from packaging.version import Version

    base, _ = _declared()
    src = (ROOT / "hpam_robot" / "envs" / "vector.py").read_text()
    assert "AutoresetMode" in src
    floor = min(Version(s.version) for s in base["gymnasium"].specifier if s.operator == ">=")
    assert floor >= Version("1.1"), floor


def test_the_rl_extra_documents_the_cpu_torch_install():
    readme = (ROOT / "README.md").read_text()
    line = "torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu"
    assert line in readme and line in (ROOT / "Makefile").read_text()
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "torch==2.13.0" in cfg["optional-dependencies"]["rl"]  # the version the line installs


def test_install_hints_name_what_pip_can_install():
    """'hpam[dask]' is not a name on the package index: from a checkout it is '.[dask]'."""
    hits = [str(f.relative_to(ROOT)) for d in ("hpam_core", "hpam_robot")
            for f in (ROOT / d).rglob("*.py") if "'hpam[" in f.read_text()]
    assert hits == []
