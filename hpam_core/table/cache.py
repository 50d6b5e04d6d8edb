"""Where force tables live: the tables shipped with the package (package data in
``hpam_core/table/shipped``, found through ``importlib.resources`` wherever the package is
installed: a venv, ``pip install --user``, ``--prefix``, ``--target``, editable), the on-disk
cache (:func:`hpam_core.infra.cachedir.cache_dir`; file names from the design hash, the resolution
and the model options: a confined or elastic table is its own entry), and :func:`get_table`,
which finds or builds one."""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from concurrent.futures import Executor
from importlib.resources import files
from pathlib import Path

from ..infra.cachedir import cache_dir
from ..model.design import MuscleDesign
from ..model.spec import ModelSpec, as_spec
from ..solver.options import options_dict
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

TABLE_OPTIONS = ("fiber_compliance", "pipe_radius_mm")
"""The solver options that change a table's physics (:mod:`hpam_core.solver.extended`), the
ones :func:`get_table` accepts and keys its cache on."""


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


def table_resolution(resolution: dict) -> dict:
    """The full table resolution of the given keys (:data:`RESOLUTION_KEYS`, defaults filled
    in), checked: ValueError names an unknown key or a bad value (for callers that must know
    before long work, e.g. ``hpam design --table-n-p``)."""
    return _resolution(dict(resolution))


def table_spec(design, options: dict | None = None) -> ModelSpec:
    """The spec of a table: ``design`` (a design or a :class:`~hpam_core.model.spec.ModelSpec`) with
    the former table ``options`` (keys of :data:`TABLE_OPTIONS`) mapped onto it. ValueError
    names an unknown key or a bad value."""
    spec, rest = as_spec(design, options, warn=False)
    if rest:
        raise ValueError(f"unknown table options {sorted(rest)}; valid: {list(TABLE_OPTIONS)} "
                         "(the solver's tolerances are fixed for tables; the model is a "
                         "ModelSpec)")
    return spec


def table_options(options: dict | None) -> dict:
    """The former table ``options`` (keys of :data:`TABLE_OPTIONS`) normalised to what changes
    the table: a pipe radius (float, mm) when given, ``fiber_compliance: True`` when on; the
    defaults (no pipe, inextensible fibers) are dropped, so ``{}`` is the free, inextensible
    table (the same as :meth:`ModelSpec.variant` of the spec they map to). ValueError names an
    unknown key or a bad value."""
    o = dict(options_dict(options))
    unknown = set(o) - set(TABLE_OPTIONS)
    if unknown:
        raise ValueError(f"unknown table options {sorted(unknown)}; valid: {list(TABLE_OPTIONS)} "
                         "(the solver's tolerances are fixed for tables)")
    out: dict = {}
    fc = o.get("fiber_compliance", False)
    if not isinstance(fc, bool):
        raise ValueError(f"options fiber_compliance must be True or False, got {fc!r}")
    if fc:
        out["fiber_compliance"] = True
    R = o.get("pipe_radius_mm")
    if R is not None:
        if isinstance(R, bool) or not isinstance(R, (int, float)) or not math.isfinite(R) \
                or R <= 0.0:
            raise ValueError(f"options pipe_radius_mm must be a finite radius > 0 mm, got {R!r}")
        out["pipe_radius_mm"] = float(R)
    return out


def table_filename(design, *, options: dict | None = None, **resolution) -> str:
    """Cache file name: design hash + a hash of the resolution, the format version and what the
    spec adds to the design (:meth:`ModelSpec.variant`; nothing for the free, inextensible
    table, whose names are unchanged by this key; the former options' names too)."""
    r = _resolution(resolution)
    spec = table_spec(design, options)
    design = spec.design
    o = spec.variant()
    key_fields = {**r, "format": FORMAT_VERSION, **({"options": o} if o else {})}
    key = hashlib.sha256(json.dumps(key_fields, sort_keys=True).encode())
    return f"table-{design.design_hash()}-{key.hexdigest()[:8]}.npz"


def _options_of(table: ForceTable) -> dict:
    """What a loaded table's spec adds to its design (from its metadata)."""
    return table.model.variant()


def get_table(
    design: MuscleDesign,
    *,
    executor: Executor | None = None,
    progress: Callable[[int, int], None] | None = None,
    use_shipped: bool = True,
    options: dict | None = None,
    **resolution,
) -> ForceTable:
    """The table of ``design`` at ``resolution`` (keys p_kpa_max, n_p, n_eps, p_scale_kpa; defaults
    of :meth:`ForceTable.build`) with the model ``options`` (:data:`TABLE_OPTIONS`:
    ``{"pipe_radius_mm": R}`` a muscle confined in a pipe, ``{"fiber_compliance": True}``
    elastic fibers; default neither): a shipped table if one matches (free, inextensible only),
    else the on-disk cache (:func:`cache_dir`), else built, saved to the cache and returned. A
    cached file that no longer loads (old format, corrupt) or whose options or resolution differ
    is rebuilt. ``design`` may be a :class:`~hpam_core.model.spec.ModelSpec` (a fiber law, a pipe);
    ``options`` are the former form of the same choices."""
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ValueError(f"executor must be a concurrent.futures.Executor or None, got "
                         f"{executor!r}")
    spec = table_spec(design, options)
    design = spec.design
    r = _resolution(resolution)
    o = spec.variant()
    name = table_filename(spec, **r)
    candidates = []
    shipped = shipped_tables_dir() if use_shipped and not o else None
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
            if t.resolution == r and t.model == spec:
                return t
    t = ForceTable.build(spec, executor=executor, progress=progress, **r)
    try:
        t.save(cached)
    except OSError:
        pass  # a read-only cache is not an error: the table is still returned
    return t
