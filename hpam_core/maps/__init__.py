"""Design-space maps: many designs evaluated at a few pressures, stored as one tidy table.

- :mod:`.space`: grids and samples of designs over h/r, alpha, t, fibers, r, ...
- :mod:`.evaluate`: one design's entry (eps_max(p), F at chosen contractions, r_max, V).
- :mod:`.store`: the Parquet table with provenance, and the per-design cache.
- :mod:`.run`: :func:`build_map` over any executor (serial, process pool, Dask), resumable.
- :mod:`.plots`: contour maps over (h/r, alpha) and the Pareto front of stroke against force.

>>> from hpam_core import preset
>>> from hpam_core.maps import MapSpec, build_map, grid
>>> designs = grid(preset("table1-a60").with_(n_joints=12), {"alpha_deg": [30, 60]})
>>> m = build_map(designs, MapSpec(p_kpa=(50,), eps=(0.05,)), engine="serial",
...               cache_dir=False)  # doctest: +SKIP
"""

from .evaluate import DEFAULT_EPS, DEFAULT_P_KPA, MapSpec, evaluate_design
from .run import build_map, default_cache_dir
from .space import axis_names, design_at, grid, parse_axis, sample
from .store import DesignCache, DesignMap

__all__ = [
    "DEFAULT_EPS",
    "DEFAULT_P_KPA",
    "DesignCache",
    "DesignMap",
    "MapSpec",
    "axis_names",
    "build_map",
    "default_cache_dir",
    "design_at",
    "evaluate_design",
    "grid",
    "parse_axis",
    "sample",
]
