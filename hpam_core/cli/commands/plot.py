"""``hpam plot fig10|fig11|fig12|fig15|fig16|all|... --out DIR``: figures as PNGs.

The paper's figures come from :mod:`hpam_core.drawing.figures`. Higher layers add their own through the
``hpam.plots`` entry-point group (``name = "module:function"``, ``function(out_dir) -> path``),
e.g. ``workspace`` (the arm's tip workspace, from hpam_robot), so this layer never imports them.
"""

from __future__ import annotations

import argparse
import importlib.util
import time

from ...drawing.figures import FIGURES, MATPLOTLIB_HINT
from ...infra.atomic import check_dir_target
from ...infra.pool import worker_pool
from .. import add_command


def plugin_plots() -> dict:
    """Figures registered by other packages: name -> entry point."""
    from .. import installed_entry_points

    return {n: ep for n, ep in installed_entry_points("hpam.plots").items() if n not in FIGURES}


def add_parser(sub) -> None:
    p = add_command(sub, "plot")
    p.add_argument("figures", nargs="+", choices=list(FIGURES) + ["all"] + list(plugin_plots()),
                   help="which figures ('all' for every one of the paper's)")
    p.add_argument("--out", default="figures", help="output directory")
    p.add_argument("--n", type=int, default=40, help="points per force curve")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes for the sweeps (default: one per CPU; 1 = in "
                   "process)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ...drawing.figures import make_figures

    # every check before the first figure: matplotlib, the output directory, the numbers
    if importlib.util.find_spec("matplotlib") is None:
        raise ValueError(MATPLOTLIB_HINT)
    out = check_dir_target(args.out, what="--out")
    if args.n < 4:
        raise ValueError(f"--n must be >= 4, got {args.n}")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    plugins = plugin_plots()
    extra = [n for n in dict.fromkeys(args.figures) if n in plugins]
    names = list(FIGURES) if "all" in args.figures else [
        n for n in dict.fromkeys(args.figures) if n not in plugins]
    for name in extra:
        path = plugins[name].load()(out)
        print(f"wrote {path}")
    if not names:
        return 0
    t0 = time.perf_counter()
    if args.workers == 1:
        paths = make_figures(names, out, n=args.n)
    else:
        with worker_pool(args.workers) as executor:
            paths = make_figures(names, out, executor=executor, n=args.n)
    for name, path in paths.items():
        print(f"wrote {path}")
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0
