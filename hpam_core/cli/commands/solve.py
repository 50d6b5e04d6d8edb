"""``hpam solve``: maximum contraction and the force at a few contractions for one design."""

from __future__ import annotations

import argparse

import numpy as np

from ...continuation.sweep import sweep
from ...infra.atomic import check_file_target
from ...infra.text import format_table
from ...solver import METHODS, ConvergenceError
from ...solver.api import P_KPA_MAX, check_p_kpa
from .. import add_command
from . import add_design_arguments, design_from_args

FRACTIONS = (0.01, 0.05, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0)
METHOD_NAMES = {"newton": "Newton", "slsqp": "SLSQP"}


def add_parser(sub) -> None:
    p = add_command(sub, "solve")
    add_design_arguments(p)
    p.add_argument("--p-kpa", type=float, default=50.0, help="gauge pressure in kPa")
    p.add_argument("--method", choices=METHODS, default="newton",
                   help="newton: this package's solver; slsqp: scipy's SLSQP, the paper's "
                   "fmincon-SQP approach (a baseline: slower, fails on some designs)")
    p.add_argument(
        "--rrd", metavar="FILE", help="also record the deformation, relaxed to max contraction "
        "(one frame per height) to a Rerun .rrd file"
    )
    p.add_argument("--frames", type=int, default=40, help="heights recorded with --rrd")
    p.set_defaults(func=run)


def _sweep(d, args, **kw):
    try:
        return sweep(d, args.p_kpa, method=args.method, **kw)
    except ConvergenceError as exc:
        hint = " (slsqp is the baseline; --method newton solves more designs)" \
            if args.method != "newton" else ""
        raise ConvergenceError(f"{exc}{hint}", exc.result) from None


def run(args: argparse.Namespace) -> int:
    d = design_from_args(args)
    check_p_kpa(args.p_kpa, P_KPA_MAX)  # a user's pressure: at most 10 MPa
    if args.rrd:  # checked before the solve, not after it
        check_file_target(args.rrd, suffix=".rrd", what="--rrd", make_parents=False)
        if args.frames < 2:
            raise ValueError(f"--frames must be >= 2, got {args.frames}")
    s = _sweep(d, args, fractions=np.array(FRACTIONS))
    m = s.max_result
    print(
        f"design: r={d.r_mm:g} mm, h_max={d.h_max_mm:g} mm, alpha={d.alpha_deg:g} deg, "
        f"t={d.t_mm:g} mm, N={d.n_joints}, bending={'on' if d.has_bending else 'off'}, "
        f"stretch={d.stretch}; p = {args.p_kpa:g} kPa; method {args.method}"
    )
    print(
        f"max contraction eps_max = {m.eps:.5f} ({100 * m.eps:.2f} %), h_min = {m.h_mm:.4f} mm, "
        f"r_max = {m.r_max_mm:.4f} mm, expansion (r_max - r)/r = {m.expansion:.4f}"
    )
    rows = [
        [f"{fr:.2f}", e, h, F, r, (r - d.r_mm) / d.r_mm, v / 1e3]
        for fr, e, h, F, r, v in zip(
            FRACTIONS, s.eps, s.h_mm, s.force_n, s.r_max_mm, s.volume_mm3
        )
    ]
    print(
        format_table(
            ["eps/eps_max", "eps", "h_mm", "F_N", "r_max_mm", "expansion", "V_cm3"], rows
        )
    )
    print(f"({s.total_iterations} {METHOD_NAMES.get(args.method, args.method)} iterations, "
          f"{1e3 * s.seconds:.1f} ms)")
    if args.rrd:
        from ...drawing.recording import record_sweep

        rs = _sweep(d, args, n=args.frames, keep_joints=True)
        print(f"recording written: {record_sweep(rs, args.rrd)} ({args.frames + 1} frames)")
    return 0
