"""One map entry: what a design does at a few pressures, from a handful of solves.

For each pressure of the :class:`MapSpec` (in increasing order, each maximum contraction
warm-started from the previous pressure's):

- the maximum contraction eps_max(p) (free height; :func:`hpam_core.max_contraction`), with
  r_max, the volume V and the expansion ratio (r_max - r) / r there;
- the force F at each requested contraction eps below eps_max(p), by one
  :func:`hpam_core.sweep` over those heights (warm-started, the paper's recipe; the sweep also
  corrects a maximum found on another branch). At eps >= eps_max(p) the muscle cannot get there
  at that pressure: F = 0 (its fibers go slack, as the force tables report) and r_max, V are
  those at eps_max(p); the row says ``reached = False``.

A point that does not converge is reported, never dropped: its rows carry ``ok = False``, the
solver's message and NaN values.

Units: eps dimensionless, p in kPa, F in N, r_max in mm, V in mm^3.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from ..continuation.sweep import max_contraction, sweep
from ..model.design import MuscleDesign
from ..model.fiber import FiberLaw, Inextensible, LinearElastic, Superelastic
from ..model.spec import MODEL_OPTIONS, ModelSpec
from ..solver import DEFAULT_OPTIONS, METHODS, ConvergenceError

DEFAULT_P_KPA = (20.0, 50.0)
DEFAULT_EPS = (0.02, 0.05, 0.10, 0.15)
BRANCH_TOL = 1e-9  # a sweep's eps_max below the free-height one by more: another branch was found


def _floats(name: str, values, lo: float, hi: float, lo_open: bool = True) -> tuple[float, ...]:
    try:
        v = tuple(sorted(float(x) for x in values))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a list of numbers, got {values!r}") from None
    if not v:
        raise ValueError(f"{name} must not be empty")
    for x in v:
        ok = math.isfinite(x) and (x > lo if lo_open else x >= lo) and x < hi
        if not ok:
            raise ValueError(f"{name} values must be in ({lo:g}, {hi:g}), got {x}")
    if len(set(v)) != len(v):
        raise ValueError(f"{name} values must be distinct, got {list(v)}")
    return v


@dataclass(frozen=True)
class MapSpec:
    """What a map computes for every design.

    ``p_kpa``: pressures (kPa, > 0), sorted; ``eps``: contractions in (0, 1) at which F is
    evaluated, sorted; ``method``/``options``: the solver's (``hpam_core.solve``); ``fiber``
    and ``pipe_radius_mm``: the model every design is solved in (:class:`hpam_core.model.spec.
    ModelSpec`; the former options ``fiber_compliance`` / ``pipe_radius_mm`` are moved here).
    """

    p_kpa: tuple[float, ...] = DEFAULT_P_KPA
    eps: tuple[float, ...] = DEFAULT_EPS
    method: str = "newton"
    options: dict = field(default_factory=dict, compare=True, hash=False)
    fiber: FiberLaw = field(default_factory=Inextensible)
    pipe_radius_mm: float | None = None

    def model(self, design: MuscleDesign) -> ModelSpec:
        """The spec one design of the map is solved as."""
        return ModelSpec(design, self.fiber, self.pipe_radius_mm)

    def __post_init__(self) -> None:
        object.__setattr__(self, "p_kpa", _floats("p_kpa", self.p_kpa, 0.0, 1e4))
        object.__setattr__(self, "eps", _floats("eps", self.eps, 0.0, 1.0))
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {list(METHODS)}, got {self.method!r}")
        if not isinstance(self.options, dict):
            raise ValueError(f"options must be a dict, got {type(self.options).__name__}")
        opts = dict(self.options)
        if any(k in opts for k in MODEL_OPTIONS):  # the former model options: onto the model
            fc = opts.pop("fiber_compliance", False)
            if not isinstance(fc, bool):
                raise ValueError(f"options fiber_compliance must be True or False, got {fc!r}")
            if fc:
                object.__setattr__(self, "fiber", LinearElastic())
            R = opts.pop("pipe_radius_mm", None)
            if R is not None:
                object.__setattr__(self, "pipe_radius_mm", R)
        object.__setattr__(self, "options", opts)
        R = self.pipe_radius_mm
        if R is not None and (isinstance(R, bool) or not isinstance(R, (int, float))
                              or not math.isfinite(R) or R <= 0):
            raise ValueError(f"pipe_radius_mm must be a finite radius > 0 mm, got {R!r}")
        if not isinstance(self.fiber, (Inextensible, LinearElastic, Superelastic)):
            raise ValueError(f"fiber must be a fiber law (hpam_core.model.fiber), "
                             f"got {self.fiber!r}")

    @property
    def solver_settings(self) -> dict:
        """Method and every option in force (defaults filled in), as recorded in a map's file."""
        return {"method": self.method, "options": {**DEFAULT_OPTIONS, "eig": False,
                                                   **self.options}}

    def to_dict(self) -> dict:
        """JSON-able; the model only when it is not the paper's (the keys of former maps stay)."""
        out = {"p_kpa": list(self.p_kpa), "eps": list(self.eps), **self.solver_settings}
        if self.pipe_radius_mm is not None or self.fiber != Inextensible():
            out["model"] = {"fiber": self.fiber.to_dict(), "pipe_radius_mm": self.pipe_radius_mm}
        return out

    def key(self) -> str:
        """Hash (hex, 12 chars) of the spec, the solver settings and the package version: cached
        entries are reused only for the same computation by the same code."""
        from .. import __version__

        blob = json.dumps({**self.to_dict(), "version": __version__}, sort_keys=True,
                          separators=(",", ":"), default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:12]


