"""Inverse design (issue 14): three target specifications, solves counted, exact-gradient
refinement against Nelder-Mead.

Run: .venv/bin/python benchmarks/bench_inverse.py [--coarse 48] [--workers 2]

Specifications (50 kPa, the Table 1 rubber and fibers, N = 30):
  A  stroke >= 20 %, F >= 150 N at 5 %, r_max <= 30 mm, h_max <= 60 mm: the Table 1 alpha =
     120 deg muscle meets it;
  B  stroke >= 25 %, F >= 200 N at 5 %, same limits: no Table 1 muscle does (22.6 % at most);
  C  stroke >= 40 %, F >= 300 N at 10 %, r_max <= 20 mm, h_max <= 40 mm: nothing within the
     limits does (the report says so and gives the nearest).

For each: the Table 1 muscles' worst margins (direct solves), the search's verified result and
its solves (coarse map + refinements + verification). Then, from the winner's coarse start, the
worst-margin objective is maximised by SLSQP with exact gradients and by Nelder-Mead (no
gradients): solves until each is within 1e-3 (0.1 % of the targets) of SLSQP's final value
(Nelder-Mead stops on its own tolerances or at --max-solves).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hpam_core import preset
from hpam_core.infra.executors import open_executor
from hpam_core.infra.text import format_table
from hpam_core.inverse import (
    DesignProblem,
    ForceTarget,
    Limits,
    StrokeTarget,
    design_search,
    margins,
    nelder_mead,
    refine,
)
from hpam_core.inverse.report import summary
from hpam_core.inverse.search import solves_to_reach

TOL = 1e-3
SPECS = {
    "A": DesignProblem((StrokeTarget(50, 0.20),), (ForceTarget(50, 0.05, 150.0),),
                       Limits(r_max_mm=30, h_max_mm=60)),
    "B": DesignProblem((StrokeTarget(50, 0.25),), (ForceTarget(50, 0.05, 200.0),),
                       Limits(r_max_mm=30, h_max_mm=60)),
    "C": DesignProblem((StrokeTarget(50, 0.40),), (ForceTarget(50, 0.10, 300.0),),
                       Limits(r_max_mm=20, h_max_mm=40)),
}
TABLE1 = ("table1-a60", "table1-a90", "table1-a120")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coarse", type=int, default=48, help="coarse designs per fiber count")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--max-solves", type=int, default=3000, help="Nelder-Mead budget")
    args = ap.parse_args()
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    rows, cmp_rows, winners = [], [], []
    with open_executor("process", workers=args.workers) as ex:
        for name, pb in SPECS.items():
            t1 = []
            for n in TABLE1:
                mg = margins(pb, preset(n))
                t1.append(f"{100 * mg.worst:+.1f}" + (" met" if mg.score >= 0 else "")
                          + ("" if mg.margins[-1] >= 0 else f" r{mg.values[-1]:.0f}"))
            t0 = time.perf_counter()
            s = design_search(pb, coarse=args.coarse, executor=ex, cache_dir=False)
            dt = time.perf_counter() - t0
            b = s.best
            d = b.design
            rows.append([name, *t1, "met" if s.met else "NOT MET", 100 * b.worst,
                         s.coarse_designs, s.coarse_solves, s.solves, dt])
            winners.append(f"  {name}: r {d.r_mm:.2f} mm, h_max {d.h_max_mm:.2f} mm, alpha "
                           f"{d.alpha_deg:.1f} deg, t {d.t_mm:.2f} mm, {d.n_fibers} fibers of "
                           f"{d.fiber_diameter_mm:.3f} mm; achieved "
                           + ", ".join(f"{v:.4g}" for v in b.values))
            print(f"{name}: {summary(s)}", flush=True)
            # gradient vs gradient-free from the winner's coarse start
            start = b.start
            _, g, _ = refine(pb, start)
            target = g.best
            nm = nelder_mead(pb, start, max_solves=args.max_solves)
            ng = solves_to_reach(g.history, target, TOL)
            nn = solves_to_reach(nm.history, target, TOL)
            cmp_rows.append([name, 100 * target, ng, g.solves, g.sensitivities, 100 * nm.best,
                             nn if nn is not None else "never", nm.solves,
                             (nn / ng) if nn is not None and ng else float("nan")])
    print("\nworst target margin in %; Table 1 muscles by direct solve ('met': every target "
          "met within the limits; rNN: r_max NN mm, over the radius limit)")
    print(format_table(["spec", "a60 %", "a90 %", "a120 %", "search", "winner %", "coarse n",
                        "coarse solves", "total solves", "seconds"], rows))
    print("winners (values in the order of the targets, then r_max in mm):")
    print("\n".join(winners))
    print()
    print(f"refinement from the same coarse start: solves to reach SLSQP's final worst margin "
          f"within {TOL:g}")
    print(format_table(["spec", "SLSQP final %", "SLSQP reach", "SLSQP solves", "sensitivities",
                        "N-M best %", "N-M reach", "N-M solves", "reach ratio"], cmp_rows))
    print("reach: solves until within the tolerance of SLSQP's final; solves: all it spent "
          "(Nelder-Mead stops on xatol 1e-6 / fatol 1e-7 or the budget)")
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
