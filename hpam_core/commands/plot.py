"""``hpam plot fig10|fig11|fig12|fig15|fig16|all --out DIR``: the paper's simulated figures."""

from __future__ import annotations

import argparse
import time

from ..figures import FIGURES


def add_parser(sub) -> None:
    p = sub.add_parser("plot", help="recompute the paper's figures as PNGs (needs matplotlib)")
    p.add_argument("figures", nargs="+", choices=list(FIGURES) + ["all"],
                   help="which figures ('all' for every one)")
    p.add_argument("--out", default="figures", help="output directory (default: ./figures)")
    p.add_argument("--n", type=int, default=40, help="points per force curve")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes for the sweeps (default: CPUs; 1 = in process)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..figures import make_figures

    names = list(FIGURES) if "all" in args.figures else list(dict.fromkeys(args.figures))
    if args.n < 4:
        raise ValueError(f"--n must be >= 4, got {args.n}")
    t0 = time.perf_counter()
    executor = None
    if args.workers is None or args.workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        executor = ProcessPoolExecutor(max_workers=args.workers)
    try:
        paths = make_figures(names, args.out, executor=executor, n=args.n)
    except ImportError as exc:
        raise ValueError(str(exc)) from None
    finally:
        if executor is not None:
            executor.shutdown()
    for name, path in paths.items():
        print(f"wrote {path}")
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0
