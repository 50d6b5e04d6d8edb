"""Cost of a solve against the joint count N (issue 13, "linear in N"), all in one run.

    python benchmarks/bench_scaling.py                  # all sections (~2 min)
    python benchmarks/bench_scaling.py --section n      # one section; --full adds the slow
                                                        # dense runs at N = 500 (eps = 0.1: ~90 s)

Sections
  n           time per solve vs N = 10 ... 500, Table 1 alpha = 60 at 50 kPa, maximum contraction
              and eps = 0.1: the default (banded KKT, nested start for N >= 62), the dense
              linear algebra with the same start, and the path before issue 13 (dense, generic
              start: ``options={"linalg": "dense"}`` with ``x0=initial_shape(...)``), with
              iterations, ms per iteration and the fitted exponent of time ~ N^k over N >= 61.
  iterations  Newton iterations vs N for the three Table 1 designs (both modes): they do not grow.
  table1      Table 1 alpha = 60, N = 30, maximum contraction: newton vs the SLSQP baseline
              (the paper's recipe) in the same run.
  richardson  the accurate mode (two solves, N = 31 and 61; 61 and 121), banded vs dense.

Times are wall-clock medians of repeats, with the best repeat beside them (the figure least
disturbed by other processes on a shared machine). Ratios are measured in the same run.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

from hpam_core import preset, solve
from hpam_core.solver.accurate import richardson
from hpam_core.solver.problem import guess_h_min, initial_shape

P_KPA = 50.0
NS = (10, 20, 30, 61, 121, 241, 500)


def timed(fn, repeat, cpu: list | None = None):
    """(median wall s, best wall s, last result); the median CPU time of the process is appended
    to ``cpu`` if given. On a shared machine the best repeat and the CPU time are the figures
    least disturbed by other processes; the median wall time is printed beside them."""
    ws, cs, out = [], [], None
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        ws.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    if cpu is not None:
        cpu.append(statistics.median(cs))
    return statistics.median(ws), min(ws), out


def exponent(ns, ts) -> float:
    """Least-squares slope of log t against log N."""
    x, y = np.log(np.asarray(ns, float)), np.log(np.asarray(ts, float))
    return float(np.polyfit(x, y, 1)[0])


def _old_solve(d, eps):
    """The solver before issue 13: dense KKT algebra from the generic start."""
    h = d.h_max_mm * (1 - eps) if eps else guess_h_min(d)
    return solve(d, P_KPA, eps=eps, x0=initial_shape(d, h), options={"linalg": "dense"})


def section_n(full: bool) -> None:
    for eps in (None, 0.1):
        mode = "max contraction" if eps is None else f"eps = {eps}"
        print(f"\n== time per solve vs N: Table 1 alpha = 60, {P_KPA:g} kPa, {mode}")
        print(f"{'N':>4} | {'banded ms':>9} {'best ms':>7} {'it':>3} {'ms/it':>6} | "
              f"{'dense ms':>9} {'it':>3} | {'generic ms':>10} {'it':>3} {'ms/it':>7} | "
              f"{'generic/banded':>14} {'|d eps|':>8}")
        rows = []
        cpu: list = []
        for N in NS:
            d = preset("table1-a60").with_(n_joints=N)
            rep = 31 if N <= 30 else (15 if N <= 241 else 7)
            solve(d, P_KPA, eps=eps)  # warm caches
            tb, cb, rb = timed(lambda d=d, e=eps: solve(d, P_KPA, eps=e), rep, cpu)
            td, _, rd = timed(lambda d=d, e=eps: solve(d, P_KPA, eps=e,
                                                       options={"linalg": "dense"}),
                              3 if N <= 121 else 1)
            if N >= 500 and not full:
                to, ro = math.nan, None
            else:
                to, _, ro = timed(lambda d=d, e=eps: _old_solve(d, e), 1 if N >= 121 else 3)
            assert rb.success and rd.success, (rb.message, rd.message)
            deps = abs(rb.eps - ro.eps) if ro is not None else abs(rb.eps - rd.eps)
            rows.append((N, tb, to, cb))
            old_it = f"{ro.nit:>3}" if ro is not None else "  -"
            old_per = f"{1e3 * to / ro.nit:>7.2f}" if ro is not None else f"{'-':>7}"
            print(f"{N:>4} | {1e3 * tb:>9.2f} {1e3 * cb:>7.2f} {rb.nit:>3} {1e3 * tb / rb.nit:>6.2f}"
                  f" | {1e3 * td:>9.2f} {rd.nit:>3} | {1e3 * to:>10.1f} {old_it} {old_per} | "
                  f"{to / tb:>13.1f}x {deps:>8.1e}")
        tail = [r for r in rows if r[0] >= 61]
        kb = exponent([r[0] for r in tail], [r[1] for r in tail])
        kc = exponent([r[0] for r in tail], [r[3] for r in tail])  # on the best repeats
        kcpu = exponent([r[0] for r in tail], [c for r, c in zip(rows, cpu) if r[0] >= 61])
        old = [(r[0], r[2]) for r in tail if math.isfinite(r[2])]
        ko = exponent([r[0] for r in old], [r[1] for r in old]) if len(old) >= 2 else math.nan
        kall = exponent([r[0] for r in rows], [r[1] for r in rows])
        print(f"fitted exponent, time ~ N^k over N = 61..500: banded k = {kb:.2f} (median wall), "
              f"{kc:.2f} (best wall), {kcpu:.2f} (median CPU) (target <= 1.2; median wall over N = 10..500: {kall:.2f}); generic start + dense "
              f"k = {ko:.2f} (over the N it ran)")
        if not full:
            print("(generic start at N = 500 skipped: --full runs it, minutes; issue 13 measured "
                  "8 s (max) and 88 s (eps = 0.1) on the solver before it)")
        n241 = next(r for r in rows if r[0] == 241)
        if eps is None:
            print(f"N = 241 maximum contraction: {1e3 * n241[1]:.1f} ms median, "
                  f"{1e3 * n241[3]:.1f} ms best (target <= 30 ms)")
    print("('banded': the default; 'dense': dense KKT algebra, same start; 'generic': dense KKT"
          " algebra from the generic start, i.e. the solver's path before issue 13. it = Newton"
          " iterations at N, the N = 31 start's not counted.)")


def section_iterations() -> None:
    print("\n== Newton iterations vs N (default solver), 50 kPa")
    Ns = (10, 30, 61, 121, 241, 500)
    print(f"{'design':>12} {'mode':>6} " + " ".join(f"{'N=' + str(n):>6}" for n in Ns))
    for name in ("table1-a60", "table1-a90", "table1-a120"):
        for eps in (None, 0.05):
            its = []
            for N in Ns:
                r = solve(preset(name).with_(n_joints=N), P_KPA, eps=eps)
                its.append(f"{r.nit:>6}" if r.success else f"{'F' + str(r.nit):>6}")
            print(f"{name:>12} {'max' if eps is None else eps:>6} " + " ".join(its))
    print("(N >= 62 start from the N = 31 solution, resampled: its iterations are not counted)")


def section_table1() -> None:
    print("\n== Table 1 alpha = 60, N = 30, maximum contraction at 50 kPa (same run)")
    d = preset("table1-a60")
    solve(d, P_KPA)
    tn, cn, rn = timed(lambda: solve(d, P_KPA), 301)
    td, cd, rd = timed(lambda: solve(d, P_KPA, options={"linalg": "dense"}), 101)
    ts, cs, rs = timed(lambda: solve(d, P_KPA, method="slsqp"), 3)
    tx, cx, rx = timed(lambda: solve(d, P_KPA, method="slsqp", options={"jac": "exact"}), 5)
    ref = solve(d, P_KPA, options={"tol": 1e-12})
    print(f"{'method':>22} {'median ms':>10} {'best ms':>8} {'|eps - ref|':>12} {'nfev':>6} "
          f"{'success':>8} {'vs newton (median, best)':>25}")
    for name, t, c, r in (("newton (banded)", tn, cn, rn), ("newton (dense)", td, cd, rd),
                          ("slsqp (paper: FD jac)", ts, cs, rs),
                          ("slsqp (exact jac)", tx, cx, rx)):
        print(f"{name:>22} {1e3 * t:>10.3f} {1e3 * c:>8.3f} {abs(r.eps - ref.eps):>12.1e} "
              f"{r.nfev:>6} {r.success!s:>8} {t / tn:>14.0f}x {c / cn:>8.0f}x")
    print("(targets: newton <= 2.5 ms; >= 200x faster than the slsqp baseline)")


def section_richardson() -> None:
    print("\n== accurate mode (Richardson over N), straight fiber h/r = 2 and Table 1 alpha = 60"
          " without bending, 1 kPa")
    from hpam_core import paper_design

    print(f"{'design':>18} {'N pair':>10} {'banded ms':>10} {'dense ms':>9} {'ratio':>6} "
          f"{'|d eps|':>9}")
    for label, d in (("h/r = 2, alpha 0", paper_design(2.0, 0.0, fiber_bending=False)),
                     ("a60, no bending", preset("table1-a60").with_(fiber_bending=False))):
        for pair in ((31, 61), (61, 121)):
            tb, _, rb = timed(lambda d=d, pair=pair: richardson(d, 1.0, n_joints=pair), 5)
            td, _, rd = timed(lambda d=d, pair=pair: richardson(d, 1.0, n_joints=pair,
                                                                options={"linalg": "dense"}), 3)
            print(f"{label:>18} {pair!s:>10} {1e3 * tb:>10.2f} {1e3 * td:>9.2f} "
                  f"{td / tb:>6.1f} {abs(rb.eps - rd.eps):>9.1e}")


SECTIONS = {"n": section_n, "iterations": section_iterations, "table1": section_table1,
            "richardson": section_richardson}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--section", choices=sorted(SECTIONS), action="append")
    ap.add_argument("--full", action="store_true", help="also the slow dense runs at N = 500")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for name in args.section or list(SECTIONS):
        if name == "n":
            section_n(args.full)
        else:
            SECTIONS[name]()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
