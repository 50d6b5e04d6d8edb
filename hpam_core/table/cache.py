"""Where force tables live: the tables shipped with the package (package data in
``hpam_core/table/shipped``, found through ``importlib.resources`` wherever the package is
installed: a venv, ``pip install --user``, ``--prefix``, ``--target``, editable), the on-disk
cache (:func:`hpam_core.cachedir.cache_dir`; file names from the design hash and the
resolution), and :func:`get_table`, which finds or builds one."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from concurrent.futures import Executor
from importlib.resources import files
from pathlib import Path

from ..cachedir import cache_dir
from ..design import MuscleDesign
from .container import ForceTable
from .interpolation import (
    DEFAULT_N_EPS,
    DEFAULT_N_P,
    DEFAULT_P_KPA_MAX,
    DEFAULT_P_SCALE_KPA,
    RESOLUTION_KEYS,
    check_resolution,
)
from .storage import FORMAT_VERSION

SHIPPED = "shipped"  # the package-data folder of hpam_core.table holding the shipped tables


def shipped_tables_dir() -> Path | None:
    """The folder of the tables shipped with the package (the Table 1 presets at the default
    resolution), found as package data of ``hpam_core.table``; None if it is missing."""
    root = files(__package__) / SHIPPED
    return Path(str(root)) if root.is_dir() else None


def _resolution(resolution: dict) -> dict:
    unknown = set(resolution) - set(RESOLUTION_KEYS)
    if unknown:
        raise ValueError(f"unknown table resolution keys {sorted(unknown)}; valid: "
                         f"{list(RESOLUTION_KEYS)}")
    r = {"p_kpa_max": DEFAULT_P_KPA_MAX, "n_p": DEFAULT_N_P, "n_eps": DEFAULT_N_EPS,
         "p_scale_kpa": DEFAULT_P_SCALE_KPA, **resolution}
    pm, n_p, n_eps, ps = check_resolution(r["p_kpa_max"], r["n_p"], r["n_eps"], r["p_scale_kpa"])
    return {"p_kpa_max": pm, "n_p": n_p, "n_eps": n_eps, "p_scale_kpa": ps}


def table_filename(design: MuscleDesign, **resolution) -> str:
    """Cache file name: design hash + a hash of the resolution and format version."""
    r = _resolution(resolution)
    key = hashlib.sha256(json.dumps({**r, "format": FORMAT_VERSION}, sort_keys=True).encode())
    return f"table-{design.design_hash()}-{key.hexdigest()[:8]}.npz"


def get_table(
    design: MuscleDesign,
    *,
    executor: Executor | None = None,
    progress: Callable[[int, int], None] | None = None,
    use_shipped: bool = True,
    **resolution,
) -> ForceTable:
    """The table of ``design`` at ``resolution`` (keys p_kpa_max, n_p, n_eps, p_scale_kpa; defaults
    of :meth:`ForceTable.build`): a shipped table if one matches, else the on-disk cache
    (:func:`cache_dir`), else built, saved to the cache and returned. A cached file that no
    longer loads (old format, corrupt) is rebuilt."""
    if not isinstance(design, MuscleDesign):
        raise ValueError(f"design must be a MuscleDesign, got {type(design).__name__}")
    r = _resolution(resolution)
    name = table_filename(design, **r)
    candidates = []
    shipped = shipped_tables_dir() if use_shipped else None
    if shipped is not None:
        candidates.append(shipped / name)
    cached = cache_dir() / name
    candidates.append(cached)
    for c in candidates:
        if c.is_file():
            try:
                t = ForceTable.load(c, design=design)
            except ValueError:
                continue
            if t.resolution == r:
                return t
    t = ForceTable.build(design, executor=executor, progress=progress, **r)
    try:
        t.save(cached)
    except OSError:
        pass  # a read-only cache is not an error: the table is still returned
    return t
