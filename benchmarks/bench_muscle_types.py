"""Muscle types side by side (issue 15): the McKibben with end effects against Chou-Hannaford,
the paper's short McKibben, and the h-PAM / straight-fiber / McKibben comparison.

    python benchmarks/bench_muscle_types.py                    # all sections
    python benchmarks/bench_muscle_types.py --section paper
    python benchmarks/bench_muscle_types.py --section compare --figure muscle_types.png

Sections
  ch       McKibben with end effects (t = 0) against the Chou-Hannaford cylinder: force at
           eps = 0.05 and 0.1, 50 kPa, r = 25 mm, 25 deg, against length h / D (0.5 to 16),
           its error times h / D (O(D/h)) and a fit of the limit; the force against
           Chou-Hannaford at the mid-section's own radius; meridian-mesh convergence.
  paper    the paper's McKibben (Section IV-B: 50 x 50 mm, braid 25 deg from the axis,
           natural rubber 1 mm, 5.5 mm MDF lids): free contraction at 50 kPa with the braid
           over the whole 50 mm and with 2 x 5.5 mm of it taken by the lids, beside the
           measured 6.0 %; sensitivity to the inputs the paper does not give.
  compare  at 50 kPa, equal size (r = 25, h = 50 mm): the h-PAM of Table 1 (alpha = 60, shipped
           table), the straight-fiber muscle, Chou-Hannaford, the McKibben with end effects:
           free contraction, force at eps = 0.01, radial expansion at eps_max, volumes, free air
           per stroke; beside the paper's measured 15.1 % and 6.0 %.
  robots   each type in the worm (speed in the default pipe) and the arm (bend per segment).
  calibrate the paper's data set (one point, one parameter at a time) and a synthetic lab curve
           with held-out points: fitted values, 95 % intervals, residuals before and after.
"""

from __future__ import annotations

import argparse
import functools
import time

import numpy as np

from hpam_core import preset
from hpam_core.model.design import OgdenMaterial
from hpam_core.muscles import ChouHannafordMuscle, StraightFiberMuscle
from hpam_core.muscles.mckibben import (
    NATURAL_RUBBER,
    McKibbenDesign,
    force_curve,
    free_contraction,
)
from hpam_core.table import get_table

P_KPA = 50.0
P_ATM_KPA = 101.325


