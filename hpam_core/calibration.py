"""Calibration of an h-PAM design to measured points: weighted least squares with the solver's
exact sensitivities (:func:`hpam_core.sensitivities`), confidence intervals, held-out residuals.

Measurements (:class:`Measurement`, or a CSV file, :func:`read_measurements`) are of two kinds:

- a force point: the muscle held at contraction ``eps`` (of the nominal h_max) at ``p_kpa``
  pulls with ``force_n`` (N), standard deviation ``sigma`` (N);
- a free-contraction point (``force_n`` empty): the unloaded muscle at ``p_kpa`` contracts by
  ``eps``, standard deviation ``sigma`` (dimensionless).

CSV format (UTF-8, comma separated, a header row, ``#`` lines are comments)::

    p_kpa,eps,force_n,sigma,set
    50,0.151,,0.005,fit          # free contraction at 50 kPa: 15.1 % +- 0.5 %
    50,0.05,120.0,5.0,holdout     # force at eps = 0.05, 50 kPa: 120 N +- 5 N

``set`` is ``fit`` (used by the fit) or ``holdout`` (residuals only, for validation); empty
means ``fit``. Units: kPa, dimensionless, N; sigma in the unit of the measured quantity.

Parameters that can be fitted: the keys of :data:`FITTABLE` (design fields, and
``ogden_scale``, a factor on the base design's Ogden moduli). The residuals are
r_i = (model_i - measured_i) / sigma_i and the Jacobian is exact (the implicit function theorem
on each equilibrium's KKT system). Identifiability: the thin shell's energy is linear in mu t
(``ogden_scale`` and ``t_mm`` enter only as a product), so fit one of the two, never both.
Confidence intervals: the linearised covariance
(J^T J)^-1 at the optimum (sigma taken as known), 95 % as 1.96 standard deviations; with fewer
fit points than parameters the fit is refused (the data cannot identify them).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy import optimize

from .design import MuscleDesign, OgdenMaterial
from .sensitivity import sensitivities
from .solver import solve

FITTABLE = ("ogden_scale", "t_mm", "alpha_deg", "h_max_mm", "r_mm", "fiber_modulus_mpa")


@dataclass(frozen=True)
class Measurement:
    """One measured point (module docstring): p_kpa (kPa, > 0), eps (in [0, 1)), force_n (N, or
    None for a free contraction), sigma (> 0, unit of the measured value), holdout flag."""

    p_kpa: float
    eps: float
    force_n: float | None = None
    sigma: float = 1.0
    holdout: bool = False

    def __post_init__(self) -> None:
        for name, lo in (("p_kpa", 0.0), ("sigma", 0.0)):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > lo):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        if not (math.isfinite(float(self.eps)) and 0.0 <= self.eps < 1.0):
            raise ValueError(f"eps must be in [0, 1), got {self.eps!r}")
        if self.force_n is not None and not math.isfinite(float(self.force_n)):
            raise ValueError(f"force_n must be finite or empty, got {self.force_n!r}")

    @property
    def kind(self) -> str:
        return "free" if self.force_n is None else "force"


def read_measurements(path) -> list[Measurement]:
    """Measurements from a CSV file of the module docstring's format; ValueError names the row."""
    out = []
    with Path(path).open(newline="", encoding="utf-8") as fh:
        rows = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.DictReader(rows)
    need = {"p_kpa", "eps", "force_n", "sigma"}
    if reader.fieldnames is None or not need <= {f.strip() for f in reader.fieldnames}:
        raise ValueError(f"{path}: the header must have the columns {sorted(need)} (and set)")
    for i, row in enumerate(reader, start=2):
        row = {k.strip(): (v.split("#")[0].strip() if v else "") for k, v in row.items() if k}
        try:
            s = row.get("set", "") or "fit"
            if s not in ("fit", "holdout"):
                raise ValueError(f"set must be fit or holdout, got {s!r}")
            out.append(Measurement(
                p_kpa=float(row["p_kpa"]), eps=float(row["eps"]),
                force_n=float(row["force_n"]) if row["force_n"] else None,
                sigma=float(row["sigma"]), holdout=s == "holdout"))
        except (ValueError, KeyError) as e:
            raise ValueError(f"{path}: data row at line {i}: {e}") from None
    return out


def apply(base: MuscleDesign, values: dict[str, float]) -> MuscleDesign:
    """``base`` with the fitted values (``ogden_scale`` multiplies the base Ogden moduli)."""
    changes = {k: v for k, v in values.items() if k != "ogden_scale"}
    d = replace(base, **changes) if changes else base
    if "ogden_scale" in values:
        s = float(values["ogden_scale"])
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"ogden_scale must be > 0, got {s}")
        d = replace(d, ogden=OgdenMaterial(mu_mpa=tuple(s * m for m in base.ogden.mu_mpa),
                                           alpha=base.ogden.alpha))
    return d


