"""The paper's figures (issue 3): writes Figs. 10, 11, 12, 15, 16 as PNGs and prints the data
tables and the prototype comparison (simulated eps_max and initial force at 50 kPa against the
paper's measured 184 N and 15.1 %).

Run: .venv/bin/python benchmarks/bench_figures.py [--out DIR] (default $HPAM_FIGURES_DIR or
/tmp/hpam-figures)
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hpam_core.drawing.figures import FIGURES, make_figures


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default=os.environ.get("HPAM_FIGURES_DIR", "/tmp/hpam-figures"))
    ap.add_argument("--n", type=int, default=40, help="points per force curve")
    args = ap.parse_args()
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=os.cpu_count()) as ex:
        paths = make_figures(list(FIGURES), args.out, executor=ex, n=args.n)
    for p in paths.values():
        print(f"wrote {p}")
    print(f"all figures in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
