"""Robustness: every combination of h/r, alpha, t and p converges over a whole contraction sweep.

Grid (issue 2): h/r in {0.5, 1, 2, 3, 5, 10}, alpha in {0, 15, ..., 165} deg, t in {0, 1} mm,
p in {1, 50, 200} kPa; r = 10 mm, Table 1 fibers (bending on), N = 30. Each case is a sweep from
near h_max to h_min; a case fails if any point does not converge, a value is not finite, or
F < 0 anywhere before eps_max. Prints the failure count (target 0) and the slowest cases.

    python benchmarks/bench_robustness.py [--points 16] [--quick]
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from hpam_core import ConvergenceError
from hpam_core.design import paper_design
from hpam_core.sweep import sweep

H_OVER_R = (0.5, 1, 2, 3, 5, 10)
ALPHAS = tuple(range(0, 180, 15))
THICK = (0.0, 1.0)
PRESSURES = (1.0, 50.0, 200.0)


def run_case(x, a, t, p, points):
    d = paper_design(x, float(a), t_mm=t)
    t0 = time.perf_counter()
    try:
        s = sweep(d, p, points)
    except ConvergenceError as exc:
        return dict(ok=False, why=str(exc)[:120], sec=time.perf_counter() - t0)
    vals = np.concatenate([s.force_n, s.r_max_mm, s.volume_mm3])
    if not np.all(np.isfinite(vals)):
        return dict(ok=False, why="non-finite value", sec=s.seconds)
    if np.any(s.force_n < 0):
        return dict(ok=False, why=f"F < 0 (min {s.force_n.min():.3g} N)", sec=s.seconds)
    return dict(ok=True, sec=s.seconds, its=s.total_iterations, eps_max=s.eps_max)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=16, help="heights per sweep")
    ap.add_argument("--quick", action="store_true", help="p = 50 kPa only")
    args = ap.parse_args(argv)
    ps = (50.0,) if args.quick else PRESSURES
    cases = list(itertools.product(H_OVER_R, ALPHAS, THICK, ps))
    rows = []
    t0 = time.perf_counter()
    for i, c in enumerate(cases):
        r = run_case(*c, args.points)
        rows.append((c, r))
        if not r["ok"]:
            print(f"FAIL h/r={c[0]} alpha={c[1]} t={c[2]} p={c[3]}: {r['why']}", flush=True)
    wall = time.perf_counter() - t0
    fails = [c for c, r in rows if not r["ok"]]
    print(f"\n{len(cases)} cases x {args.points} heights, {wall:.1f} s total")
    print(f"failures: {len(fails)} / {len(cases)}")
    slow = sorted(rows, key=lambda cr: -cr[1]["sec"])[:5]
    print(f"{'h/r':>6} {'alpha':>6} {'t_mm':>5} {'p_kpa':>6} {'sweep_ms':>9} {'iters':>6}")
    for c, r in slow:
        print(f"{c[0]:>6} {c[1]:>6} {c[2]:>5} {c[3]:>6} {1e3 * r['sec']:>9.1f} {r.get('its', -1):>6}")
    return 1 if fails else 0


if __name__ == "__main__":
    raise SystemExit(main())
