"""Atomic file writes: what a user built (a table, a trajectory, a recording, a figure) is either
complete on disk or not there; an interrupted write leaves no half-written file.

The helpers write to a temporary file in the target's directory (same file system, so the
final ``os.replace`` is atomic), and remove it if anything fails. :func:`check_file_target` and
:func:`check_dir_target` say up front (a ``ValueError`` naming the path) whether a write can
succeed, so a command fails before its long work, not after it.

A write killed outright (``kill -9``, a power cut) cannot remove its temporary. Temporaries carry
their writer's pid in their name (``.<name>.hpam<pid>.<random>.part``, ``.tmp``, or the target's
own suffix: ``.png``, ``.zip``); the first write into a directory in a process removes those
whose writer is gone, or that are older than
``STALE_AGE_S`` (:func:`clean_stale_temporaries`), so they do not pile up.
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import tempfile
import time
from pathlib import Path

STALE_AGE_S = 24 * 3600.0  # a temporary this old is stale even if its pid is alive (pid reuse)
# .<name>.hpam<pid>.<random>.<suffix>: .part, .tmp, or the target's own suffix (.png, .zip, ...)
_TEMP_NAME = re.compile(r"^\..+\.hpam(\d+)\.[^.]+\.[A-Za-z0-9]+$")


def _temp_prefix(name: str) -> str:
    return f".{name}.hpam{os.getpid()}."


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def clean_stale_temporaries(directory: str | os.PathLike) -> list[Path]:
    """Remove this package's temporaries in ``directory`` whose writing process no longer
    exists (or older than ``STALE_AGE_S``). Returns the removed paths; never raises for a
    missing or unreadable directory."""
    removed = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    now = time.time()
    for e in entries:
        m = _TEMP_NAME.match(e.name)
        if m is None:
            continue
        try:
            stale = not _alive(int(m.group(1))) or now - e.stat().st_mtime > STALE_AGE_S
            if stale and int(m.group(1)) != os.getpid():
                os.unlink(e.path)
                removed.append(Path(e.path))
        except OSError:
            continue  # removed by another process meanwhile, or not ours to remove
    return removed


@functools.lru_cache(maxsize=256)
def _clean_once(directory: str) -> None:
    """Once per directory and process: big directories (a map's cache) are not rescanned at
    every write."""
    clean_stale_temporaries(directory)


def _first_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _check_writable_dir(base: Path, what: str, path: Path) -> None:
    """Create and remove a probe file in ``base``: permissions alone do not tell (root, a
    read-only mount, /proc)."""
    if not base.is_dir():
        raise ValueError(f"{what} {str(path)!r}: {str(base)!r} is not a directory")
    try:
        fd, probe = tempfile.mkstemp(prefix=_temp_prefix("hpam-probe"), suffix=".tmp",
                                     dir=base)
    except OSError as exc:
        raise ValueError(f"{what} {str(path)!r}: cannot write in {str(base)!r} "
                         f"({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)


def check_file_target(path: str | os.PathLike, suffix: str | None = None,
                      what: str = "output file", *, make_parents: bool = True) -> Path:
    """``path`` as a Path if a file can be written there atomically, else ``ValueError``.

    It may exist (as a file: it is replaced) or not (missing parent directories are created by
    :func:`atomic_target`; with ``make_parents=False``, as the command line has it, a missing
    parent directory is an error: a mistyped path creates nothing); a directory, a directory
    that cannot be written or the wrong ``suffix`` (e.g. ``".rrd"``) is an error naming ``what``
    and the path."""
    path = Path(path).expanduser()
    if suffix is not None and path.suffix != suffix:
        raise ValueError(f"{what} must end in {suffix}, got {str(path)!r}")
    if path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a directory")
    if not make_parents and not path.parent.is_dir():
        what_parent = "is not a directory" if path.parent.exists() else "does not exist"
        raise ValueError(f"{what} {str(path)!r}: directory {str(path.parent)!r} {what_parent}")
    _check_writable_dir(_first_existing(path.parent), what, path)
    return path


def check_dir_target(path: str | os.PathLike, what: str = "output directory") -> Path:
    """``path`` as a Path if files can be written into it (it is a writable directory or can be
    created), else ``ValueError`` naming ``what`` and the path."""
    path = Path(path).expanduser()
    if path.exists() and not path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is not a directory")
    _check_writable_dir(_first_existing(path), what, path)
    return path


@contextlib.contextmanager
def atomic_target(path: str | os.PathLike, suffix: str = ".part"):
    """Yield a temporary path next to ``path``; on success it is renamed to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _clean_once(str(path.parent.resolve()))
    fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(path.name), suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; these files are not secrets
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def save_figure(fig, path: str | os.PathLike, **savefig_kw) -> Path:
    """Save a matplotlib figure to ``path`` atomically: ``fig.savefig`` writes a temporary with
    the same suffix (matplotlib takes the format from it; ``.png`` without one), renamed on
    success, so a Ctrl-C while drawing leaves no half-written picture. Returns ``path``."""
    path = Path(path)
    with atomic_target(path, suffix=path.suffix or ".png") as tmp:
        fig.savefig(tmp, **savefig_kw)
    return path


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike):
    """Yield a binary file object; it is flushed to disk and renamed to ``path`` on success."""
    with atomic_target(path, suffix=".tmp") as tmp, open(tmp, "wb") as f:
        yield f
        f.flush()
        os.fsync(f.fileno())
