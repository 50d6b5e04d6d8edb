"""The muscle model as one record, apart from the numerical method: :class:`ModelSpec`.

A spec is the design (geometry, rubber, fibers, N, bending and the rubber's stretch measure),
the fiber law (:mod:`hpam_core.model.fiber`) and the confinement (a pipe's radius, or none). What
solves it (``method=``) and how precisely (``options``: tolerances, iteration limits, linear
algebra) is not part of it. Frozen and hashable: :meth:`ModelSpec.key` is the cache key of
everything computed from the model (force tables, maps).

Every entry that took a :class:`~hpam_core.model.design.MuscleDesign` (``solve``, ``max_contraction``,
``sweep``, ``get_table``, ``ForceTable.build``) takes a spec too; a bare design is the spec with
inextensible fibers and no pipe. The former model switches among the solver's options
(``fiber_compliance``, ``pipe_radius_mm``) are mapped onto the spec by :func:`as_spec` (with a
DeprecationWarning where ``options`` are the method's).
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from .design import MuscleDesign
from .fiber import FiberLaw, Inextensible, LinearElastic, Superelastic, fiber_law_from_dict

#: the former solver options that chose the model (mapped onto a spec by :func:`as_spec`)
MODEL_OPTIONS = ("fiber_compliance", "pipe_radius_mm")


@dataclass(frozen=True)
class ModelSpec:
    """Design + fiber law + confinement (module docstring). ``pipe_radius_mm``: None (free) or
    a radius > the design's r_mm (the lids fit inside the pipe)."""

    design: MuscleDesign
    fiber: FiberLaw = field(default_factory=Inextensible)
    pipe_radius_mm: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.design, MuscleDesign):
            raise ValueError(f"design must be a MuscleDesign, got {type(self.design).__name__}")
        if not isinstance(self.fiber, (Inextensible, LinearElastic, Superelastic)):
            raise ValueError(f"fiber must be a fiber law (hpam_core.model.fiber: Inextensible, "
                             f"LinearElastic, Superelastic), got {self.fiber!r}")
        if self.fiber.extensible:
            for name in ("n_fibers", "fiber_diameter_mm", "fiber_modulus_mpa"):
                if getattr(self.design, name) <= 0:
                    raise ValueError(f"a {self.fiber.name} fiber law needs design {name} > 0, "
                                     f"got {getattr(self.design, name)}")
        if isinstance(self.fiber, Superelastic) and self.fiber.transformed and \
                len(self.fiber.transformed) != self.design.n_joints - 1:
            raise ValueError(f"fiber transformed has {len(self.fiber.transformed)} entries, the "
                             f"design has n_joints - 1 = {self.design.n_joints - 1} links")
        R = self.pipe_radius_mm
        if R is not None:
            if isinstance(R, (bool, np.bool_)) or not isinstance(R, numbers.Real) \
                    or not math.isfinite(R) or R <= 0.0:
                raise ValueError(f"pipe_radius_mm must be a finite radius > 0 mm, got {R!r}")
            if R <= self.design.r_mm:
                raise ValueError(f"pipe_radius_mm must be > r_mm = {self.design.r_mm} mm (the "
                                 f"lids fit inside the pipe), got {R}")
            object.__setattr__(self, "pipe_radius_mm", float(R) + 0.0)

    # ---- what the model is ------------------------------------------------------------------
    @property
    def stretch(self) -> str:
        """The rubber's meridional stretch measure (the design's ``stretch``)."""
        return self.design.stretch

    @property
    def plain(self) -> bool:
        """Inextensible fibers, no pipe: the paper's model (every method solves it)."""
        return not self.fiber.extensible and self.pipe_radius_mm is None

    def with_design(self, **changes) -> ModelSpec:
        """The spec of the design with some fields changed (a history of a superelastic fiber
        does not carry over to another chain length: it is dropped then)."""
        d = self.design.with_(**changes)
        fiber = self.fiber
        if isinstance(fiber, Superelastic) and d.n_joints != self.design.n_joints:
            fiber = fiber.virgin()
        return replace(self, design=d, fiber=fiber)

    # ---- identity -----------------------------------------------------------------------------
    def model_dict(self) -> dict:
        """The spec beside its design: ``{"fiber": ..., "pipe_radius_mm": ...}`` (JSON-able)."""
        return {"fiber": self.fiber.to_dict(), "pipe_radius_mm": self.pipe_radius_mm}

    def to_dict(self) -> dict:
        return {"design": self.design.to_dict(), **self.model_dict()}

    @classmethod
    def from_dict(cls, d: dict) -> ModelSpec:
        return cls(design=MuscleDesign.from_dict(d["design"]),
                   fiber=fiber_law_from_dict(d.get("fiber", {"law": "inextensible"})),
                   pipe_radius_mm=d.get("pipe_radius_mm"))

    def key(self) -> str:
        """Stable content hash (hex, 16 chars) of every field of the spec."""
        blob = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def variant(self) -> dict:
        """What the spec adds to its design, in the short form cache names use (``{}`` for the
        paper's model; ``{"fiber_compliance": True}`` for linear fibers of the default strength,
        ``{"pipe_radius_mm": R}``, otherwise the fiber law's record): the table file names of
        the former options stay valid."""
        out: dict = {}
        f = self.fiber
        default_strength = f.strength_mpa == type(f)().strength_mpa
        if isinstance(f, LinearElastic) and default_strength:
            out["fiber_compliance"] = True
        elif not (isinstance(f, Inextensible) and default_strength):
            out["fiber"] = f.to_dict()
        if self.pipe_radius_mm is not None:
            out["pipe_radius_mm"] = self.pipe_radius_mm
        return out


