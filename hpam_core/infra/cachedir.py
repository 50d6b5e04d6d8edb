"""The one rule for where hpam keeps what it computes once and reuses (force tables, design-map
entries, ...): ``$HPAM_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/hpam`` (the XDG base-directory
convention), else ``~/.cache/hpam``. Every cache of the package lives under :func:`cache_dir`.
"""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """``$HPAM_CACHE_DIR``, else ``$XDG_CACHE_HOME/hpam``, else ``~/.cache/hpam`` (empty
    variables count as unset). Not created here: writers create it when they first save."""
    env = os.environ.get("HPAM_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        return Path(xdg).expanduser() / "hpam"
    return Path.home() / ".cache" / "hpam"
