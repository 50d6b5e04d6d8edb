"""Elastic fibers and a confining pipe (issue 11; hpam_core.solver.extended).

    python benchmarks/bench_extended.py                     # all sections
    python benchmarks/bench_extended.py --section rest

Sections
  rest      fiber compliance: the Table 1 design (alpha = 60) at 50 kPa, the force near and at
            eps = 0, inextensible against elastic fibers (60 NiTi fibers, 0.075 mm, 60 GPa),
            beside the paper's measured 184 N; the largest fiber stress against the strength.
  stiff     convergence to the inextensible model as E grows (fiber bending off, so E sets the
            axial compliance only), force at eps = 0.1 and eps_max; error ratio per decade.
  pipe      confinement: Table 1 design at 50 kPa in pipes of radius R: stroke (eps_max) and the
            wall's normal force (the anchoring load) at eps_max and at fixed eps.
  tables    confined force tables (ForceTable.build with options pipe_radius_mm; 6 pressures x
            8 or 24 contractions to 100 kPa): eps_max and the wall force from the table at 50 kPa
            (an off-node pressure) against direct solves, per pipe radius.
  elastic   elastic-fiber tables (ForceTable.build with options fiber_compliance) beside the
            inextensible table at the same resolutions: build CPU time (one thread), the force
            error against direct solves off the nodes and at eps = 0; then the force at eps = 0
            against the fiber modulus (the datasheets' 28-83 GPa and the paper's 60 GPa).
  worm      the worm (default gait, 4 s; 4 pads as Worm-v0 and 2 as Worm-v1) in pipes of
            26.5-33 mm with the free muscle's table against tables built in its pipe (pads press
            with the solution's wall force), with elastic fibers, and both (get_table, cached);
            the speed change each would make and the stability guard's dt_max.
  area      the p x area check: alpha = 0, t = 0, no bending, free height in a pipe: the wall
            force against p times the contact area of the exact straight-fiber solution (two free
            arcs of equator radius R plus a cylinder), and against the discrete contact extent,
            vs N.

What elastic and worm showed (load ~8 on 2 cores, one run each, 2026-12-19):
- elastic tables at the default 20 x 32: 5.5 s build CPU against 2.4 s inextensible (2.3 x;
  1.8-3.1 x at coarser grids), force error off the nodes 2.5e-5 (inextensible 5.7e-6); at
  eps = 0 the table gives its floor value, 325.0 N against the direct 325.9 N at 50 kPa (error
  1.2 %; 4.8 % at 10 x 16, 17 % at 6 x 8), where the inextensible table's floor is 4723 N.
- F(0) at 50 kPa against E: 232 / 277 / 326 / 372 N for 28 / 41 / 60 / 83 GPa (the paper
  measured 184 N); the fiber stress there, 1.6-2.1 GPa, exceeds the 1068 MPa strength at every
  modulus, so the warning fires at eps = 0 for the Table 1 fibers whatever E.
- worm (default gait, 4 s, 4 pads; 2 pads within 0.3 %): in the default 30 mm pipe the confined
  table cuts the speed 33 % (20.45 -> 13.63 mm/s; eps_max at 50 kPa 0.226 -> 0.108), elastic
  fibers 6 % (19.25), both 42 % (11.90); in a 26.5 mm pipe -78 / -7 / -85 %, in a 33 mm pipe
  -10.5 / -8.6 / -18 %. The defaults stay free and inextensible (Worm-v0/v1 unchanged);
  ``muscle_table`` offers the others, and making one the default is a new env version.
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

from scipy.integrate import quad

from hpam_core import preset, solve
from hpam_core.model.design import MuscleDesign
from hpam_core.solver.extended import FIBER_STRENGTH_MPA

P_KPA = 50.0
PAPER_FORCE_N = 184.0  # measured initial force, 50 kPa (paper, prototype of Table 1)
COMPLIANT = {"fiber_compliance": True}


def _solve(*a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the strength warning: the stress is in the table
        return solve(*a, **k)


def rest() -> None:
    d = preset("table1-a60")
    print(f"## fiber compliance: {d.n_fibers} fibers, d = {d.fiber_diameter_mm} mm, "
          f"E = {d.fiber_modulus_mpa:g} MPa, p = {P_KPA:g} kPa (paper measured "
          f"{PAPER_FORCE_N:g} N at eps = 0; strength {FIBER_STRENGTH_MPA:g} MPa)")
    print(f"{'eps':>7} {'F inext N':>10} {'F elastic N':>12} {'sigma inext MPa':>16} "
          f"{'sigma elastic MPa':>18} {'nit':>4} {'s':>6}")
    for eps in (0.1, 0.05, 0.02, 0.01, 0.005, 0.001, 0.0):
        r0 = _solve(d, P_KPA, eps=eps) if eps > 0 else None
        t = time.perf_counter()
        r1 = _solve(d, P_KPA, eps=eps, options=COMPLIANT)
        dt = time.perf_counter() - t
        assert r1.success, r1.message
        f0 = f"{r0.force_n:10.1f}" if r0 else f"{'inf':>10}"
        s0 = f"{r0.fiber_stress_mpa:16.0f}" if r0 else f"{'inf':>16}"
        print(f"{eps:7.3f} {f0} {r1.force_n:12.1f} {s0} {r1.fiber_stress_mpa:18.0f} "
              f"{r1.nit:4d} {dt:6.2f}")
    r = _solve(d, P_KPA, eps=0.0, options=COMPLIANT)
    print(f"force at eps = 0: {r.force_n:.1f} N elastic vs {PAPER_FORCE_N:g} N measured "
          f"(ratio {r.force_n / PAPER_FORCE_N:.2f}); largest fiber stress "
          f"{r.fiber_stress_mpa:.0f} MPa, strain {r.fiber_stress_mpa / d.fiber_modulus_mpa:.4f}")


def stiff() -> None:
    d = preset("table1-a60").with_(fiber_bending=False)
    ref = solve(d, P_KPA, eps=0.1)
    ref_max = solve(d, P_KPA)
    print("\n## stiff limit: Table 1 a60, fiber bending off, 50 kPa; E x k, inextensible "
          f"reference F(eps = 0.1) = {ref.force_n:.6f} N, eps_max = {ref_max.eps:.6f}")
    print(f"{'k':>8} {'F N':>12} {'rel err F':>10} {'ratio':>6} {'eps_max':>10} "
          f"{'rel err eps':>11}")
    prev = None
    for k in (1.0, 10.0, 100.0, 1e3, 1e4, 1e5):
        dk = d.with_(fiber_modulus_mpa=d.fiber_modulus_mpa * k)
        r = _solve(dk, P_KPA, eps=0.1, options=COMPLIANT)
        rm = _solve(dk, P_KPA, options=COMPLIANT)
        e = abs(r.force_n - ref.force_n) / ref.force_n
        em = abs(rm.eps - ref_max.eps) / ref_max.eps
        ratio = f"{prev / e:6.1f}" if prev else f"{'':>6}"
        print(f"{k:8.0e} {r.force_n:12.6f} {e:10.2e} {ratio} {rm.eps:10.6f} {em:11.2e}")
        prev = e


def pipe() -> None:
    d = preset("table1-a60")
    free = solve(d, P_KPA)
    print(f"\n## confinement: Table 1 a60 at {P_KPA:g} kPa, free eps_max = {free.eps:.4f}, "
          f"r_max = {free.r_max_mm:.3f} mm (lid radius {d.r_mm} mm)")
    print(f"{'R mm':>6} {'room %':>7} {'eps_max':>8} {'wall N @max':>12} {'contacts':>8} "
          f"{'F N @0.05':>10} {'wall N @0.05':>13} {'F N @0.1':>9} {'wall N @0.1':>12}")
    for R in (free.r_max_mm + 1.0, 30.0, 29.0, 28.0, 27.0, 26.5, 26.0, 25.5):
        rm = solve(d, P_KPA, options={"pipe_radius_mm": R})
        assert rm.success, rm.message
        cells = []
        for eps in (0.05, 0.1):
            if eps < rm.eps:
                r = solve(d, P_KPA, eps=eps, options={"pipe_radius_mm": R})
                assert r.success, r.message
                cells.append(f"{r.force_n:10.1f} {r.wall_force_n:13.1f}")
            else:
                cells.append(f"{'-':>10} {'-':>13}")
        print(f"{R:6.2f} {100 * (R / d.r_mm - 1):7.1f} {rm.eps:8.4f} {rm.wall_force_n:12.1f} "
              f"{len(rm.wall_joints):8d} {cells[0][:10]:>9} {cells[0][11:]:>13} "
              f"{cells[1][:10]:>9} {cells[1][11:]:>12}")


def exact_contact_length(d: MuscleDesign, R: float) -> float:
    """Straight-fiber limit, free height, in a pipe of radius R: free arcs tangent to the wall
    (dz/ds = r^2 / R^2, length R int_{r/R}^1 du / sqrt(1 - u^4) each) and a cylinder."""
    la = R * quad(lambda u: 1 / math.sqrt(1 - u**4), d.r_mm / R, 1)[0]
    return d.fiber_length_mm - 2 * la


def area(ns=(30, 60, 120, 240, 480)) -> None:
    R = 12.0
    print(f"\n## p x area: alpha = 0, t = 0, no bending, r = 10, h_max = 40 mm, pipe R = {R} mm, "
          f"{P_KPA:g} kPa, free height")
    print(f"{'N':>5} {'wall N':>10} {'p A exact':>10} {'rel err':>9} {'p A discrete':>12} "
          f"{'rel err':>9} {'contacts':>8} {'nit':>5} {'s':>7}")
    for n in ns:
        d = MuscleDesign(r_mm=10, h_max_mm=40, alpha_deg=0, t_mm=0, n_joints=n,
                         fiber_bending=False)
        t = time.perf_counter()
        r = solve(d, P_KPA, options={"pipe_radius_mm": R})
        dt = time.perf_counter() - t
        assert r.success, r.message
        pa = P_KPA / 1000 * 2 * math.pi * R * exact_contact_length(d, R)
        z = r.joints[list(r.wall_joints), 2]
        pd = P_KPA / 1000 * 2 * math.pi * R * (z.max() - z.min())
        print(f"{n:5d} {r.wall_force_n:10.4f} {pa:10.4f} {r.wall_force_n / pa - 1:9.2e} "
              f"{pd:12.4f} {r.wall_force_n / pd - 1:9.2e} {len(r.wall_joints):8d} {r.nit:5d} "
              f"{dt:7.2f}")


def tables() -> None:
    from concurrent.futures import ThreadPoolExecutor

    from hpam_core.table import ForceTable

    d = preset("table1-a60")
    free = solve(d, P_KPA)
    print(f"\n## confined tables: Table 1 a60, n_p = 6, n_eps = 8, p <= 100 kPa; lookups at "
          f"{P_KPA:g} kPa (off the nodes) against direct solves")
    print(f"{'R mm':>6} {'n_eps':>5} {'build s':>8} {'eps_max tab':>11} {'direct':>8} {'eps':>7} "
          f"{'wall N tab':>10} {'direct':>8} {'rel err':>8} {'F N tab':>8} {'direct':>8}")
    for R, n_eps in ((free.r_max_mm + 1.0, 8), (30.0, 8), (30.0, 24), (28.0, 8), (28.0, 24),
                     (26.5, 8), (26.5, 24)):
        t = time.perf_counter()
        with ThreadPoolExecutor(1) as ex:
            tb = ForceTable.build(d, n_p=6, n_eps=n_eps, p_kpa_max=100.0, executor=ex,
                                  options={"pipe_radius_mm": R})
        dt = time.perf_counter() - t
        rm = solve(d, P_KPA, options={"pipe_radius_mm": R})
        for frac in (0.5, 0.9, 1.0):
            eps = frac * rm.eps
            r = rm if frac == 1.0 else solve(d, P_KPA, eps=eps, options={"pipe_radius_mm": R})
            w = float(tb.wall_force_n(eps, P_KPA))
            err = f"{w / r.wall_force_n - 1:8.1e}" if r.wall_force_n > 0 else f"{'-':>8}"
            head = (f"{R:6.2f} {n_eps:5d} {dt:8.1f} {float(tb.eps_max(P_KPA)):11.4f} "
                    f"{rm.eps:8.4f}" if frac == 0.5 else f"{'':>6} {'':>5} {'':>8} {'':>11} {'':>8}")
            print(f"{head} {eps:7.4f} {w:10.2f} {r.wall_force_n:8.2f} {err} "
                  f"{float(tb.force_n(eps, P_KPA)):8.2f} {r.force_n:8.2f}")


def worm(radii=(0.0265, 0.030, 0.033)) -> None:
    from hpam_core.table import get_table
    from hpam_robot.analysis.locomotion import simulate, summarize
    from hpam_robot.control.gait import TravellingWave
    from hpam_robot.robots.worm import Worm, WormConfig, worm_curves

    d = preset("table1-a60")
    free = get_table(d)
    g = TravellingWave()
    print(f"\n## worm, default gait ({g.pressure_kpa:g} kPa), 4 s, WormConfig defaults but the pipe "
          f"(Worm-v0's model; n_pads 2 as Worm-v1 in the last column): the free muscle's table "
          f"against tables built in the pipe and/or with elastic fibers ({free.n_p} x "
          f"{free.n_eps} nodes, get_table: built once, then cached); dt_max: the stability "
          f"guard's largest timestep (default valve)")
    print(f"{'R mm':>6} {'table':>17} {'build s':>8} {'eps_max':>8} {'speed mm/s':>11} "
          f"{'vs free':>8} {'slip':>6} {'dt_max s':>9} {'v1 mm/s':>8} {'vs free':>8}")
    kinds = (("free", {}), ("confined", {"confined": True}), ("elastic", {"elastic": True}),
             ("confined+elastic", {"confined": True, "elastic": True}))
    for R in radii:
        base = {}
        for name, kind in kinds:
            opts = {}
            if kind.get("confined"):
                opts["pipe_radius_mm"] = R * 1000.0
            if kind.get("elastic"):
                opts["fiber_compliance"] = True
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the strength warning near eps = 0
                tab = get_table(d, options=opts)
            tb = time.perf_counter() - t0
            speeds = []
            for n_pads in (4, 2):
                cfg = WormConfig(pipe_radius_m=R, n_pads=n_pads)
                w = Worm(cfg, curves=worm_curves(tab, cfg))
                w.reset()
                s = summarize(simulate(w, g, 4.0, control_dt_s=0.005), g.period_s)
                speeds.append((s, w.stability.dt_max_s))
            (s4, dtm), (s2, _) = speeds
            base.setdefault("v0", s4.speed_mm_s)
            base.setdefault("v1", s2.speed_mm_s)
            print(f"{R * 1000:6.1f} {name:>17} {tb:8.1f} {float(tab.eps_max(g.pressure_kpa)):8.4f} "
                  f"{s4.speed_mm_s:11.2f} {s4.speed_mm_s / base['v0'] - 1:8.1%} {s4.slip:6.2f} "
                  f"{dtm:9.2e} {s2.speed_mm_s:8.2f} {s2.speed_mm_s / base['v1'] - 1:8.1%}",
                  flush=True)


def _table_errors(tb, d, points, options) -> tuple[float, float, int]:
    """Largest |F_table / F_solve - 1| over ``points`` ((p, fraction of eps_max(p)), off the
    nodes) against direct solves with ``options``, the same at eps = 0 for elastic fibers
    (np.nan for inextensible ones, whose F(0) is unbounded), and the number of direct solves."""
    worst, n = 0.0, 0
    for p, fr in points:
        em = _solve(d, p, options=options).eps
        r = _solve(d, p, eps=fr * em, options=options)
        n += 2
        assert r.success, r.message
        worst = max(worst, abs(float(tb.force_n(fr * em, p)) / r.force_n - 1.0))
    rest = math.nan
    if options.get("fiber_compliance"):
        rest = 0.0
        for p, _ in points[:4]:
            r = _solve(d, p, eps=0.0, options=options)
            n += 1
            rest = max(rest, abs(float(tb.force_n(0.0, p)) / r.force_n - 1.0))
    return worst, rest, n


def elastic(resolutions=((6, 8), (10, 16), (20, 32))) -> None:
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np

    from hpam_core.table import DEFAULT_N_EPS, DEFAULT_N_P, ForceTable

    d = preset("table1-a60")
    rng = np.random.default_rng(11)
    pts = list(zip(rng.uniform(2.0, 50.0, 12), rng.uniform(0.02, 0.9, 12), strict=True))
    print(f"\n## elastic tables: Table 1 a60 with elastic fibers (options fiber_compliance) "
          f"beside the inextensible table at the same resolution; build CPU time (one thread), "
          f"largest |F_table / F_solve - 1| at {len(pts)} off-node points (p in [2, 50] kPa, "
          f"eps in [0.02, 0.9] eps_max) and at eps = 0 (4 pressures) against direct solves; "
          f"the default resolution is {DEFAULT_N_P} x {DEFAULT_N_EPS}")
    print(f"{'n_p x n_eps':>11} {'fibers':>12} {'build CPU s':>11} {'x inext':>8} "
          f"{'F err':>9} {'F(0) err':>9} {'F(0, 50 kPa) N':>14}")
    for n_p, n_eps in resolutions:
        cpu = {}
        for name, opts in (("inextensible", {}), ("elastic", COMPLIANT)):
            t0 = time.process_time()
            with ThreadPoolExecutor(1) as ex, warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the strength warning near eps = 0
                tb = ForceTable.build(d, n_p=n_p, n_eps=n_eps, executor=ex,
                                      options=opts or None)
            cpu[name] = time.process_time() - t0
            err, rest, _ = _table_errors(tb, d, pts, opts)
            ratio = f"{cpu[name] / cpu['inextensible']:8.2f}"
            f0 = f"{float(tb.force_n(0.0, P_KPA)):14.1f}"
            r0 = f"{rest:9.2e}" if math.isfinite(rest) else f"{'-':>9}"
            print(f"{f'{n_p} x {n_eps}':>11} {name:>12} {cpu[name]:11.1f} {ratio} {err:9.2e} "
                  f"{r0} {f0}", flush=True)
    print("(an inextensible table's F at eps = 0 is its value at its floor eps_max / n_eps^2, "
          "where the model's own force is unbounded; an elastic table's is its floor value too, "
          "against a finite direct solve: the F(0) error column)")
    print(f"\n## force at eps = 0 against the fiber modulus: Table 1 a60, {P_KPA:g} kPa, "
          f"elastic fibers (direct solves; paper measured {PAPER_FORCE_N:g} N)")
    print(f"{'E GPa':>6} {'source':>32} {'F(0) N':>8} {'x paper':>8} {'stress MPa':>11} "
          f"{'x strength':>10}")
    for e_gpa, src in ((28.0, "martensite, low (JM datasheet)"),
                       (41.0, "martensite, high (JM datasheet)"),
                       (60.0, "the paper's Table 1 (default)"),
                       (83.0, "austenite (JM datasheet)")):
        r = _solve(d.with_(fiber_modulus_mpa=e_gpa * 1e3), P_KPA, eps=0.0, options=COMPLIANT)
        assert r.success, r.message
        print(f"{e_gpa:6.0f} {src:>32} {r.force_n:8.1f} {r.force_n / PAPER_FORCE_N:8.2f} "
              f"{r.fiber_stress_mpa:11.0f} {r.fiber_stress_mpa / FIBER_STRENGTH_MPA:10.2f}")


SECTIONS = {"rest": rest, "stiff": stiff, "pipe": pipe, "tables": tables, "area": area,
            "elastic": elastic, "worm": worm}

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--section", choices=list(SECTIONS), action="append")
    args = ap.parse_args()
    for name in args.section or list(SECTIONS):
        SECTIONS[name]()
