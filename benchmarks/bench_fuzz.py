"""Stress test beyond the robustness grid: sweeps of random designs, including extremes.

r in [1, 100] mm, h/r in [0.5, 10], alpha in [0, 175) deg, t in {0, 0.5, 1, 3} mm, N in
{3, ..., 45}, p in [1, 316] kPa, both stretch measures, the Table 1 fibers (bending on). A case
fails when a sweep raises ConvergenceError (a solve that did not converge is never returned as an
answer) or returns non-finite values or F < 0. Designs MuscleDesign refuses (a wall thicker than
the end radius: the thin-shell model ends there) are counted apart, not as failures. Prints the
failure count (target 0, exit status 1 otherwise), every failing case and every refused one.

    python benchmarks/bench_fuzz.py [--cases 150] [--seed 1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hpam_core import ConvergenceError, MuscleDesign, sweep


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=150)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    fails = []
    refused = []
    t0 = time.perf_counter()
    for _ in range(args.cases):
        N = int(rng.choice([3, 4, 6, 10, 20, 30, 45]))
        r = float(10 ** rng.uniform(0, 2))
        x = float(10 ** rng.uniform(np.log10(0.5), 1))
        a = float(rng.uniform(0, 175))
        t = float(rng.choice([0.0, 0.5, 1.0, 3.0]))
        p = float(10 ** rng.uniform(0, 2.5))
        st = str(rng.choice(["meridian", "paper"]))
        case = f"N={N:>2} r={r:6.2f} h/r={x:5.2f} alpha={a:6.1f} t={t:3.1f} p={p:6.1f} {st:>8}"
        try:
            d = MuscleDesign(r_mm=r, h_max_mm=x * r, alpha_deg=a, t_mm=t, n_joints=N, stretch=st)
        except ValueError as exc:  # outside the model (a wall thicker than the radius)
            refused.append(f"{case}: {str(exc)[:60]}")
            continue
        try:
            s = sweep(d, p, 8)
        except ConvergenceError as exc:
            fails.append(f"{case}: {str(exc)[:80]}")
            continue
        if not (np.all(np.isfinite(s.force_n)) and np.all(s.force_n >= 0)):
            fails.append(f"{case}: F < 0 or non-finite (min {np.min(s.force_n):.3g} N)")
    print(f"{len(fails)} failures of {args.cases - len(refused)} random designs "
          f"({len(refused)} more refused by MuscleDesign; {time.perf_counter() - t0:.1f} s)")
    for f in fails:
        print("  FAIL " + f)
    for f in refused:
        print("  refused " + f)
    return 1 if fails else 0


if __name__ == "__main__":
    raise SystemExit(main())
