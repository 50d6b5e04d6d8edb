"""``hpam map build|info|plot``: design-space maps (Parquet) and their pictures.

Axes take ``a,b,c`` (values) or ``lo:hi:n`` (a grid of n values); with ``--sample N`` they take
``lo:hi`` (a range) and N designs are drawn from a Latin hypercube.
"""

from __future__ import annotations

import argparse
import time

from ...infra.atomic import check_dir_target, check_file_target
from ...infra.executors import ENGINES
from ...model.design import PRESETS, preset
from .. import RawDescriptionHelpFormatter, add_command
from . import progress_bar

AXES = ("h_over_r", "alpha_deg", "t_mm", "r_mm", "n_fibers", "fiber_diameter_mm", "n_joints",
        "fiber_modulus_mpa")


def _floats(text: str) -> list[float]:
    from ...maps import parse_axis

    return parse_axis(text)


def add_parser(sub) -> None:
    p = add_command(sub, "map")
    msub = p.add_subparsers(dest="map_command", required=True)

    b = msub.add_parser("build", help="evaluate a grid or sample of designs and save the map",
                        description=__doc__, formatter_class=RawDescriptionHelpFormatter)
    b.add_argument("--out", required=True, help="output .parquet")
    b.add_argument("--preset", default="table1-a60",
                   help=f"base design for the fields not on an axis, one of {sorted(PRESETS)}")
    b.add_argument("--no-bending", action="store_true", help="switch fiber bending off")
    b.add_argument("--stretch", choices=["meridian", "paper"], help="meridional stretch measure (default: the preset's)")
    for a in AXES:
        b.add_argument("--" + a.replace("_", "-"), dest=a, metavar="VALUES",
                       help=f"axis {a}: a,b,c or lo:hi:n (lo:hi or one value with --sample; "
                       "default: the preset's value, not an axis)")
    b.add_argument("--sample", type=int, default=None, metavar="N",
                   help="N designs from a Latin hypercube over the axis ranges (lo:hi; default: a "
                   "grid)")
    b.add_argument("--seed", type=int, default=0, help="seed of --sample")
    b.add_argument("--p-kpa", default="20,50", help="pressures (kPa), e.g. 20,50")
    b.add_argument("--eps", default="0.02,0.05,0.1,0.15",
                   help="contractions at which F is computed, e.g. 0.05,0.1")
    b.add_argument("--engine", choices=ENGINES, default="auto",
                   help="auto: Dask with --scheduler; else this process, then a process pool "
                   "once the rest is estimated to take more than a few seconds")
    b.add_argument("--workers", type=int, default=None, help="worker processes (default: CPUs)")
    b.add_argument("--scheduler", default=None,
                   help="address of a running Dask scheduler, e.g. tls://host:8786 (secure "
                   "it with TLS: see hpam_core.infra.executors; tcp:// lets anyone who reaches it "
                   "run code in its workers)")
    b.add_argument("--batch", type=int, default=None,
                   help="designs per task (default: automatic, 1-8 keeping 16 tasks per worker)")
    b.add_argument("--cache", default=None,
                   help="per-design cache directory (default: the hpam cache dir /maps)")
    b.add_argument("--no-cache", action="store_true", help="no cache (no resume)")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.set_defaults(func=run_build)

    i = msub.add_parser("info", help="print a map's size, spec and provenance")
    i.add_argument("file", help="map .parquet")
    i.set_defaults(func=run_info)

    pl = msub.add_parser("plot", help="contour maps over (h/r, alpha) of eps_max, expansion and F "
                         "(Figs. 10-12 over the plane, per t), and the Pareto front")
    pl.add_argument("file", help="map .parquet")
    pl.add_argument("--out", default="figures", help="output directory (default: ./figures)")
    pl.add_argument("--p-kpa", type=float, required=True, help="pressure of the pictures (kPa)")
    pl.add_argument("--eps", type=float, default=None,
                    help="contraction of the force map and the front (default: the map's first)")
    pl.add_argument("--r-max-limit-mm", type=float, default=None,
                    help="size limit on r_max for the Pareto front (mm)")
    pl.add_argument("--h-max-limit-mm", type=float, default=None,
                    help="size limit on h_max for the Pareto front (mm)")
    pl.set_defaults(func=run_plot)