def predict(design: MuscleDesign, m: Measurement, names=()) -> tuple[float, np.ndarray]:
    """Model value of measurement ``m`` (N or eps) and its derivatives over ``names`` (per unit
    of each parameter; ``ogden_scale`` per unit factor at the design's own moduli)."""
    if m.kind == "free":
        res = solve(design, m.p_kpa)
        val = res.eps
    else:
        res = solve(design, m.p_kpa, eps=m.eps)
        val = res.force_n
    if not res.success:
        raise RuntimeError(f"solve did not converge at p = {m.p_kpa} kPa, eps = {m.eps}: "
                           f"{res.message}")
    if not names:
        return float(val), np.zeros(0)
    s = sensitivities(res, design)
    return float(val), np.array([s[n] for n in names])


@dataclass(frozen=True)
class Calibration:
    """A fit: parameter names, values, standard errors and 95 % intervals; weighted residuals
    (model - measured) / sigma on the fit and held-out points before and after; the fitted
    design; scipy's status message."""

    names: tuple[str, ...]
    values: np.ndarray
    std: np.ndarray
    ci95: np.ndarray  # (n, 2)
    residuals_before: np.ndarray
    residuals_after: np.ndarray
    holdout_before: np.ndarray
    holdout_after: np.ndarray
    design: MuscleDesign
    message: str
    metadata: dict = field(default_factory=dict)


def calibrate(base: MuscleDesign, data, names, x0: dict | None = None) -> Calibration:
    """Fit the parameters ``names`` (of :data:`FITTABLE`) of ``base`` to ``data`` (a list of
    :class:`Measurement` or a CSV path). Starting values: ``x0`` or the base's own (1 for
    ogden_scale)."""
    data = read_measurements(data) if isinstance(data, (str, Path)) else list(data)
    names = tuple(names)
    for n in names:
        if n not in FITTABLE:
            raise ValueError(f"names: {n!r} is not one of {FITTABLE}")
    fit = [m for m in data if not m.holdout]
    held = [m for m in data if m.holdout]
    if len(fit) < len(names):
        raise ValueError(f"{len(fit)} fit points cannot identify {len(names)} parameters "
                         f"({names}): fit fewer")
    start = {n: (1.0 if n == "ogden_scale" else float(getattr(base, n))) for n in names}
    start.update(x0 or {})
    p0 = np.array([start[n] for n in names], float)

    def design_of(p):
        return apply(base, dict(zip(names, p)))

    def resid(p, pts):
        d = design_of(p)
        return np.array([(predict(d, m)[0] - (m.eps if m.kind == "free" else m.force_n))
                         / m.sigma for m in pts])

    def jac(p):
        d = design_of(p)
        rows = []
        for m in fit:
            g = predict(d, m, names)[1]
            if "ogden_scale" in names:  # per unit factor at d's moduli -> per unit of the value
                k = names.index("ogden_scale")
                g[k] /= p[k]
            rows.append(g / m.sigma)
        return np.array(rows)

    r0 = resid(p0, fit)
    h0 = resid(p0, held) if held else np.zeros(0)
    sol = optimize.least_squares(lambda p: resid(p, fit), p0, jac=jac, method="trf",
                                 x_scale=np.maximum(np.abs(p0), 1e-3), xtol=1e-12, ftol=1e-12,
                                 gtol=1e-12, bounds=(np.full(len(names), 1e-6), np.inf))
    J = jac(sol.x)
    try:
        cov = np.linalg.inv(J.T @ J)
        std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        std = np.full(len(names), np.inf)
    d = design_of(sol.x)
    meta = {"fit": {n: float(v) for n, v in zip(names, sol.x)},
            "std": {n: float(s) for n, s in zip(names, std)},
            "data": [vars(m) for m in data], "base_design": base.design_hash()}
    return Calibration(
        names=names, values=sol.x, std=std,
        ci95=np.stack([sol.x - 1.96 * std, sol.x + 1.96 * std], axis=1),
        residuals_before=r0, residuals_after=resid(sol.x, fit),
        holdout_before=h0, holdout_after=resid(sol.x, held) if held else np.zeros(0),
        design=d, message=str(sol.message), metadata=meta)


def calibrated_table(cal: Calibration, **build_kw):
    """The calibrated design's :class:`hpam_core.table.ForceTable` (``ForceTable.build`` with
    ``build_kw``), its metadata recording the data and the fit under ``"calibration"``."""
    from .table import ForceTable

    t = ForceTable.build(cal.design, **build_kw)
    return replace(t, meta={**t.meta, "calibration": cal.metadata})


#: The paper's measured values (Section IV-B) for the Table 1 prototype (alpha = 60, 50 kPa):
#: 15.1 % free contraction. The 184 N initial force is F at eps = 0, infinite for inextensible
#: fibers (it needs the fiber-compliance option, which the exact sensitivities do not cover),
#: so it is not a fit point; the McKibben's 6.0 % belongs to another muscle type. One point:
#: one parameter. sigma 0.5 % is an assumption (read off a 50 mm muscle to ~0.25 mm).
PAPER_HPAM = (Measurement(p_kpa=50.0, eps=0.151, force_n=None, sigma=0.005),)


__all__ = ["FITTABLE", "PAPER_HPAM", "Calibration", "Measurement", "apply", "calibrate",
           "calibrated_table", "predict", "read_measurements"]
