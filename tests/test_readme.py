"""The README cannot drift from the code: every ```python block runs as written (each on its own,
in a fresh namespace and an empty working directory) and prints what its comments say, and every
``hpam`` command line of its ```sh blocks is one the CLI accepts (the cheap ones are run; the slow
test runs them all, in order, as a user would)."""

import ast
import io
import os
import re
import shlex
import subprocess
import sys
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
TEXT = README.read_text()
BLOCKS = re.findall(r"^```python\n(.*?)^```", TEXT, re.DOTALL | re.MULTILINE)
# `hpam ...` lines of the shell blocks, without their comments
CLI_LINES = [line.split("  #")[0].strip()
             for block in re.findall(r"^```sh\n(.*?)^```", TEXT, re.DOTALL | re.MULTILINE)
             for line in block.splitlines() if line.startswith("hpam ")]

_NUMBER = r"[-+]?(?:\d+\.\d*|\d+|\.\d+)(?:[eE][-+]?\d+)?"


def claimed_values(comment: str) -> list[str] | None:
    """The values a comment claims for its line's expression, as written: ``# 124.4 N: ...`` ->
    ['124.4']; ``# (True, 0.2258, 35.31)`` or ``# (0.00382 per mm, 3.3e-05 per kPa)`` -> one per
    element. None when the comment is prose (``# ~20 mm/s``, ``# arrays of shape (64,)``)."""
    c = comment.lstrip("#").strip()
    if c.startswith("(") and ")" in c:
        parts = [p.strip() for p in c[1:c.index(")")].split(",")]
    else:
        parts = [c]
    values = []
    for p in parts:
        m = re.match(rf"(True|False|{_NUMBER})(?=[\s:;,)]|$)", p)
        if m is None:
            return None
        values.append(m.group(1))
    return values


def half_unit(written: str) -> float:
    """Half a unit in the last written digit: the rounding error of a value printed so."""
    mantissa, _, exp = written.lower().partition("e")
    return 0.5 * 10.0 ** (int(exp or 0) - len(mantissa.partition(".")[2]))


def check_claim(value, claim: list[str], where: str) -> None:
    values = list(value) if isinstance(value, tuple) else [value]
    assert len(values) == len(claim), f"{where}: {value!r} against the comment's {claim}"
    for v, c in zip(values, claim, strict=True):
        if c in ("True", "False"):
            assert bool(v) is (c == "True"), f"{where}: {v!r}, the README says {c}"
        else:
            assert abs(float(v) - float(c)) <= half_unit(c) * (1 + 1e-9), \
                f"{where}: {float(v)!r}, the README says {c}"


def block_claims(src: str) -> dict[int, list[str]]:
    """Line number -> the values claimed by the comment of the line that ends an expression
    statement (a comment on an assignment, ``# 6 muscles in a pipe``, claims nothing)."""
    ends = {n.end_lineno for n in ast.parse(src).body if isinstance(n, ast.Expr)}
    out = {}
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if (tok.type == tokenize.COMMENT and tok.start[0] in ends
                and (c := claimed_values(tok.string)) is not None):
            out[tok.start[0]] = c
    return out


def test_the_readme_has_python_blocks_with_values_to_check():
    assert len(BLOCKS) >= 4
    assert sum(len(block_claims(b)) for b in BLOCKS) >= 6  # the checker finds the claims


def test_claims_are_read_as_written():
    assert claimed_values("# (True, 0.2258, 35.31)") == ["True", "0.2258", "35.31"]
    assert claimed_values("# 124.4 N: F = -df*/dh") == ["124.4"]
    assert claimed_values("# (0.00382 per mm, 3.3e-05 per kPa)") == ["0.00382", "3.3e-05"]
    assert claimed_values("# 0.363; with the lids") == ["0.363"]
    for prose in ("# ~20 mm/s", "# arrays of shape (64,)", "# two solves, error ~1e-8",
                  "# Parquet, provenance", "# rubber x 70 [58, 82]"):
        assert claimed_values(prose) is None, prose
    assert half_unit("35.31") == pytest.approx(0.005) and half_unit("3.3e-05") == 5e-7
    with pytest.raises(AssertionError, match="the README says 124.4"):
        check_claim(124.46, ["124.4"], "x")
    check_claim((True, 0.225753, 35.3127), ["True", "0.2258", "35.31"], "x")


