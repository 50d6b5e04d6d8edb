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

Parameters that can be fitted: the keys of :data:`FITTABLE` (design fields, ``ogden_scale``, a
factor on the base design's Ogden moduli, and ``fiber_slack_mm``, below). The residuals are
r_i = (model_i - measured_i) / sigma_i and the Jacobian is exact (the implicit function theorem
on each equilibrium's KKT system). Identifiability: the thin shell's energy is linear in mu t
(``ogden_scale`` and ``t_mm`` enter only as a product), so fit one of the two, never both.

Elastic fibers (``fiber_compliance=True``): every solve uses the solver option
``fiber_compliance`` (fibers of modulus ``fiber_modulus_mpa`` stretch, link compliance
D = L / (N_f E A)), so a force at the relaxed height (eps = 0, the paper's 184 N) is finite and
``fiber_modulus_mpa`` fits the fibers' axial compliance (it sets their bending stiffness E I as
well, one modulus); without it a force point at eps = 0 is refused (inextensible fibers: F is
unbounded there).

Fiber slack (``fiber_slack_mm`` = s >= 0, a loose handmade fiber): the fibers come taut at the
lid separation h_max + s instead of h_max. The model is the design with h_max + s (straight
taut fibers, the rubber's relaxed state at that height: an approximation, the tube of a real
muscle is moulded at h_max); the measurements keep their nominal reference, h = h_max (1 - eps),
so a free contraction is eps = 1 - (h_max + s)(1 - eps_model) / h_max and a force point is the
model's force at that height. Its derivatives are the h_max sensitivities (at fixed height for
a force point). ``h_max_mm`` and ``fiber_slack_mm`` are not fitted together.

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

from ..derivatives.sensitivity import sensitivities
from ..model.design import MuscleDesign, OgdenMaterial
from ..model.fiber import FiberLaw, Inextensible, LinearElastic
from ..model.spec import ModelSpec
from ..solver import solve

FITTABLE = ("ogden_scale", "t_mm", "alpha_deg", "h_max_mm", "r_mm", "fiber_modulus_mpa",
            "fiber_slack_mm")
SLACK = "fiber_slack_mm"
FORCE_N_MAX = 1e6
"""Largest measured force accepted (N): 100 t; the paper's muscles pull ~200 N."""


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
        if self.force_n is not None and not (math.isfinite(float(self.force_n))
                                             and 0.0 <= float(self.force_n) <= FORCE_N_MAX):
            raise ValueError(f"force_n must be in [0, {FORCE_N_MAX:g}] N (a muscle pulls) or "
                             f"empty, got {self.force_n!r}")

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
    """``base`` with the fitted values (``ogden_scale`` multiplies the base Ogden moduli;
    ``fiber_slack_mm`` is not a design field: see :func:`predict`, it is ignored here)."""
    changes = {k: v for k, v in values.items() if k not in ("ogden_scale", SLACK)}
    d = replace(base, **changes) if changes else base
    if "ogden_scale" in values:
        s = float(values["ogden_scale"])
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"ogden_scale must be > 0, got {s}")
        d = replace(d, ogden=OgdenMaterial(mu_mpa=tuple(s * m for m in base.ogden.mu_mpa),
                                           alpha=base.ogden.alpha))
    return d