def designs_from_args(args: argparse.Namespace) -> list:
    from ...maps import grid, sample

    base = preset(args.preset)
    if args.no_bending:
        base = base.with_(fiber_bending=False)
    if args.stretch:
        base = base.with_(stretch=args.stretch)
    given = {a: getattr(args, a) for a in AXES if getattr(args, a) is not None}
    if args.sample is not None:
        ranges = {}
        for a, text in given.items():
            parts = text.split(":")
            try:
                lo, hi = (float(x) for x in (parts * 2 if len(parts) == 1 else parts))
            except ValueError:
                raise ValueError(f"--{a.replace('_', '-')} with --sample takes lo:hi (or one "
                                 f"value), got {text!r}") from None
            ranges[a] = (lo, hi)
        if not ranges:
            raise ValueError("--sample needs at least one axis range (e.g. --alpha-deg 0:150)")
        return sample(base, ranges, args.sample, seed=args.seed)
    return grid(base, {a: _floats(t) for a, t in given.items()}) if given else [base]


def run_build(args: argparse.Namespace) -> int:
    from ...maps import MapSpec, build_map

    out = check_file_target(args.out, suffix=".parquet", what="--out", make_parents=False)
    designs = designs_from_args(args)
    spec = MapSpec(p_kpa=_floats(args.p_kpa), eps=_floats(args.eps))
    cache = False if args.no_cache else args.cache
    cb, close = progress_bar(len(designs), not args.no_progress, desc="map", unit="design",
                             noun="designs")
    t0 = time.perf_counter()
    try:
        m = build_map(designs, spec, engine=args.engine, workers=args.workers,
                      scheduler=args.scheduler, cache_dir=cache, batch=args.batch, progress=cb)
    except ImportError as exc:
        raise ValueError(str(exc)) from None
    finally:
        close()
    path = m.save(out)
    dt = time.perf_counter() - t0
    ev = m.meta["evaluated"]
    print(f"wrote {path} ({path.stat().st_size / 1024:.1f} KiB) in {dt:.2f} s"
          + (f" ({ev / dt:.1f} designs/s)" if ev else ""))
    print(m.info())
    return 0


def _load(file):
    from ...maps import DesignMap

    try:
        return DesignMap.load(file)
    except FileNotFoundError:
        raise ValueError(f"no such file: {file}") from None


def run_info(args: argparse.Namespace) -> int:
    print(f"{args.file}:")
    print(_load(args.file).info())
    return 0


def run_plot(args: argparse.Namespace) -> int:
    from ...maps.plots import plot_pareto, plot_plane

    m = _load(args.file)
    eps = args.eps if args.eps is not None else m.meta["spec"]["eps"][0]
    out = check_dir_target(args.out, what="--out")
    tag = f"p{args.p_kpa:g}"
    try:
        paths = [
            plot_plane(m, out / f"map-eps_max-{tag}.png", "eps_max", p_kpa=args.p_kpa),
            plot_plane(m, out / f"map-expansion-{tag}.png", "expansion", p_kpa=args.p_kpa),
            plot_plane(m, out / f"map-force-{tag}-eps{eps:g}.png", "force_n", p_kpa=args.p_kpa,
                       eps=eps),
            plot_pareto(m, out / f"map-pareto-{tag}-eps{eps:g}.png", p_kpa=args.p_kpa, eps=eps,
                        r_max_limit_mm=args.r_max_limit_mm, h_max_limit_mm=args.h_max_limit_mm),
        ]
    except ImportError as exc:
        raise ValueError(str(exc)) from None
    for p in paths:
        print(f"wrote {p}")
    return 0