@pytest.mark.parametrize("i", range(len(BLOCKS)))
def test_readme_python_block_runs_and_prints_what_it_says(i, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a block may write files (a recording)
    src = BLOCKS[i]
    claims = block_claims(src)
    namespace = {"__name__": f"readme_block_{i}"}
    checked = 0
    for node in ast.parse(src).body:  # statement by statement, to see each expression's value
        where = f"README.md python block {i}, line {node.lineno}"
        if isinstance(node, ast.Expr) and node.end_lineno in claims:
            value = eval(compile(ast.Expression(node.value), where, "eval"), namespace)
            check_claim(value, claims[node.end_lineno], where)
            checked += 1
        else:
            exec(compile(ast.Module([node], []), where, "exec"), namespace)  # noqa: S102
    # each block ends in something it computed, not in an error
    assert len(namespace) > 2 and checked == len(claims)


def test_readme_cli_lines_say_where_hpam_lives():
    assert ".venv/bin/hpam" in TEXT and "source .venv/bin/activate" in TEXT


def test_every_readme_cli_line_is_accepted():
    """Each ``hpam`` line parses (its command and options exist); argparse exits on any other."""
    from hpam_core.cli import build_parser

    assert len(CLI_LINES) >= 8
    parser = build_parser()
    for line in CLI_LINES:
        try:
            args = parser.parse_args(shlex.split(line)[1:])
        except SystemExit:  # argparse has printed why
            pytest.fail(f"the CLI refuses the README's line: {line}")
        assert callable(args.func), line


@pytest.mark.parametrize("line", [c for c in CLI_LINES if c.startswith("hpam solve ")])
def test_readme_solve_lines_run(line, capsys):
    from hpam_core.cli import main

    assert main(shlex.split(line)[1:]) == 0
    assert "eps_max = " in capsys.readouterr().out


@pytest.mark.slow
def test_every_readme_cli_line_runs_in_order(tmp_path):
    """As a user would: each line in turn in one directory (a later line reads what an earlier
    one wrote), with an empty cache; every one exits 0 (about 1 min on 2 cores at load 2.5)."""
    env = {**os.environ, "HPAM_CACHE_DIR": str(tmp_path / "cache"), "MPLBACKEND": "Agg"}
    for line in CLI_LINES:
        r = subprocess.run([sys.executable, "-m", "hpam_core", *shlex.split(line)[1:]],
                           cwd=tmp_path, env=env, capture_output=True, text=True, check=False)
        assert r.returncode == 0, f"{line}: {r.stderr[-2000:]}"


def _imports_between_units(pkg: str) -> dict[str, set[str]]:
    """Sub-package (or top module) of ``pkg`` -> the others of ``pkg`` it imports (module or
    function level, relative or absolute)."""
    root = ROOT / pkg
    graph: dict[str, set[str]] = {}
    for f in root.rglob("*.py"):
        rel = f.relative_to(root)
        unit = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        if unit == "__init__":
            continue
        deps = graph.setdefault(unit, set())
        for node in ast.walk(ast.parse(f.read_text())):
            mods = []
            if isinstance(node, ast.ImportFrom) and node.level:
                base = [pkg, *rel.parts[:-1]]
                base = base[:len(base) - (node.level - 1)]
                names = [node.module] if node.module else [a.name for a in node.names]
                mods = [".".join([*base, n]) for n in names]
            elif isinstance(node, ast.ImportFrom):
                mods = [node.module or ""]
            elif isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            for m in mods:
                parts = m.split(".")
                if parts[0] == pkg and len(parts) > 1 and parts[1] != unit:
                    deps.add(parts[1])
    return graph


def _layout_groups(pkg: str) -> list[list[str]]:
    """The groups of the Layout section's ``pkg/`` line: ``a, b -> c`` is [[a, b], [c]]."""
    block = TEXT.split("## Layout", 1)[1].split("```", 2)[1]
    line = next(ln for ln in block.splitlines() if ln.startswith(f"{pkg}/"))
    return [[u.strip() for u in g.split(",")] for g in line.split(None, 1)[1].split("->")]


def test_readme_layout_is_the_tree():
    """The Layout section's hpam_core and hpam_robot lines: every sub-package once, each importing
    only from the groups left of it and something from the group just before (on main 6 of its
    arrows did not exist and learning/ was missing); the top-level directories it lists exist."""
    block = TEXT.split("## Layout", 1)[1].split("```", 2)[1]
    dirs = [ln.split()[0] for ln in block.strip().splitlines()]
    assert all((ROOT / d).is_dir() for d in dirs), dirs
    for pkg in ("hpam_core", "hpam_robot"):
        groups = _layout_groups(pkg)
        graph = _imports_between_units(pkg)
        public = {u for u in graph if not u.startswith("_")}
        listed = [u for g in groups for u in g]
        assert sorted(listed) == sorted(public), (pkg, listed, sorted(public))
        for k, group in enumerate(groups):
            left = {u for g in groups[:k] for u in g}
            for unit in group:
                deps = {d for d in graph[unit] if not d.startswith("_")}
                assert deps <= left, (pkg, unit, sorted(deps - left))
                if k:
                    assert deps & set(groups[k - 1]), (pkg, unit, "imports nothing of",
                                                       groups[k - 1])


def test_readme_layout_of_hpam_core_is_the_layers_test():
    # the README's groups are the ranks tests/core/test_layers.py enforces (also on imports
    # through strings and entry points, which the tree check above does not see)
    from tests.core.test_layers import RANK

    groups = _layout_groups("hpam_core")
    assert {u: k for k, g in enumerate(groups) for u in g} == RANK
