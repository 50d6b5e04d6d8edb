"""Atomic file writes: what a user built (a table, a trajectory, a recording) is either complete
on disk or not there; an interrupted write leaves no half-written file.

Both helpers write to a temporary file in the target's directory (same file system, so the
final ``os.replace`` is atomic), and remove it if anything fails.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


@contextlib.contextmanager
def atomic_target(path: str | os.PathLike, suffix: str = ".part"):
    """Yield a temporary path next to ``path``; on success it is renamed to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; these files are not secrets
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike):
    """Yield a binary file object; it is flushed to disk and renamed to ``path`` on success."""
    with atomic_target(path, suffix=".tmp") as tmp, open(tmp, "wb") as f:
        yield f
        f.flush()
        os.fsync(f.fileno())
