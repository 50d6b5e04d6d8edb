"""What a designer asks for: targets (stroke, force, a force curve) and limits (size, pressure).

Targets, each a relative margin that is >= 0 when met:

- stroke: the maximum contraction at ``p_kpa`` reaches ``eps_min``: m = eps_max(p) / eps_min - 1;
- force: the force at contraction ``eps`` and pressure ``p_kpa`` reaches ``force_n_min``:
  m = F(eps, p) / force_n_min - 1. A whole target curve is a list of force targets at one
  pressure;
- radius (from the limits): the largest radius of the muscle, lids and bulge, over the pressures
  used (at each one's maximum contraction, where the bulge is largest) stays within
  ``r_max_mm``: m = 1 - r_max / r_max_mm.

Limits bound the design variables (box): the end radius r in [``r_min_mm``, ``r_max_mm``], the
relaxed height h_max in [``h_min_mm``, ``h_max_mm``], alpha, t and the fiber diameter in their
ranges; the fiber count takes the values of ``n_fibers`` (enumerated, an integer). Every target
pressure must lie in (0, ``p_kpa_max``], the supply's range. Fields of ``base`` not varied (the
rubber, the fiber modulus, N) stay as they are. Units: mm, kPa, N, degrees.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from ..model.design import MuscleDesign, preset

BASE_PRESET = "table1-a60"  # the base design when none is given: the Table 1 prototype, 60 deg
CONTINUOUS = ("r_mm", "h_max_mm", "alpha_deg", "t_mm", "fiber_diameter_mm")


def _num(name: str, v, lo: float = -math.inf, hi: float = math.inf, lo_open=False) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(x) or x < lo or x > hi or (lo_open and x == lo):
        lb = "(" if lo_open else "["
        raise ValueError(f"{name} must be in {lb}{lo:g}, {hi:g}], got {v!r}")
    return x


@dataclass(frozen=True)
class StrokeTarget:
    """eps_max(p_kpa) >= eps_min (maximum contraction, dimensionless)."""

    p_kpa: float
    eps_min: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "p_kpa", _num("stroke.p_kpa", self.p_kpa, 0.0, 1e4, True))
        object.__setattr__(self, "eps_min", _num("stroke.eps_min", self.eps_min, 0.0, 0.99,
                                                 True))

    @property
    def label(self) -> str:
        return f"stroke >= {self.eps_min:g} at {self.p_kpa:g} kPa"


@dataclass(frozen=True)
class ForceTarget:
    """F(eps, p_kpa) >= force_n_min (N)."""

    p_kpa: float
    eps: float
    force_n_min: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "p_kpa", _num("force.p_kpa", self.p_kpa, 0.0, 1e4, True))
        object.__setattr__(self, "eps", _num("force.eps", self.eps, 0.0, 0.99, True))
        object.__setattr__(self, "force_n_min", _num("force.force_n_min", self.force_n_min,
                                                     0.0, 1e6, True))

    @property
    def label(self) -> str:
        return f"F >= {self.force_n_min:g} N at eps {self.eps:g}, {self.p_kpa:g} kPa"


@dataclass(frozen=True)
class Limits:
    """Size and pressure limits, and the ranges of the design variables (see module doc)."""

    # defaults: a muscle about the size of the Table 1 prototype (r = 25, h_max = 50 mm, 50 kPa)
    r_max_mm: float = 30.0  # largest radius, lids and bulge
    h_max_mm: float = 60.0  # largest relaxed height
    p_kpa_max: float = 50.0  # the supply; the paper's highest test pressure
    r_min_mm: float = 10.0  # smallest end radius (the paper's Figs. 10-12 muscles)
    h_min_mm: float = 10.0
    alpha_deg: tuple[float, float] = (0.0, 150.0)  # Figs. 10-11 span 0-165; snowman shapes beyond
    t_mm: tuple[float, float] = (0.0, 2.0)  # Table 1: 1 mm
    fiber_diameter_mm: tuple[float, float] = (0.05, 0.15)  # Table 1: 0.075 mm
    n_fibers: tuple[int, ...] = (30, 60, 90)  # Table 1: 60

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "r_max_mm", _num("limits.r_max_mm", self.r_max_mm, 0.0, 1e4, True))
        s(self, "h_max_mm", _num("limits.h_max_mm", self.h_max_mm, 0.0, 1e4, True))
        s(self, "p_kpa_max", _num("limits.p_kpa_max", self.p_kpa_max, 0.0, 1e4, True))
        s(self, "r_min_mm", _num("limits.r_min_mm", self.r_min_mm, 0.0, self.r_max_mm, True))
        s(self, "h_min_mm", _num("limits.h_min_mm", self.h_min_mm, 0.0, self.h_max_mm, True))
        for name, lo, hi in (("alpha_deg", 0.0, 179.0), ("t_mm", 0.0, 100.0),
                             ("fiber_diameter_mm", 0.0, 10.0)):
            v = getattr(self, name)
            try:
                a, b = v
            except (TypeError, ValueError):
                raise ValueError(f"limits.{name} must be (lo, hi), got {v!r}") from None
            a = _num(f"limits.{name}[0]", a, lo, hi)
            b = _num(f"limits.{name}[1]", b, a, hi)
            s(self, name, (a, b))
        try:
            vals = list(self.n_fibers)
            bad = [v for v in vals if isinstance(v, bool) or int(v) != v or int(v) < 1]
        except (TypeError, ValueError, OverflowError):
            bad, vals = [self.n_fibers], []
        if bad or not vals:  # 0: no fibers, nothing holds the pressure (it 'met' targets)
            raise ValueError(f"limits.n_fibers must be integers >= 1, got {self.n_fibers!r}")
        nf = tuple(sorted({int(v) for v in vals}))
        s(self, "n_fibers", nf)

    def bounds(self) -> dict[str, tuple[float, float]]:
        """(lo, hi) of each continuous variable of :data:`CONTINUOUS`."""
        return {"r_mm": (self.r_min_mm, self.r_max_mm), "h_max_mm": (self.h_min_mm, self.h_max_mm),
                "alpha_deg": self.alpha_deg, "t_mm": self.t_mm,
                "fiber_diameter_mm": self.fiber_diameter_mm}


@dataclass(frozen=True)
class DesignProblem:
    """Targets, limits and the base design; ``targets`` orders the margins (strokes, forces,
    then the radius)."""

    strokes: tuple[StrokeTarget, ...] = ()
    forces: tuple[ForceTarget, ...] = ()
    limits: Limits = field(default_factory=Limits)
    base: MuscleDesign = field(default_factory=lambda: preset(BASE_PRESET))

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "strokes", tuple(self.strokes))
        s(self, "forces", tuple(self.forces))
        if not self.strokes and not self.forces:
            raise ValueError("a design problem needs at least one stroke or force target")
        for t in self.strokes + self.forces:
            if not isinstance(t, StrokeTarget | ForceTarget):
                raise ValueError(f"targets must be StrokeTarget or ForceTarget, got {t!r}")
            if t.p_kpa > self.limits.p_kpa_max:
                raise ValueError(f"target pressure {t.p_kpa:g} kPa ({t.label}) is above the "
                                 f"limit p_kpa_max = {self.limits.p_kpa_max:g} kPa")
        if not isinstance(self.base, MuscleDesign):
            raise ValueError(f"base must be a MuscleDesign, got {type(self.base).__name__}")

    @property
    def pressures(self) -> tuple[float, ...]:
        """Pressures solved for each design: the targets' and p_kpa_max (for the radius)."""
        return tuple(sorted({t.p_kpa for t in self.strokes + self.forces}
                            | {self.limits.p_kpa_max}))

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(t.label for t in self.strokes + self.forces) + (
            f"r_max <= {self.limits.r_max_mm:g} mm",)

    def variables(self) -> dict[str, tuple[float, float]]:
        """The continuous variables that are free (lo < hi), with their bounds."""
        return {k: v for k, v in self.limits.bounds().items() if v[1] > v[0]}

    def design(self, values: dict, n_fibers: int) -> MuscleDesign:
        """The base design with the variable ``values`` and the fiber count."""
        fixed = {k: v[0] for k, v in self.limits.bounds().items() if v[1] <= v[0]}
        return self.base.with_(**fixed, **values, n_fibers=int(n_fibers))

    # ---- JSON ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        lim = asdict(self.limits)
        return {"strokes": [asdict(t) for t in self.strokes],
                "forces": [asdict(t) for t in self.forces],
                "limits": {k: list(v) if isinstance(v, tuple) else v for k, v in lim.items()},
                "base": self.base.to_dict()}

    @classmethod
    def from_dict(cls, d: dict) -> DesignProblem:
        known = {"strokes", "forces", "curve", "limits", "base", "preset"}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown design problem keys {sorted(unknown)}; valid: "
                             f"{sorted(known)}")
        if not isinstance(d, dict):
            raise ValueError(f"a design problem must be a JSON object, got {type(d).__name__}")

        def targets(key, cls, example):  # a list of objects with the target's fields
            items = d.get(key, [])
            if not isinstance(items, list) or not all(isinstance(t, dict) for t in items):
                raise ValueError(f"{key} must be a list of objects like {example}, got "
                                 f"{items!r}"[:200])
            out = []
            for i, t in enumerate(items):
                try:
                    out.append(cls(**t))
                except TypeError as exc:  # unknown or missing fields
                    raise ValueError(f"{key}[{i}] must be like {example}, got {t!r} ({exc})"
                                     ) from None
            return out

        strokes = targets("strokes", StrokeTarget, '{"p_kpa": 50, "eps_min": 0.2}')
        forces = targets("forces", ForceTarget, '{"p_kpa": 50, "eps": 0.1, "force_n_min": 100}')
        curve = d.get("curve")
        if curve is not None:  # {"p_kpa": 50, "points": [[eps, F], ...]}
            try:
                p = curve["p_kpa"]
                forces += [ForceTarget(p, e, f) for e, f in curve["points"]]
            except (KeyError, TypeError, ValueError):
                raise ValueError('curve must be {"p_kpa": p, "points": [[eps, F_N], ...]}'
                                 ) from None
        limits = d.get("limits", {})
        if not isinstance(limits, dict):
            raise ValueError(f"limits must be an object of limits (e.g. {{\"r_max_mm\": 30}}), "
                             f"got {limits!r}")
        try:
            lim = Limits(**{k: tuple(v) if isinstance(v, list) else v for k, v in limits.items()})
        except TypeError as exc:
            raise ValueError(f"limits: {exc}") from None
        if "base" in d:
            try:
                base = MuscleDesign.from_dict(d["base"])
            except (TypeError, AttributeError, KeyError, IndexError) as exc:
                raise ValueError(f"base is not a design (MuscleDesign.to_dict's fields): "
                                 f"{exc!r}"[:300]) from None
        else:
            base = preset(d.get("preset", BASE_PRESET))
        return cls(tuple(strokes), tuple(forces), lim, base)


__all__ = ["CONTINUOUS", "DesignProblem", "ForceTarget", "Limits", "StrokeTarget"]