def predict(design: MuscleDesign, m: Measurement, names=(), *, fiber_slack_mm: float = 0.0,
            fiber_compliance: bool = False,
            fiber: FiberLaw | None = None) -> tuple[float, np.ndarray]:
    """Model value of measurement ``m`` (N or eps) and its derivatives over ``names`` (per unit
    of each parameter; ``ogden_scale`` per unit factor at the design's own moduli).

    ``design`` is the nominal one (``m.eps`` is of its h_max); the model's fibers come taut at
    h_max + ``fiber_slack_mm`` (mm, >= 0; module docstring). ``fiber_compliance``: elastic
    fibers (:class:`hpam_core.model.fiber.LinearElastic`), needed for a force at eps = 0; ``fiber``:
    any fiber law (the value only, no derivatives, for a superelastic one)."""
    s = float(fiber_slack_mm)
    if not (math.isfinite(s) and s >= 0.0):
        raise ValueError(f"fiber_slack_mm must be finite and >= 0, got {fiber_slack_mm!r}")
    if SLACK in names and "h_max_mm" in names:
        raise ValueError("names: h_max_mm and fiber_slack_mm move the same length, fit one")
    h0 = design.h_max_mm
    H = h0 + s
    law = LinearElastic() if fiber_compliance else (fiber if fiber is not None
                                                      else Inextensible())
    extensible = law.extensible
    model = ModelSpec(design.with_(h_max_mm=H) if s > 0.0 else design, law)
    hold = "h_mm" if SLACK in names else "eps"
    if m.kind == "free":
        res = solve(model, m.p_kpa)
    else:
        h = h0 * (1.0 - m.eps)
        if h >= H and not extensible:
            raise ValueError(f"a force at eps = {m.eps:g} (the fibers' taut length) is finite "
                             "only with elastic fibers: calibrate with fiber_compliance=True")
        if h >= H:  # the relaxed height itself (h > H is not reached: s >= 0, eps >= 0)
            res = solve(model, m.p_kpa, eps=0.0)
        else:
            res = solve(model, m.p_kpa, h)
    if not res.success:
        raise RuntimeError(f"solve did not converge at p = {m.p_kpa} kPa, eps = {m.eps}: "
                           f"{res.message}")
    # a free contraction is quoted against the nominal h_max: eps = 1 - H (1 - eps_model) / h0
    free = m.kind == "free"
    val = 1.0 - H * (1.0 - res.eps) / h0 if free else res.force_n
    if not names:
        return float(val), np.zeros(0)
    sens = sensitivities(res, model.design, hold=hold)
    out = []
    for n in names:
        if n == SLACK:  # d/dH of the model at the measured height
            g = sens["h_max_mm"]
            out.append(-(1.0 - res.eps) / h0 + H / h0 * g if free else g)
        else:
            out.append(H / h0 * sens[n] if free else sens[n])
    return float(val), np.array(out)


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
    success: bool = True
    """False when the fit failed: scipy did not converge, a parameter ended at its bound (the
    fit wanted beyond it: 'gtol satisfied' there is no fit), or the residuals are not finite;
    ``message`` says which."""


