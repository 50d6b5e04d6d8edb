from pathlib import Path

import pytest

from hpam_core.infra.atomic import atomic_write


def test_interrupted_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "t.npz"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_write(target) as f:
        f.write(b"half of the new")
        raise RuntimeError("killed")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["t.npz"]
    with atomic_write(target) as f:
        f.write(b"new")
    assert target.read_bytes() == b"new"
    assert oct(target.stat().st_mode & 0o777) == "0o644"


def test_targets_are_checked_without_writing_anything(tmp_path):
    from hpam_core.infra.atomic import check_dir_target, check_file_target

    assert check_file_target(tmp_path / "new" / "deeper" / "a.npz", ".npz").name == "a.npz"
    assert check_dir_target(tmp_path / "figs") == tmp_path / "figs"
    a_file = tmp_path / "f.npz"
    a_file.write_bytes(b"x")
    assert check_file_target(a_file, ".npz") == a_file  # an existing file is replaced
    for bad, msg in [
        (lambda: check_file_target(tmp_path, what="--out"), "--out '" + str(tmp_path) + "' is a"),
        (lambda: check_file_target(a_file / "b.npz", what="--out"), "is not a directory"),
        (lambda: check_file_target(tmp_path / "a.txt", ".npz", what="--out"),
         "--out must end in .npz"),
        (lambda: check_dir_target(a_file, what="--out"), "is not a directory"),
    ]:
        with pytest.raises(ValueError, match=msg.replace("(", r"\(")):
            bad()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.npz"]  # no probe left, no dirs made


def test_stale_temporaries_of_dead_writers_are_removed_by_the_next_write(tmp_path):
    import os
    import subprocess
    import sys

    from hpam_core.infra.atomic import clean_stale_temporaries

    # a pid that surely is gone: a child that has exited and been reaped
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    stale = [tmp_path / f".t.npz.hpam{dead}.abc123.tmp", tmp_path / f".x.rrd.hpam{dead}.q_9.part",
             # a figure's and a policy's temporaries keep their target's suffix
             tmp_path / f".fig10.png.hpam{dead}.k2j_x9aa.png",
             tmp_path / f".policy.zip.hpam{dead}.zz8a1b2c.zip"]
    mine = tmp_path / f".t.npz.hpam{os.getpid()}.zzz.tmp"  # a live writer's: kept
    old = tmp_path / ".t.npz.hpam1.old.part"  # pid 1 lives, but a day old: stale
    user = tmp_path / ".notes.part"  # not ours: never touched
    for p in [*stale, mine, old, user]:
        p.write_bytes(b"x")
    os.utime(old, (0, 0))
    with atomic_write(tmp_path / "t.npz") as f:  # the first write into the directory cleans it
        f.write(b"new")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [mine.name, user.name, "t.npz"])
    assert clean_stale_temporaries(tmp_path / "missing") == []


class _Figure:
    """What save_figure needs of a matplotlib figure: savefig(path, **kw)."""

    def __init__(self, fail: bool = False):
        self.fail, self.calls = fail, []

    def savefig(self, path, **kw):
        self.calls.append((Path(path), kw))
        Path(path).write_bytes(b"half a picture")
        if self.fail:
            raise KeyboardInterrupt  # Ctrl-C while matplotlib writes


def test_save_figure_is_atomic_and_keeps_the_suffix(tmp_path):
    from hpam_core.infra.atomic import save_figure

    target = tmp_path / "figs" / "fig10.png"
    fig = _Figure()
    assert save_figure(fig, target, dpi=150) == target
    (tmp, kw), = fig.calls
    assert tmp.parent == target.parent and tmp.suffix == ".png" and tmp != target
    assert kw == {"dpi": 150} and target.read_bytes() == b"half a picture"
    target.write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt):
        save_figure(_Figure(fail=True), target)
    assert target.read_bytes() == b"old"
    assert [p.name for p in target.parent.iterdir()] == ["fig10.png"]  # no temporary left


def test_every_figure_of_the_package_is_saved_atomically():
    """No module calls savefig on its target itself: each goes through save_figure."""
    root = Path(__file__).resolve().parents[2]
    direct = [f"{p.relative_to(root)}:{i}" for pkg in ("hpam_core", "hpam_robot")
              for p in sorted((root / pkg).rglob("*.py"))
              for i, line in enumerate(p.read_text().splitlines(), 1)
              if ".savefig(" in line and p.name != "atomic.py"]
    assert direct == []