def design_of(model) -> MuscleDesign:
    """The design of a spec, or the design itself."""
    return model.design if isinstance(model, ModelSpec) else model


def as_spec(model, options: dict | None = None, *, warn: bool = True,
            stacklevel: int = 3) -> tuple[ModelSpec, dict | None]:
    """``(spec, method options)`` of a design or spec and an ``options`` dict: the former model
    options (:data:`MODEL_OPTIONS`) are taken out of ``options`` and put on the spec
    (``fiber_compliance: True`` -> :class:`LinearElastic`, ``pipe_radius_mm: R`` -> the pipe),
    with a DeprecationWarning if ``warn``. ValueError for a bad value (naming ``options <key>``)
    or a conflict with the spec given."""
    if isinstance(model, ModelSpec):
        spec = model
    elif isinstance(model, MuscleDesign):
        spec = ModelSpec(model)
    else:
        raise ValueError(f"design must be a MuscleDesign or a ModelSpec, "
                         f"got {type(model).__name__}")
    # the solver's options_dict check, here so the model does not import the solver
    if options is not None and not isinstance(options, dict):
        raise ValueError(f"options must be a dict (or None), got {type(options).__name__}")
    o = options or {}
    legacy = [k for k in MODEL_OPTIONS if k in o]
    if not legacy:
        return spec, options
    rest = {k: v for k, v in o.items() if k not in MODEL_OPTIONS}
    fc = o.get("fiber_compliance", False)
    if not isinstance(fc, (bool, np.bool_)):
        raise ValueError(f"options fiber_compliance must be True or False, got {fc!r}")
    R = o.get("pipe_radius_mm")
    if R is not None and (isinstance(R, (bool, np.bool_)) or not isinstance(R, numbers.Real)
                          or not math.isfinite(R) or R <= 0.0):
        raise ValueError(f"options pipe_radius_mm must be a finite radius > 0 mm, got {R!r}")
    changes: dict = {}
    if fc and not spec.fiber.extensible:
        changes["fiber"] = LinearElastic()
    elif fc and not isinstance(spec.fiber, LinearElastic):
        raise ValueError(f"options fiber_compliance conflicts with the spec's fiber law "
                         f"{spec.fiber.name!r}")
    if R is not None:
        if spec.pipe_radius_mm is not None and spec.pipe_radius_mm != float(R):
            raise ValueError(f"options pipe_radius_mm = {R} conflicts with the spec's "
                             f"{spec.pipe_radius_mm}")
        changes["pipe_radius_mm"] = R
    if changes:
        try:
            spec = replace(spec, **changes)
        except ValueError as e:
            raise ValueError(f"options {e}") from None
    if warn and (fc or R is not None):
        warnings.warn("model choices among the solver options (fiber_compliance, "
                      "pipe_radius_mm) are deprecated: pass a hpam_core.ModelSpec(design, "
                      "fiber=LinearElastic(), pipe_radius_mm=R)", DeprecationWarning,
                      stacklevel=stacklevel)
    return spec, (rest or None)


__all__ = ["MODEL_OPTIONS", "ModelSpec", "as_spec", "design_of"]