def calibrate(base: MuscleDesign, data, names, x0: dict | None = None, *,
              fiber_compliance: bool = False) -> Calibration:
    """Fit the parameters ``names`` (of :data:`FITTABLE`) of ``base`` to ``data`` (a list of
    :class:`Measurement` or a CSV path). Starting values: ``x0`` or the base's own (1 for
    ogden_scale, 0 for fiber_slack_mm). ``fiber_compliance``: elastic fibers in every solve
    (module docstring). The fitted design has h_max + the fitted slack (its fibers' taut
    length); ``metadata`` records the nominal h_max and the slack."""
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
    if SLACK in names and "h_max_mm" in names:
        raise ValueError("names: h_max_mm and fiber_slack_mm move the same length, fit one")
    start = {n: (1.0 if n == "ogden_scale" else 0.0 if n == SLACK else float(getattr(base, n)))
             for n in names}
    start.update(x0 or {})
    p0 = np.array([start[n] for n in names], float)

    def design_of(p):
        return apply(base, dict(zip(names, p)))

    def slack_of(p):
        return float(p[names.index(SLACK)]) if SLACK in names else 0.0

    kw = {"fiber_compliance": fiber_compliance}

    def resid(p, pts):
        d = design_of(p)
        return np.array([(predict(d, m, fiber_slack_mm=slack_of(p), **kw)[0]
                          - (m.eps if m.kind == "free" else m.force_n)) / m.sigma for m in pts])

    def jac(p):
        d = design_of(p)
        rows = []
        for m in fit:
            g = predict(d, m, names, fiber_slack_mm=slack_of(p), **kw)[1]
            if "ogden_scale" in names:  # per unit factor at d's moduli -> per unit of the value
                k = names.index("ogden_scale")
                g[k] /= p[k]
            rows.append(g / m.sigma)
        return np.array(rows)

    r0 = resid(p0, fit)
    h0 = resid(p0, held) if held else np.zeros(0)
    # slack: from 0 mm, on the scale of 1 mm; the others on the scale of their value
    x_scale = np.array([1.0 if n == SLACK else max(abs(v), 1e-3) for n, v in zip(names, p0)])
    lower = np.array([0.0 if n == SLACK else 1e-6 for n in names])
    sol = optimize.least_squares(lambda p: resid(p, fit), p0, jac=jac, method="trf",
                                 x_scale=x_scale, xtol=1e-12, ftol=1e-12,
                                 gtol=1e-12, bounds=(lower, np.inf))
    J = jac(sol.x)
    try:
        cov = np.linalg.inv(J.T @ J)
        std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        std = np.full(len(names), np.inf)
    problems = []
    if not sol.success:
        problems.append("least_squares did not converge")
    at_bound = [n for n, a in zip(names, sol.active_mask) if a != 0]
    if at_bound:
        problems.append(f"{', '.join(at_bound)} ended at the lower bound (the data ask for "
                        "a value beyond it)")
    r_after = resid(sol.x, fit)
    if not (np.all(np.isfinite(r_after)) and np.all(np.isfinite(std))):
        problems.append("residuals or standard errors are not finite")
    d = design_of(sol.x)
    slack = slack_of(sol.x)
    if slack > 0.0:
        d = d.with_(h_max_mm=d.h_max_mm + slack)
    meta = {"fit": {n: float(v) for n, v in zip(names, sol.x)},
            "std": {n: float(s) for n, s in zip(names, std)},
            "data": [vars(m) for m in data], "base_design": base.design_hash(),
            "fiber_compliance": bool(fiber_compliance), "nominal_h_max_mm": base.h_max_mm,
            "fiber_slack_mm": slack}
    return Calibration(
        names=names, values=sol.x, std=std,
        ci95=np.stack([sol.x - 1.96 * std, sol.x + 1.96 * std], axis=1),
        residuals_before=r0, residuals_after=r_after,
        holdout_before=h0, holdout_after=resid(sol.x, held) if held else np.zeros(0),
        design=d, message=("FAILED: " + "; ".join(problems) + f" ({sol.message})" if problems
                           else str(sol.message)),
        metadata=meta, success=not problems)


def calibrated_table(cal: Calibration, **build_kw):
    """The calibrated design's :class:`hpam_core.table.ForceTable` (``ForceTable.build`` with
    ``build_kw``), its metadata recording the data and the fit under ``"calibration"``."""
    from ..table import ForceTable

    model = cal.design
    if cal.metadata.get("fiber_compliance"):  # the table of the model that was fitted
        model = ModelSpec(cal.design, LinearElastic())
    t = ForceTable.build(model, **build_kw)
    return replace(t, meta={**t.meta, "calibration": cal.metadata})


#: The paper's measured values (Section IV-B) for the Table 1 prototype (alpha = 60, 50 kPa):
#: 15.1 % free contraction. One point: one parameter. sigma 0.5 % is an assumption (read off a
#: 50 mm muscle to ~0.25 mm). The McKibben's 6.0 % belongs to another muscle type.
PAPER_HPAM = (Measurement(p_kpa=50.0, eps=0.151, force_n=None, sigma=0.005),)

#: The paper's 184 N initial force (F at eps = 0, 50 kPa, alpha = 60): finite only with elastic
#: fibers (``calibrate(..., fiber_compliance=True)``). sigma 5 % (9.2 N) is an assumption (the
#: paper gives no uncertainty).
PAPER_HPAM_FORCE = Measurement(p_kpa=50.0, eps=0.0, force_n=184.0, sigma=9.2)

#: Both h-PAM points: two measurements, at most two parameters, and only a pair whose two
#: columns of the Jacobian are independent (benchmarks/bench_muscle_types.py, calibrate).
PAPER_HPAM_BOTH = (*PAPER_HPAM, PAPER_HPAM_FORCE)


__all__ = ["FITTABLE", "PAPER_HPAM", "PAPER_HPAM_BOTH", "PAPER_HPAM_FORCE", "Calibration", "Measurement", "apply", "calibrate",
           "calibrated_table", "predict", "read_measurements"]
