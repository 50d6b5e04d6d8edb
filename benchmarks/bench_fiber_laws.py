"""The fiber laws against the paper's prototype, and the experiment that tells the calibration
explanations apart (issue 24).

    python benchmarks/bench_fiber_laws.py                      # both sections
    python benchmarks/bench_fiber_laws.py --section laws
    python benchmarks/bench_fiber_laws.py --section cycle --figure fiber_cycle.png --step 2.5

Sections
  laws    Table 1 a60 at 50 kPa under each fiber law (hpam_core.model.fiber: inextensible, linear
          elastic, superelastic NiTi; the last also with the rubber scale that puts its free
          contraction on the measured 15.1 %): the force at eps = 0 (unbounded for inextensible
          fibers: F at eps = 0.01 is printed), the free contraction, the largest fiber stress
          at both points and whether it exceeds the strength (1068 MPa), beside the measured
          184 N and 15.1 %.
  cycle   For each explanation of the gap between the model (21.6 %, 668 N at eps 0.01) and
          the measurements that the calibration fits (hpam_core.calibration.fit; fitted here, in
          this run): rubber scale (inextensible); rubber scale + fiber modulus (elastic fibers,
          both points); slack + rubber (elastic, both points); slack alone (elastic, both
          points, least squares); the superelastic fiber with the rubber scale fitted to the
          15.1 % (a 1-D root in this script, the sensitivities do not cover that law): the free
          contraction (of the nominal h_max) on a pressure cycle 0 -> 50 -> 0 kPa
          (hpam_core.pressure_cycle, a superelastic fiber carrying its transformation history).
          Printed as a table (up / down columns for the superelastic fiber, the only one with
          hysteresis) and drawn (``--figure``).

Measured (2026-12-22, load ~14 on 2 cores; CPU seconds are this process's):
  laws: F(eps = 0) / stress / eps_max / stress at eps_max, 50 kPa, Table 1 a60
    inextensible    unbounded (668 N at eps 0.01, 3257 MPa)   22.58 %   860 MPa
    linear elastic  325.9 N, 1905 MPa (beyond the strength)    21.55 %   872 MPa
    superelastic    173.1 N, 1397 MPa (transformed, martensite 17.48 %   923 MPa
                    loading beyond the plateau)
    superelastic with the rubber x16.77 that gives 15.10 %: 160.1 N, 1341 MPa
    (measured 184 N, 15.1 %); every law's stress at eps = 0 exceeds the 1068 MPa strength.
  cycle (free contraction %, nominal h_max; step 2.5 kPa; 4 s CPU of fits, 2.7 s of cycles):
                                     2.5    5     10    15    20    25    30    40    50 kPa
    rubber x70.4                     1.1   2.6   5.2   7.4   9.2  10.7  11.9  13.8  15.1
    rubber x39.1 + E 22 GPa          2.2   4.4   8.0  10.3  11.9  13.0  13.8  14.7  15.1
    slack 2.39 mm + rubber x25.5    -1.2   2.2   6.8   9.6  11.4  12.6  13.4  14.5  15.1
    slack 4.10 mm                   14.2  16.0  16.8  17.0  17.1  17.1  17.0  16.9  16.7
    superelastic + rubber x16.8 up   5.3   9.3  13.8  16.0  17.2  13.7  13.9  14.7  15.1
                                down 5.3   9.3  11.7  10.9  12.4  13.3  13.9  14.7  15.1
  The superelastic fibers transform at 22.5-25 kPa on the way up (all links at once: a jump of
  the free length) and revert below ~10 kPa on the way down. At 10 kPa the explanations span
  5.2-16.8 %, and only the superelastic fiber differs up and down: a cycle 0-50-0 kPa with the
  free length read at 10 and 20 kPa separates all five. (The notes' 10.7 % at 10 kPa for the
  4.1 mm slack is not reproduced: this fit, least squares on both points with elastic fibers,
  gives 16.8 %; its 50 kPa value is 16.7 %, it cannot meet both points.)
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from scipy import optimize

from hpam_core import (
    Inextensible,
    LinearElastic,
    ModelSpec,
    Superelastic,
    max_contraction,
    preset,
    pressure_cycle,
    solve,
)
from hpam_core.calibration.fit import PAPER_HPAM, PAPER_HPAM_BOTH, apply, calibrate

P_KPA = 50.0
MEASURED_F_N = 184.0
MEASURED_EPS = 0.151


def _quiet():
    warnings.simplefilter("ignore", UserWarning)  # the strength warning: the column says it


def superelastic_scale(base, target=MEASURED_EPS, law=None) -> float:
    """The rubber scale at which the superelastic fiber's free contraction at 50 kPa is
    ``target`` (brentq on the Ogden scale)."""
    law = law or Superelastic()

    def gap(s):
        return max_contraction(ModelSpec(apply(base, {"ogden_scale": s}), law), P_KPA).eps - target

    return optimize.brentq(gap, 1.0, 60.0, xtol=1e-4)


def section_laws(base) -> None:
    print(f"== Table 1 a60 at {P_KPA:g} kPa under each fiber law; measured: F(eps = 0) = "
          f"{MEASURED_F_N:g} N, free contraction {100 * MEASURED_EPS:.1f} %")
    print("   stress: the largest fiber stress T / A (MPa); '!' beyond the strength "
          f"({Inextensible().strength_mpa:g} MPa, SMC-017)")
    t0 = time.process_time()
    s_fit = superelastic_scale(base)
    rows = [("inextensible", ModelSpec(base)), ("linear elastic", ModelSpec(base, LinearElastic())),
            ("superelastic", ModelSpec(base, Superelastic())),
            (f"superelastic, rubber x{s_fit:.2f}",
             ModelSpec(apply(base, {"ogden_scale": s_fit}), Superelastic()))]
    print(f"  {'law':30} {'F(eps=0) N':>11} {'stress':>8} {'eps_max %':>9} {'stress':>8} "
          f"{'transformed':>11}")
    for name, spec in rows:
        if spec.fiber.extensible:
            r0 = solve(spec, P_KPA, eps=0.0)
            f0 = f"{r0.force_n:11.1f}"
        else:
            r0 = solve(spec, P_KPA, eps=0.01)
            f0 = f"{r0.force_n:6.0f} @.01"
        rm = max_contraction(spec, P_KPA)
        tr = "-" if rm.fiber_transformed is None else f"{np.mean(rm.fiber_transformed):.2f}"
        print(f"  {name:30} {f0} {r0.fiber_stress_mpa:7.0f}{'!' if r0.fiber_overstressed else ' '}"
              f" {100 * rm.eps:9.2f} {rm.fiber_stress_mpa:7.0f}"
              f"{'!' if rm.fiber_overstressed else ' '} {tr:>11}")
    print(f"  (inextensible: F at eps = 0.01, its F at eps = 0 is unbounded; {time.process_time() - t0:.1f} s CPU)")


def explanations(base):
    """(label, spec, slack_mm) of each explanation, fitted in this run."""
    out = []
    t0 = time.process_time()
    c = calibrate(base, PAPER_HPAM, ["ogden_scale"])
    out.append((f"rubber x{c.values[0]:.1f}", ModelSpec(c.design), 0.0))
    c = calibrate(base, PAPER_HPAM_BOTH, ["ogden_scale", "fiber_modulus_mpa"],
                  fiber_compliance=True)
    out.append((f"rubber x{c.values[0]:.1f} + E {c.values[1] / 1e3:.0f} GPa",
                ModelSpec(c.design, LinearElastic()), 0.0))
    c = calibrate(base, PAPER_HPAM_BOTH, ["fiber_slack_mm", "ogden_scale"], fiber_compliance=True)
    out.append((f"slack {c.values[0]:.2f} mm + rubber x{c.values[1]:.1f}",
                ModelSpec(c.design, LinearElastic()), float(c.values[0])))
    c = calibrate(base, PAPER_HPAM_BOTH, ["fiber_slack_mm"], fiber_compliance=True)
    out.append((f"slack {c.values[0]:.2f} mm", ModelSpec(c.design, LinearElastic()),
                float(c.values[0])))
    s = superelastic_scale(base)
    out.append((f"superelastic + rubber x{s:.1f}",
                ModelSpec(apply(base, {"ogden_scale": s}), Superelastic()), 0.0))
    print(f"  (fits: {time.process_time() - t0:.0f} s CPU)")
    return out


def section_cycle(base, step: float, figure: str | None) -> None:
    print(f"\n== free contraction (% of the nominal h_max = {base.h_max_mm:g} mm) on a pressure "
          f"cycle 0 -> {P_KPA:g} -> 0 kPa, step {step:g} kPa, for each explanation of the "
          "15.1 % / 184 N gap")
    ex = explanations(base)
    ps = np.arange(step, P_KPA + 1e-9, step)
    curves = []
    t0 = time.process_time()
    for label, spec, slack in ex:
        c = pressure_cycle(spec, ps)
        H = spec.design.h_max_mm
        eps_nom = 1.0 - H * (1.0 - c.eps_max) / base.h_max_mm  # the nominal h_max's contraction
        n = ps.size
        up = eps_nom[:n]
        down = np.concatenate([eps_nom[n:][::-1], up[-1:]])
        curves.append((label, up, down, c))
    cpu = time.process_time() - t0
    show = [p for p in (2.5, 5, 10, 15, 20, 25, 30, 40, 50) if np.any(np.isclose(ps, p))]
    idx = [int(np.argmin(abs(ps - p))) for p in show]
    print(f"  {'explanation':34} {'':4} " + " ".join(f"{p:>6g}" for p in show) + "  kPa")
    for label, up, down, c in curves:
        print(f"  {label:34} {'up':4} " + " ".join(f"{100 * up[i]:6.1f}" for i in idx))
        if not np.allclose(up, down, atol=1e-6):
            print(f"  {'':34} {'down':4} " + " ".join(f"{100 * down[i]:6.1f}" for i in idx))
    k10 = int(np.argmin(abs(ps - 10.0)))
    v10 = [100 * u[k10] for _, u, _, _ in curves]
    print(f"  at 10 kPa (up) the explanations span {min(v10):.1f}-{max(v10):.1f} %; the "
          f"superelastic fiber's down branch there: {100 * curves[-1][2][k10]:.1f} %")
    sup = curves[-1][3]
    jump = ps[int(np.argmax(sup.transformed[: ps.size] > 0.5))]
    print(f"  superelastic: the fibers transform on the way up at {jump:g} kPa (mean martensite "
          f"fraction > 0.5), revert on the way down below "
          f"{sup.p_kpa[ps.size:][int(np.argmax(sup.transformed[ps.size:] < 0.5))]:g} kPa")
    print(f"  ({len(curves)} cycles x {2 * ps.size - 1} free-contraction solves, {cpu:.1f} s CPU)")
    if figure:
        from hpam_core.drawing.figures import _mpl, _save

        Figure = _mpl()
        fig = Figure(figsize=(7.5, 5))
        ax = fig.subplots()
        for (label, up, down, _), col in zip(curves, ("C0", "C1", "C2", "C3", "C4")):
            ax.plot(ps, 100 * up, "-o", ms=3, color=col, label=label + (" (up)" if not
                                                                    np.allclose(up, down) else ""))
            if not np.allclose(up, down, atol=1e-6):
                ax.plot(ps, 100 * down, "--s", ms=3, color=col, label=label + " (down)")
        ax.plot([P_KPA], [100 * MEASURED_EPS], "k*", ms=12, label="measured (paper)")
        ax.axvline(10.0, color="0.7", lw=0.8)
        ax.set_xlabel("pressure (kPa)")
        ax.set_ylabel("free contraction (% of nominal h_max)")
        ax.set_title("Table 1 a60: which explanation? free contraction on a 0-50-0 kPa cycle")
        ax.legend(fontsize=7)
        print(f"  figure: {_save(fig, figure)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--section", choices=("laws", "cycle", "all"), default="all")
    ap.add_argument("--step", type=float, default=2.5, help="cycle pressure step, kPa")
    ap.add_argument("--figure", default=None, help="PNG of the cycle")
    a = ap.parse_args()
    _quiet()
    base = preset("table1-a60")
    if a.section in ("laws", "all"):
        section_laws(base)
    if a.section in ("cycle", "all"):
        section_cycle(base, a.step, a.figure)


if __name__ == "__main__":
    main()