ROW_FIELDS = ("p_kpa", "point", "eps", "eps_max", "reached", "force_n", "r_max_mm",
              "volume_mm3", "expansion", "ok", "message", "nit", "solves", "fiber_stress_mpa")


def _row(p, point, eps, eps_max, reached, F, rmax, vol, r_mm, ok, msg, nit, solves,
         stress=math.nan) -> dict:
    return {"p_kpa": float(p), "point": point, "eps": float(eps), "eps_max": float(eps_max),
            "reached": bool(reached), "force_n": float(F), "r_max_mm": float(rmax),
            "volume_mm3": float(vol), "expansion": float((rmax - r_mm) / r_mm),
            "ok": bool(ok), "message": msg, "nit": int(nit), "solves": int(solves),
            "fiber_stress_mpa": math.nan if stress is None else float(stress)}


def _at_pressure(design: MuscleDesign, p: float, spec: MapSpec, x0):
    """Rows of one pressure, the number of solves posed and the maximum's joints."""
    opts = spec.options or None
    model = spec.model(design)
    mc = max_contraction(model, p, method=spec.method, options=opts, x0=x0,
                         check=False)  # the sweep below checks F on its heights
    solves = 1
    em, start = mc.eps, mc.joints
    for _ in range(2):  # a second pass only if the sweep found the maximum on another branch
        below = [c for c in spec.eps if c < em]
        s = sweep(model, p, fractions=[c / em for c in below] + [1.0], max_x0=start,
                  method=spec.method, options=opts)
        solves += len(below) + 1
        if s.eps_max >= em - BRANCH_TOL:
            break
        em, start = s.eps_max, s.max_result.joints
    mx = s.max_result
    r = design.r_mm
    st = s.fiber_stress_mpa if s.fiber_stress_mpa is not None else [math.nan] * s.eps.size
    rows = [_row(p, "max", s.eps_max, s.eps_max, True, 0.0, mx.r_max_mm, mx.volume_mm3, r, True,
                 "", mc.nit + mx.nit, solves, mx.fiber_stress_mpa)]
    for k, c in enumerate(spec.eps):  # ``below`` is the prefix of spec.eps under eps_max
        if k < len(below):
            rows.append(_row(p, "eps", c, s.eps_max, True, s.force_n[k], s.r_max_mm[k],
                             s.volume_mm3[k], r, True, "", s.nit[k], solves, st[k]))
        else:
            rows.append(_row(p, "eps", c, s.eps_max, False, 0.0, mx.r_max_mm, mx.volume_mm3, r,
                             True, "", 0, solves, mx.fiber_stress_mpa))
    return rows, mx.joints


def evaluate_design(design: MuscleDesign, spec: MapSpec) -> dict:
    """The map entry of one design: ``{"design_hash", "design", "rows", "solves"}`` (JSON-able;
    ``rows`` holds 1 + len(spec.eps) dicts per pressure with the fields ``ROW_FIELDS``)."""
    if not isinstance(design, MuscleDesign):
        raise ValueError(f"design must be a MuscleDesign, got {type(design).__name__}")
    rows: list[dict] = []
    x0 = None
    nan = math.nan
    for p in spec.p_kpa:
        try:
            prow, x0 = _at_pressure(design, p, spec, x0)
        except ConvergenceError as exc:
            msg = str(exc) or "solve failed"
            prow = [_row(p, "max", nan, nan, False, nan, nan, nan, design.r_mm, False, msg, 0, 0)]
            prow += [_row(p, "eps", c, nan, False, nan, nan, nan, design.r_mm, False, msg, 0, 0)
                     for c in spec.eps]
        rows += prow
    solves = sum(r["solves"] for r in rows if r["point"] == "max")
    return {"design_hash": design.design_hash(), "design": design.to_dict(), "rows": rows,
            "solves": solves}


def evaluate_batch(designs: Sequence[MuscleDesign], spec: MapSpec) -> list[dict]:
    """:func:`evaluate_design` for each design (one unit of work of a map, run in a worker)."""
    return [evaluate_design(d, spec) for d in designs]


__all__ = [
    "DEFAULT_EPS",
    "DEFAULT_P_KPA",
    "ROW_FIELDS",
    "MapSpec",
    "evaluate_batch",
    "evaluate_design",
]
