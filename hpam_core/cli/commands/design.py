"""``hpam design``: inverse design, from targets and limits to ranked, verified designs.

Targets: ``--stroke EPS@P`` (eps_max at P kPa at least EPS), ``--force F@EPS@P`` (at least F
newtons at contraction EPS and P kPa), ``--curve EPS:F,EPS:F,...@P`` (a whole target force
curve); or ``--spec problem.json`` (keys strokes, forces, curve, limits, base or preset).
Writes design-report.txt/.json, winner-table.npz and winner-config.json into ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ...infra.atomic import check_dir_target
from ...infra.executors import ENGINES, SerialExecutor
from ...inverse.problem import BASE_PRESET, Limits
from ...model.design import PRESETS, preset
from .. import RawDescriptionHelpFormatter, add_command
from . import progress_bar


def add_parser(sub) -> None:
    p = add_command(sub, "design",
                    description=__doc__, formatter_class=RawDescriptionHelpFormatter)
    p.add_argument("--spec", help="a design problem as JSON (the flags below add to it)")
    p.add_argument("--stroke", action="append", default=[], metavar="EPS@P",
                   help="stroke target: eps_max >= EPS at P kPa (repeatable)")
    p.add_argument("--force", action="append", default=[], metavar="F@EPS@P",
                   help="force target: F >= F newtons at contraction EPS, P kPa (repeatable)")
    p.add_argument("--curve", default=None, metavar="EPS:F,...@P",
                   help="a target force curve at P kPa")
    lim = Limits()  # what a limit given neither here nor in --spec is
    spec = ", or the --spec's"
    p.add_argument("--r-max-mm", type=float, default=None,
                   help=f"largest radius, lids and bulge (mm; default: {lim.r_max_mm:g}{spec})")
    p.add_argument("--h-max-mm", type=float, default=None,
                   help=f"largest relaxed height (mm; default: {lim.h_max_mm:g}{spec})")
    p.add_argument("--p-kpa-max", type=float, default=None,
                   help=f"supply pressure (kPa; default: {lim.p_kpa_max:g}{spec})")
    p.add_argument("--r-min-mm", type=float, default=None,
                   help=f"smallest end radius (mm; default: {lim.r_min_mm:g}{spec})")
    p.add_argument("--h-min-mm", type=float, default=None,
                   help=f"smallest relaxed height (mm; default: {lim.h_min_mm:g}{spec})")
    for name in ("alpha_deg", "t_mm", "fiber_diameter_mm"):
        lo, hi = getattr(lim, name)
        p.add_argument(f"--{name.replace('_', '-')}", default=None, metavar="LO:HI",
                       help=f"range of {name} (default: {lo:g}:{hi:g}{spec})")
    p.add_argument("--n-fibers", default=None, metavar="N,N,...",
                   help=f"fiber counts to try (default: {','.join(map(str, lim.n_fibers))}{spec})")
    p.add_argument("--preset", default=None,
                   help=f"base design (rubber, fiber modulus, N), one of {sorted(PRESETS)} "
                   f"(default: {BASE_PRESET}{spec})")
    p.add_argument("--n-joints", type=int, default=None,
                   help="joints per fiber N of the base (default: the base's)")
    p.add_argument("--coarse", type=int, default=48, help="coarse designs per fiber count")
    p.add_argument("--seed", type=int, default=0, help="seed of the coarse sample")
    p.add_argument("--out", default="design", help="output directory (default: ./design)")
    p.add_argument("--engine", choices=ENGINES, default="auto",
                   help="engine of the coarse map (auto: Dask with --scheduler, else this "
                   "process, then a process pool)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: CPUs)")
    p.add_argument("--scheduler", default=None,
                   help="a running Dask scheduler's address, e.g. tls://host:8786 (secure it "
                   "with TLS: see hpam_core.infra.executors)")
    p.add_argument("--no-table", action="store_true", help="do not build the winner's table")
    p.add_argument("--table-n-p", type=int, default=None,
                   help="pressures of the winner's table (default: the table default)")
    p.add_argument("--table-n-eps", type=int, default=None,
                   help="contractions of the winner's table (default: the table default)")
    p.add_argument("--no-cache", action="store_true", help="no map cache")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _split(text: str, n: int, flag: str, form: str) -> list[float]:
    parts = str(text).split("@")
    try:
        if len(parts) != n:
            raise ValueError
        return [float(x) for x in parts]
    except ValueError:
        raise ValueError(f"{flag} takes {form}, got {text!r}") from None


def _range(text: str, flag: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in str(text).split(":"))
    except ValueError:
        raise ValueError(f"{flag} takes LO:HI, got {text!r}") from None
    return lo, hi


def problem_from_args(args: argparse.Namespace):
    from ...inverse import DesignProblem

    d: dict = {}
    if args.spec:
        try:
            d = json.loads(Path(args.spec).read_text())
        except FileNotFoundError:
            raise ValueError(f"no such file: {args.spec}") from None
        except json.JSONDecodeError as exc:
            raise ValueError(f"{args.spec}: not valid JSON ({exc})") from None
        if not isinstance(d, dict):
            raise ValueError(f"{args.spec}: a design problem is a JSON object")
    d.setdefault("strokes", [])
    d.setdefault("forces", [])
    for s in args.stroke:
        eps, p = _split(s, 2, "--stroke", "EPS@P")
        d["strokes"].append({"p_kpa": p, "eps_min": eps})
    for s in args.force:
        f, eps, p = _split(s, 3, "--force", "F@EPS@P")
        d["forces"].append({"p_kpa": p, "eps": eps, "force_n_min": f})
    if args.curve:
        pts, _, p = args.curve.rpartition("@")
        try:
            points = [[float(a) for a in q.split(":")] for q in pts.split(",")]
            if not points or any(len(q) != 2 for q in points):
                raise ValueError
            d["curve"] = {"p_kpa": float(p), "points": points}
        except ValueError:
            raise ValueError(f"--curve takes EPS:F,EPS:F,...@P, got {args.curve!r}") from None
    lim = d.get("limits", {})
    if not isinstance(lim, dict):
        raise ValueError(f"--spec: limits must be an object of limits (e.g. {{\"r_max_mm\": "
                         f"30}}), got {json.dumps(lim)}")
    lim = dict(lim)
    for k in ("r_max_mm", "h_max_mm", "p_kpa_max", "r_min_mm", "h_min_mm"):
        if getattr(args, k) is not None:
            lim[k] = getattr(args, k)
    for k in ("alpha_deg", "t_mm", "fiber_diameter_mm"):
        if getattr(args, k) is not None:
            lim[k] = list(_range(getattr(args, k), "--" + k.replace("_", "-")))
    if args.n_fibers is not None:
        try:
            lim["n_fibers"] = [int(x) for x in args.n_fibers.split(",")]
        except ValueError:
            raise ValueError(f"--n-fibers takes N,N,..., got {args.n_fibers!r}") from None
    d["limits"] = lim
    if args.preset is not None or args.n_joints is not None:
        base = preset(args.preset or d.get("preset", BASE_PRESET))
        if args.n_joints is not None:
            base = base.with_(n_joints=args.n_joints)
        d.pop("preset", None)
        d["base"] = base.to_dict()
    return DesignProblem.from_dict(d)


def run(args: argparse.Namespace) -> int:
    from ...inverse import design_search
    from ...inverse.report import report_text, write_report
    from ...table.cache import table_resolution

    problem = problem_from_args(args)
    out = check_dir_target(args.out, what="--out")
    res = {k: v for k, v in (("n_p", args.table_n_p), ("n_eps", args.table_n_eps))
           if v is not None}
    if res and not args.no_table:  # before the search, not after it
        try:
            table_resolution(res)
        except ValueError as exc:
            raise ValueError(f"--table-n-p/--table-n-eps: {exc}") from None
    n = args.coarse * len(problem.limits.n_fibers)
    cb, close = progress_bar(n, not args.no_progress, desc="coarse map", unit="design",
                             noun="designs")
    try:
        s = design_search(problem, coarse=args.coarse, seed=args.seed, engine=args.engine,
                          workers=args.workers, scheduler=args.scheduler,
                          cache_dir=False if args.no_cache else None, progress=cb)
    except ImportError as exc:
        raise ValueError(str(exc)) from None
    finally:
        close()
    ex = SerialExecutor() if args.engine == "serial" else None
    paths = write_report(s, out, table=not args.no_table, executor=ex, table_resolution=res)
    print(report_text(s))
    print()
    for p in paths.values():
        print(f"wrote {p}")
    return 0
