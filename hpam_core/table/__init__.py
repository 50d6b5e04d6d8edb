"""Force lookup tables: F(eps, p), dF/deps, r_max and V of one muscle design, read in microseconds.

The robot layer never runs the solver in its loop; it reads a :class:`ForceTable`.

Modules, from the bottom up: :mod:`.interpolation` (grid and cell coefficients), :mod:`.storage`
(the file format) and :mod:`.build` (solving the grid), both on plain arrays; :mod:`.container`
(the :class:`ForceTable` record, its lookups, and its build / save / load over those two) and
:mod:`.cache` (shipped and cached tables, :func:`get_table`).

Grid and interpolation
----------------------
- Pressure axis: ``q = log(1 + p / p_scale_kpa)``, ``n_p + 1`` uniform nodes from q = 0 (p = 0) to
  q(p_kpa_max). Nodes are dense at low pressure, where eps_max(p) changes fast.
- Contraction axis, as fractions of eps_max(p): ``u = sqrt(eps / eps_max(p))``, ``n_eps`` uniform
  nodes u_i = i / n_eps, i = 1..n_eps (so the solver is asked for fractions u_i^2).
- Force: F grows like eps^-1/2 at eps -> 0, so the table stores ``H = F * sqrt(eps) / p``, which
  is smooth (H -> const at eps -> 0, H -> 0 linearly at eps_max) and nearly constant in p (exactly
  so for t = 0 without bending, where F = p g(eps)). Its p = 0 row is extrapolated from the
  first four solved pressures.
- Each quantity is a C1 piecewise bicubic (Hermite) in (u, q) with per-cell coefficients
  precomputed at load: spline derivatives for G and V, monotone (PCHIP) derivatives for r_max
  (r_max = max(r, bulge) has a kink where the bulge passes the end radius). eps_max(p) is a cubic
  spline in q. A lookup is a handful of numpy operations over the whole batch.

Conventions of :meth:`ForceTable.lookup`
----------------------------------------
- ``eps >= eps_max(p)``: F = 0 and dF/deps = 0 (the model's force turns negative there, but a
  muscle cannot push: its fibers go slack); r_max and V are those at eps_max(p).
- ``eps < eps_floor(p) = eps_max(p) / n_eps**2`` (the smallest tabulated contraction), including
  eps <= 0 (stretched; the fibers are inextensible and the actuator layer enforces eps >= 0 with a
  tendon limit): every output is the value at eps_floor(p). F saturates at F(eps_floor) instead of
  growing without bound, and dF/deps is the (large, negative) slope at eps_floor, a stiffness the
  actuator layer may use for its limit.
- ``p = 0``: F = 0, dF/deps = 0, r_max = r, V = relaxed volume. For 0 < p < p_1 (the first
  solved pressure) the table interpolates between the p = 0 limit and p_1: with rubber or fiber
  bending the p -> 0 limit is the relaxed muscle (eps_max -> 0, F sqrt(eps) -> 0 like p); without
  either the shape does not depend on p and F is exactly p times a function of eps.
- ``p < 0``, ``p > p_kpa_max``, NaN or infinite inputs, or shapes that do not broadcast raise
  ValueError naming the argument.

Units: eps dimensionless, p in kPa, F in N, dF/deps in N (per unit contraction), r_max in mm,
V in mm^3.
"""


from .cache import (
    TABLE_OPTIONS,
    cache_dir,
    get_table,
    shipped_tables_dir,
    table_filename,
    table_options,
)
from .container import ForceTable, build_table, load_table
from .interpolation import (
    DEFAULT_N_EPS,
    DEFAULT_N_P,
    DEFAULT_P_KPA_MAX,
    DEFAULT_P_SCALE_KPA,
    RESOLUTION_KEYS,
    contraction_fractions,
    pressure_nodes,
)
from .storage import FORMAT_VERSION, save_table

__all__ = [
    "DEFAULT_N_EPS",
    "DEFAULT_N_P",
    "DEFAULT_P_KPA_MAX",
    "DEFAULT_P_SCALE_KPA",
    "FORMAT_VERSION",
    "RESOLUTION_KEYS",
    "TABLE_OPTIONS",
    "ForceTable",
    "build_table",
    "cache_dir",
    "contraction_fractions",
    "get_table",
    "load_table",
    "pressure_nodes",
    "save_table",
    "shipped_tables_dir",
    "table_filename",
    "table_options",
]