def section_ch() -> None:
    print("== McKibben with end effects (t = 0) vs Chou-Hannaford, 50 kPa, r = 25 mm, 25 deg")
    print("err CH: against Chou-Hannaford at the same overall contraction (the long limit, "
          "O(D/h));\nerr mid: against Chou-Hannaford at the mid-section's own radius, "
          "p pi (2 R*^2 - 3 r_mid^2)")
    print(f"{'h/D':>5} {'M':>4} {'eps':>5} {'F model N':>10} {'F CH N':>9} {'err CH':>8} "
          f"{'x h/D':>6} {'err mid':>9} {'r_mid/R_CH':>10} {'r_min/r0':>8} {'CPU s':>5}")
    errs: dict[float, list] = {0.05: [], 0.1: []}
    for hd in (0.5, 1.0, 2.0, 4.0, 8.0, 12.0, 16.0):
        h = 50.0 * hd
        M = int(0.4 * h) + 21
        d = McKibbenDesign(h_mm=h, t_mm=0.0, n_nodes=M)
        ch = ChouHannafordMuscle(25.0, h, 25.0)
        t0 = time.process_time()
        try:
            sts = force_curve(d, P_KPA, [0.02, 0.05, 0.1])
        except RuntimeError as e:
            print(f"{hd:5.1f} {M:4d}   -- not converged: {str(e)[:90]}")
            continue
        dt = time.process_time() - t0
        for st in sts[1:]:
            e = round(1.0 - st.h_mm / h, 6)
            Fc, _, Rc = (float(v) for v in ch.lookup(e, P_KPA))
            r_mid = st.r_mm[M // 2]
            f_mid = P_KPA * 1e-3 * np.pi * (2.0 * d.braid_radius_mm ** 2 - 3.0 * r_mid ** 2)
            err = st.force_n / Fc - 1
            errs[e].append((hd, err))
            print(f"{hd:5.1f} {M:4d} {e:5.2f} {st.force_n:10.2f} {Fc:9.2f} {err:8.4f} "
                  f"{err * hd:6.3f} {st.force_n / f_mid - 1:9.2e} {r_mid / Rc:10.3f} "
                  f"{st.r_mm.min() / 25.0:8.3f} {dt:5.1f}")
    print("err CH fitted as c0 + c1 (D/h) + c2 (D/h)^2 on h/D = 4..16 (c0: the limit, 0 if the "
          "model converges to Chou-Hannaford):")
    for e, rows in errs.items():
        x = np.array([1.0 / hd for hd, _ in rows if hd >= 4.0])
        y = np.array([er for hd, er in rows if hd >= 4.0])
        if len(x) >= 3:
            c2, c1, c0 = np.polyfit(x, y, 2)
            print(f"  eps = {e:.2f}: c0 = {c0:+.4f}, c1 = {c1:+.3f}, c2 = {c2:+.3f}")
    print("mesh at h = 50 mm, t = 0, eps = 0.05 (M meridian nodes):")
    ref = None
    for M in (81, 11, 21, 41):
        st = force_curve(McKibbenDesign(t_mm=0.0, n_nodes=M), P_KPA, [0.02, 0.05])[-1]
        if ref is None:
            ref = st.force_n
            print(f"  M = {M:3d}: F = {st.force_n:.4f} N (reference)")
        else:
            print(f"  M = {M:3d}: F = {st.force_n:.4f} N, rel. diff {st.force_n / ref - 1:+.2e}")
    f = [force_curve(McKibbenDesign(h_mm=400.0, t_mm=0.0, n_nodes=M), P_KPA, [0.02, 0.05])[-1]
         .force_n for M in (181, 361)]
    print(f"  h/D = 8, eps = 0.05: M = 181 F = {f[0]:.4f} N, M = 361 F = {f[1]:.4f} N, "
          f"rel. diff {f[0] / f[1] - 1:+.2e}")


def _free_overall(d: McKibbenDesign) -> tuple[float, float]:
    e = free_contraction(d, P_KPA)
    return e, e * d.h_mm / d.overall_mm


def section_paper() -> None:
    print("== the paper's McKibben: free contraction at 50 kPa (measured 6.0 %, 3.0 mm of 50)")
    ch = ChouHannafordMuscle(25.0, 50.0, 25.0)
    print(f"Chou-Hannaford (no ends, no rubber): {100 * ch.eps_max_value:.1f} %")
    print(f"{'case':44} {'braid eps %':>11} {'overall %':>9} {'mm':>6}")
    base = McKibbenDesign()
    cases = [
        ("braid over 50 mm, lids outside (nominal)", base),
        ("braid 39 mm + 2 x 5.5 mm lids (overall 50)", McKibbenDesign(h_mm=39.0, lid_mm=5.5)),
        ("t = 0 (no rubber), 50 mm", McKibbenDesign(t_mm=0.0)),
        ("rubber modulus x 0.5", McKibbenDesign(ogden=_scaled(0.5))),
        ("rubber modulus x 2", McKibbenDesign(ogden=_scaled(2.0))),
        ("t = 1.5 mm", McKibbenDesign(t_mm=1.5)),
        ("theta0 = 20 deg", McKibbenDesign(theta0_deg=20.0)),
        ("theta0 = 30 deg", McKibbenDesign(theta0_deg=30.0)),
        ("r = 24.5 mm (braid on the tube's mid-wall)", McKibbenDesign(r_mm=24.5)),
        ("mesh M = 81", McKibbenDesign(n_nodes=81)),
    ]
    for name, d in cases:
        e, eo = _free_overall(d)
        print(f"{name:44} {100 * e:11.2f} {100 * eo:9.2f} {eo * d.overall_mm:6.2f}")
    print("measured (paper): overall 6.0 % (3.0 mm)")


def _scaled(k: float) -> OgdenMaterial:
    return OgdenMaterial(mu_mpa=tuple(k * m for m in NATURAL_RUBBER.mu_mpa),
                         alpha=NATURAL_RUBBER.alpha)


@functools.cache
def _types() -> dict:
    from hpam_core.muscles import mckibben_muscle

    return {
        "h-PAM Table 1 (a60)": get_table(preset("table1-a60")),
        "straight fiber (a0, t0)": StraightFiberMuscle(25.0, 50.0),
        "Chou-Hannaford 25 deg": ChouHannafordMuscle(25.0, 50.0, 25.0),
        "McKibben + ends, 25 deg": mckibben_muscle(McKibbenDesign(n_nodes=31), n_p=10, n_s=17),
    }


MEASURED = {"h-PAM Table 1 (a60)": 0.151, "McKibben + ends, 25 deg": 0.060}


def section_compare() -> None:
    print("== side by side at 50 kPa, r = 25 mm, h = 50 mm")
    types = _types()
    measured = {"h-PAM Table 1 (a60)": "15.1", "McKibben + ends, 25 deg": "6.0"}
    print(f"{'type':26} {'eps_max %':>9} {'meas %':>6} {'F(0.01) N':>9} {'r_max/r':>7} "
          f"{'V0 cm3':>7} {'Vmax cm3':>8} {'air/stroke L':>12}")
    for name, m in types.items():
        em = float(m.eps_max(P_KPA))
        F = float(m.lookup(0.01, P_KPA)[0])
        R = float(m.lookup(em * 0.999, P_KPA)[2])
        V0 = float(m.volume_mm3(0.0, P_KPA))  # the relaxed shape (fibers taut at eps = 0)
        Vm = float(m.volume_mm3(em * 0.999, P_KPA))
        air = ((P_KPA + P_ATM_KPA) * Vm - P_ATM_KPA * V0) / P_ATM_KPA * 1e-6  # free air, L
        print(f"{name:26} {100 * em:9.2f} {measured.get(name, '-'):>6} {F:9.1f} "
              f"{R / 25.0:7.3f} {V0 * 1e-3:7.1f} {Vm * 1e-3:8.1f} {air:12.3f}")
    print("air/stroke: free air (at 101.325 kPa) to fill from the relaxed shape at 0 kPa to "
          "eps_max at 50 kPa")
    print("free contraction (%) against pressure:")
    ps = (10.0, 25.0, 50.0, 75.0, 100.0)
    print(f"  {'type':26}" + "".join(f"{p:>8g}" for p in ps) + "  kPa")
    for name, m in types.items():
        print(f"  {name:26}" + "".join(f"{100 * float(m.eps_max(p)):8.2f}" if p <= m.p_kpa_max
                                       else f"{'-':>8}" for p in ps))


def section_calibrate() -> None:
    from hpam_core.calibration.fit import PAPER_HPAM, Measurement, apply, calibrate, predict

    base = preset("table1-a60")
    print("== calibration, the paper's data set (15.1 % free contraction at 50 kPa, sigma 0.5 %)")
    print("one point: one parameter (inextensible fibers).")
    print(f"{'parameter':14} {'start':>8} {'fitted':>9} {'95 % CI':>21} {'r before':>9} "
          f"{'r after':>9}  message")
    for name in ("ogden_scale", "t_mm", "alpha_deg"):
        t0 = time.process_time()
        try:
            c = calibrate(base, PAPER_HPAM, [name])
        except (RuntimeError, ValueError) as e:
            print(f"{name:14} failed: {str(e)[:80]}")
            continue
        start = 1.0 if name == "ogden_scale" else getattr(base, name)
        lo, hi = c.ci95[0]
        print(f"{name:14} {start:8.3f} {c.values[0]:9.4f} [{lo:9.4f}, {hi:9.4f}] "
              f"{c.residuals_before[0]:9.3f} {c.residuals_after[0]:9.1e}  {c.message[:24]}"
              f" ({time.process_time() - t0:.1f} s CPU)")
        if name == "ogden_scale":
            print(f"{'':14} small-strain shear modulus {1e3 * base.ogden.mu0_mpa:.2f} kPa (Table 1)"
                  f" -> {1e3 * c.design.ogden.mu0_mpa:.0f} kPa fitted (natural rubber, Ogden "
                  f"1972: {1e3 * NATURAL_RUBBER.mu0_mpa:.0f} kPa)")
    section_calibrate_both(base)
    print("McKibben (no exact sensitivities for its SLSQP model: a 1-D root on the rubber scale)")
    from scipy.optimize import brentq

    for name, h, lid in (("lids outside", 50.0, 0.0), ("2 x 5.5 mm lids", 39.0, 5.5)):
        def miss(log_k, h=h, lid=lid):
            d = McKibbenDesign(h_mm=h, lid_mm=lid, ogden=_scaled(float(np.exp(log_k))))
            try:
                return _free_overall(d)[1] - 0.060
            except RuntimeError:  # no contraction above eps = 0.002: far too stiff
                return -0.060

        t0 = time.process_time()
        k = float(np.exp(brentq(miss, 0.0, np.log(30.0), xtol=1e-4)))
        print(f"  {name:16} rubber modulus x {k:7.2f} gives the measured 6.0 % overall "
              f"({time.process_time() - t0:.0f} s CPU)")
    print()
    print("== calibration on a synthetic lab curve (the model at ogden_scale 1.6, alpha 56 deg,")
    print("   force +-1 N and eps +-0.2 % noise, seed 0; 2 held-out points)")
    true = apply(base, {"ogden_scale": 1.6, "alpha_deg": 56.0})
    rng = np.random.default_rng(0)
    pts = [(20.0, 0.0, None, False), (50.0, 0.0, None, False), (30.0, 0.05, 1.0, False),
           (50.0, 0.08, 1.0, False), (50.0, 0.12, 1.0, False), (40.0, 0.1, 1.0, True),
           (35.0, 0.0, None, True)]
    data = []
    for p, e, f, hold in pts:
        m = Measurement(p_kpa=p, eps=e, force_n=f, sigma=0.002 if f is None else 1.0)
        v = predict(true, m)[0] + rng.normal() * m.sigma
        data.append(Measurement(p_kpa=p, eps=v if f is None else e,
                                force_n=None if f is None else v, sigma=m.sigma, holdout=hold))
    c = calibrate(base, data, ["ogden_scale", "alpha_deg"])
    for n, v, s_, (lo, hi), tv in zip(c.names, c.values, c.std, c.ci95, (1.6, 56.0)):
        print(f"  {n:12} fitted {v:9.4f} +- {s_:.4f} (95 % [{lo:.4f}, {hi:.4f}]), true {tv}")
    rms = lambda r: float(np.sqrt(np.mean(r ** 2)))
    print(f"  weighted rms residual, fit points: before {rms(c.residuals_before):.2f}, after "
          f"{rms(c.residuals_after):.2f}; held out: before {rms(c.holdout_before):.2f}, after "
          f"{rms(c.holdout_after):.2f}")


def section_calibrate_both(base) -> None:
    """The paper's two h-PAM points (15.1 % free, 184 N at eps = 0, 50 kPa) with elastic fibers:
    what they identify (the Jacobian's columns) and the two-parameter fits."""
    from hpam_core.calibration.fit import PAPER_HPAM_BOTH, calibrate, predict

    print("\n== the paper's two h-PAM points, elastic fibers (fiber_compliance): 15.1 % +- 0.5 % "
          "free and\n   184 N +- 9.2 N at eps = 0 (sigmas assumed), 50 kPa, Table 1 a60")
    names = ("fiber_slack_mm", "fiber_modulus_mpa", "ogden_scale", "alpha_deg")
    scale = {"fiber_slack_mm": 1.0, "fiber_modulus_mpa": base.fiber_modulus_mpa,
             "ogden_scale": 1.0, "alpha_deg": base.alpha_deg}
    print("model at the stated parameters and its weighted Jacobian (d r / d theta times the "
          "scale: slack per mm, the others per 100 % of their value):")
    print(f"  {'point':18} {'model':>9} {'measured':>9} {'r':>7} "
          + " ".join(f"{n:>17}" for n in names))
    rows = []
    for m in PAPER_HPAM_BOTH:
        v, g = predict(base, m, names, fiber_compliance=True)
        meas = m.eps if m.kind == "free" else m.force_n
        row = np.array([g[i] * scale[n] for i, n in enumerate(names)]) / m.sigma
        rows.append(row)
        label = "free eps" if m.kind == "free" else f"F(eps = {m.eps:g}) N"
        print(f"  {label:18} {v:9.4f} {meas:9.4f} {(v - meas) / m.sigma:7.2f} "
              + " ".join(f"{x:17.3f}" for x in row))
    Jall = np.array(rows)
    print("  pairs (2 points, 2 parameters): condition number of the weighted 2 x 2 Jacobian at "
          "the stated parameters")
    for i in range(len(names)):
        for k in range(i + 1, len(names)):
            print(f"    {names[i]:18} + {names[k]:18} cond {np.linalg.cond(Jall[:, [i, k]]):9.1f}")
    print(f"  {'fitted':36} {'values (95 % CI)':58} {'r before':>15} {'r after':>17} "
          f"{'cond':>6}")
    fits = [("fiber_slack_mm",), ("fiber_slack_mm", "fiber_modulus_mpa"),
            ("ogden_scale", "fiber_modulus_mpa"), ("fiber_slack_mm", "ogden_scale")]
    for fn in fits:
        t0 = time.process_time()
        try:
            c = calibrate(base, PAPER_HPAM_BOTH, fn, fiber_compliance=True)
        except (RuntimeError, ValueError) as e:
            print(f"  {' + '.join(fn):36} failed: {str(e)[:90]}")
            continue
        vals = ", ".join(f"{v:.4g} [{lo:.4g}, {hi:.4g}]" for v, (lo, hi) in zip(c.values, c.ci95))
        J = np.array([predict(c.design.with_(h_max_mm=base.h_max_mm) if "fiber_slack_mm" in fn
                              else c.design, m, fn, fiber_compliance=True,
                              fiber_slack_mm=c.metadata["fiber_slack_mm"])[1] / m.sigma
                      for m in PAPER_HPAM_BOTH])
        # columns per mm of slack, per 100 % of the others (ogden_scale: already per unit factor)
        J = J * np.array([v if n in ("fiber_modulus_mpa", "alpha_deg") else 1.0
                          for n, v in zip(fn, c.values)])
        cond = np.linalg.cond(J) if len(fn) == 2 else float("nan")
        rb = ", ".join(f"{x:6.2f}" for x in c.residuals_before)
        ra = ", ".join(f"{x:7.1e}" for x in c.residuals_after)
        print(f"  {' + '.join(fn):36} {vals:58} {rb:>15} {ra:>17} {cond:6.1f}"
              f"  ({time.process_time() - t0:.0f} s CPU)")


def figure(path) -> None:
    """Contraction vs pressure, force, radial expansion and volume vs contraction at 50 kPa."""
    from hpam_core.drawing.figures import _mpl, _save

    Figure = _mpl()
    fig = Figure(figsize=(12, 8))
    ax = fig.subplots(2, 2).ravel()
    for name, m in _types().items():
        p = np.linspace(2.0, min(100.0, m.p_kpa_max), 50)
        ax[0].plot(p, 100 * np.asarray(m.eps_max(p)), label=name)
        em = float(m.eps_max(P_KPA))
        e = np.linspace(0.01, em * 0.999, 80)
        F, _, R = m.lookup(e, P_KPA)
        ax[1].plot(100 * e, F, label=name)
        ax[2].plot(100 * e, R / 25.0, label=name)
        ax[3].plot(100 * e, np.asarray(m.volume_mm3(e, P_KPA)) * 1e-3, label=name)
        if name in MEASURED:
            ax[0].plot([P_KPA], [100 * MEASURED[name]], "k*", ms=12)
    ax[0].plot([], [], "k*", label="measured (paper)")
    for a, (xl, yl) in zip(ax, [("p (kPa)", "free contraction (%)"),
                                ("contraction (%)", "force at 50 kPa (N)"),
                                ("contraction (%)", "r_max / r at 50 kPa"),
                                ("contraction (%)", "volume at 50 kPa (cm^3)")]):
        a.set_xlabel(xl)
        a.set_ylabel(yl)
        a.grid(alpha=0.3)
    ax[1].set_ylim(0, 1000)
    ax[0].legend(fontsize=8)
    print(f"figure: {_save(fig, path)}")


def _robot(cls, cfg, muscle, **kw):
    """The robot at the largest timestep the stability guard accepts for this muscle."""
    for dt in (1e-4, 5e-5, 2e-5, 1e-5, 5e-6):
        try:
            return cls(cfg(design=muscle, timestep_s=dt, **kw)), dt
        except ValueError as e:
            if "timestep" not in str(e):
                raise
    raise RuntimeError("no accepted timestep down to 5e-6 s")


def section_robots() -> None:
    from hpam_robot.analysis.locomotion import simulate, summarize
    from hpam_robot.control.gait import TravellingWave
    from hpam_robot.robots.arm import Arm, ArmConfig
    from hpam_robot.robots.worm import Worm, WormConfig

    print("== the muscle types in the robots (worm: default WormConfig and pipe, default gait "
          "T = 1 s at 50 kPa, 3 s; arm: default ArmConfig, muscle 0 of every segment at 50 kPa, "
          "1 s)")
    types = _types()
    print(f"{'type':26} {'dt s':>7} {'speed mm/s':>10} {'mm/cycle':>8} {'slip':>6} "
          f"{'arm dt':>7} {'bend/seg deg':>12} {'CPU s':>6}")
    for name, m in types.items():
        t0 = time.process_time()
        w, dt = _robot(Worm, WormConfig, m)
        g = TravellingWave()
        tr = simulate(w, g, 3.0, control_dt_s=0.01)
        sm = summarize(tr, g.period_s)
        a, dta = _robot(Arm, ArmConfig, m)
        a.reset()
        p = np.zeros(a.n_muscles)
        p[::3] = P_KPA
        a.set_pressures(p)
        a.step(round(1.0 / dta))
        bend = float(np.degrees(np.mean(a.bend_angles_rad())))
        print(f"{name:26} {dt:7.0e} {sm.speed_mm_s:10.2f} {sm.advance_per_cycle_mm:8.2f} "
              f"{sm.slip:6.1%} {dta:7.0e} {bend:12.2f} {time.process_time() - t0:6.1f}")


SECTIONS = {"robots": section_robots, "ch": section_ch, "paper": section_paper, "compare": section_compare,
            "calibrate": section_calibrate}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--section", choices=sorted(SECTIONS))
    ap.add_argument("--figure", metavar="PNG", help="also draw the comparison figure here")
    a = ap.parse_args()
    if a.figure:
        figure(a.figure)
    for name, fn in SECTIONS.items():
        if a.section in (None, name):
            fn()
            print()


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
