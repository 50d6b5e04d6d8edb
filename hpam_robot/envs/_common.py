"""What the hpam environments share: argument checks, the process-wide table cache (rendering:
:mod:`hpam_robot.envs.rendering`).

The table cache is the only global state of :mod:`hpam_robot.envs`. A force table
(:class:`hpam_core.table.ForceTable`) is keyed by the muscle design's hash and the table resolution;
it is loaded (shipped table or on-disk cache, see :func:`hpam_core.table.get_table`) or built once
per process and then shared, read-only, by every environment of that process. Other processes
(``AsyncVectorEnv`` workers, parallel runs) share it through the on-disk cache: only the first
process to need a table that is not shipped builds it.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping

import numpy as np

from hpam_core import MuscleDesign, preset

from .._validate import check_int, check_number  # also used as _common.check_int / check_number
from ..actuation.bank import ForceLookup

_LOCK = threading.Lock()
_TABLES: dict[tuple, object] = {}
_CURVES: dict[tuple, object] = {}


def resolve_design(design):
    """The muscle of an env: a :class:`MuscleDesign`, a force lookup (returned as they are) or
    the name of a preset (its design)."""
    if isinstance(design, (MuscleDesign, ForceLookup)):
        return design
    if isinstance(design, str):
        try:
            return preset(design)
        except (KeyError, ValueError) as exc:
            raise ValueError(f"design: unknown preset {design!r} ({exc})") from None
    raise ValueError(f"design must be a preset name, a MuscleDesign or a force lookup, got "
                     f"{type(design).__name__}")


def _table_key(design: MuscleDesign, resolution: Mapping | None,
               options: Mapping | None = None) -> tuple:
    from hpam_core.table import table_options

    res = dict(resolution or {})
    return (design.design_hash(), tuple(sorted(res.items())),
            tuple(sorted(table_options(options).items())))


def shared_table(design: MuscleDesign, resolution: Mapping | None = None,
                 options: Mapping | None = None):
    """The force table of ``design`` at ``resolution`` (get_table keys) with the model
    ``options`` (:data:`hpam_core.table.TABLE_OPTIONS`: a pipe radius, elastic fibers), built
    or loaded once per process. Bad keys or values raise ValueError (from get_table)."""
    from hpam_core.table import get_table

    if resolution is not None and not isinstance(resolution, Mapping):
        raise ValueError(
            f"table_resolution must be a dict of get_table keys (p_kpa_max, n_p, n_eps, "
            f"p_scale_kpa) or None, got {resolution!r}"
        )
    key = _table_key(design, resolution, options)
    with _LOCK:
        t = _TABLES.get(key)
        if t is None:
            t = get_table(design, options=dict(options or {}), **dict(resolution or {}))
            _TABLES[key] = t
        return t


def shared_curves(kind: str, key_extra, table_key: tuple, make):
    """Resampled curves cached under (kind, table key, key_extra); ``make()`` builds them."""
    key = (kind, table_key, key_extra)
    with _LOCK:
        c = _CURVES.get(key)
        if c is None:
            c = make()
            _CURVES[key] = c
        return c


def cache_info() -> dict:
    """Number of tables and curve sets held by the process-wide cache."""
    return {"tables": len(_TABLES), "curves": len(_CURVES)}


MAX_PHYSICS_STEPS = 100_000
"""Most physics steps per env step (frame_skip, or control_period_s / timestep_s)."""


def frame_skip_of(control_period_s, frame_skip, timestep_s: float) -> int:
    """Physics steps per env step from either ``control_period_s`` (a whole multiple of the
    timestep) or ``frame_skip`` (not both)."""
    if frame_skip is not None:
        if control_period_s is not None:
            raise ValueError("give control_period_s or frame_skip, not both")
        return check_int("frame_skip", frame_skip, 1, MAX_PHYSICS_STEPS)
    cp = check_number("control_period_s", control_period_s, 0.0, 10.0, lo_open=True)
    k = round(cp / timestep_s)
    if k < 1 or abs(k * timestep_s - cp) > 1e-9 * max(1.0, cp):
        raise ValueError(
            f"control_period_s must be a positive whole multiple of timestep_s = {timestep_s:g} s "
            f"(at most 10 s), got {control_period_s!r}"
        )
    if k > MAX_PHYSICS_STEPS:  # timestep_s = 1e-9 gave 2e7 steps per env step (15 min a step)
        raise ValueError(
            f"control_period_s / timestep_s = {control_period_s!r} / {timestep_s:g} s is {k} "
            f"physics steps per env step, at most {MAX_PHYSICS_STEPS}: raise timestep_s or "
            "lower control_period_s")
    return k


def action_to_kpa(action, n: int, p_kpa_max: float) -> np.ndarray:
    """Normalised action in [-1, 1]^n -> commanded pressures (kPa) in [0, p_kpa_max]: p = p_max
    (a + 1) / 2. Values outside [-1, 1] are clipped; a wrong shape, a NaN, or an array that is
    not real numbers (strings, complex, booleans, objects: numpy converted them) raises
    ValueError."""
    raw = np.asarray(action)
    if raw.dtype.kind not in "fiu":
        raise ValueError(f"action must be an array of real numbers, got dtype {raw.dtype} "
                         f"({np.array2string(raw.ravel()[:4])[:60]})")
    a = np.asarray(raw, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"action must have shape ({n},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a}")
    return 0.5 * p_kpa_max * (np.minimum(np.maximum(a, -1.0), 1.0) + 1.0)  # np.clip's values


def check_render_args(render_mode, modes, width, height) -> tuple[int, int]:
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode must be None or one of {list(modes)}, got {render_mode!r}")
    return check_int("width", width, 16, 4096), check_int("height", height, 16, 4096)
