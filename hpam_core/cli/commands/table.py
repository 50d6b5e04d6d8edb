"""``hpam table build|info``: force lookup tables on disk."""

from __future__ import annotations

import argparse
import time

from ...infra.atomic import check_file_target
from ...infra.pool import default_workers, worker_pool
from ...table import (
    DEFAULT_N_EPS,
    DEFAULT_N_P,
    DEFAULT_P_KPA_MAX,
    DEFAULT_P_SCALE_KPA,
    ForceTable,
    table_filename,
)
from ...table.interpolation import check_resolution
from .. import add_command
from . import add_design_arguments, design_from_args, progress_bar


def add_parser(sub) -> None:
    p = add_command(sub, "table")
    tsub = p.add_subparsers(dest="table_command", required=True)

    b = tsub.add_parser("build", help="solve a design on the table grid and save the table")
    add_design_arguments(b)
    b.add_argument("--out", help="output .npz (default: the cache's file name for this design "
                   "and grid, in the current directory)")
    b.add_argument("--p-kpa-max", type=float, default=DEFAULT_P_KPA_MAX,
                   help="largest pressure in kPa")
    b.add_argument("--n-p", type=int, default=DEFAULT_N_P, help="number of pressures")
    b.add_argument("--n-eps", type=int, default=DEFAULT_N_EPS, help="number of contractions")
    b.add_argument("--p-scale-kpa", type=float, default=DEFAULT_P_SCALE_KPA,
                   help="pressure-axis scale: nodes uniform in log(1 + p / scale)")
    b.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: one per CPU, at most --n-p)")
    b.add_argument("--keep-joints", action="store_true", help="store fiber shapes (for drawing)")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.set_defaults(func=run_build)

    i = tsub.add_parser("info", help="print a table's design, grid and metadata")
    i.add_argument("file", help="table .npz")
    i.set_defaults(func=run_info)


def run_build(args: argparse.Namespace) -> int:
    d = design_from_args(args)
    res = {"p_kpa_max": args.p_kpa_max, "n_p": args.n_p, "n_eps": args.n_eps,
           "p_scale_kpa": args.p_scale_kpa}
    check_resolution(**res)  # before the progress bar, not after it
    out = check_file_target(args.out or table_filename(d, **res), suffix=".npz", what="--out",
                            make_parents=False)
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    workers = args.workers or default_workers(args.n_p)
    cb, close = progress_bar(args.n_p, not args.no_progress, desc="table build", unit="p",
                             noun="pressures")
    t0 = time.perf_counter()
    try:
        # workers ignore Ctrl-C and die with this process; on Ctrl-C they are stopped at once
        with worker_pool(workers) as executor:
            t = ForceTable.build(d, executor=executor, progress=cb,
                                 keep_joints=args.keep_joints, **res)
    finally:
        close()
    path = t.save(out)
    print(f"wrote {path} ({path.stat().st_size / 1024:.1f} KiB) in "
          f"{time.perf_counter() - t0:.2f} s")
    print(t.info())
    return 0


def run_info(args: argparse.Namespace) -> int:
    try:
        t = ForceTable.load(args.file)
    except FileNotFoundError:
        raise ValueError(f"no such file: {args.file}") from None
    print(f"{args.file}:")
    print(t.info())
    return 0
