import pytest

from hpam_core.atomic import atomic_write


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
    from hpam_core.atomic import check_dir_target, check_file_target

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

    from hpam_core.atomic import clean_stale_temporaries

    # a pid that surely is gone: a child that has exited and been reaped
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    stale = [tmp_path / f".t.npz.hpam{dead}.abc123.tmp", tmp_path / f".x.rrd.hpam{dead}.q_9.part"]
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
