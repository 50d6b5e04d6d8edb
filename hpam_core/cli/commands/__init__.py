"""Sub-commands of the ``hpam`` CLI, one per module."""

from __future__ import annotations

import argparse

from ...model.design import PRESETS, MuscleDesign, preset


def add_design_arguments(p: argparse.ArgumentParser) -> None:
    """--preset plus per-field overrides, shared by every command that takes a design."""
    p.add_argument("--preset", default="table1-a60", help=f"one of {sorted(PRESETS)}")
    p.add_argument("--r-mm", type=float, help="end radius r (mm; default: the preset's)")
    p.add_argument("--h-max-mm", type=float, help="relaxed height h_max (mm; default: the preset's)")
    p.add_argument("--alpha-deg", type=float, help="fiber offset angle alpha (deg; default: the preset's)")
    p.add_argument("--t-mm", type=float, help="rubber thickness t (mm; default: the preset's)")
    p.add_argument("--n-joints", type=int, help="joints per fiber N (default: the preset's)")
    p.add_argument("--no-bending", action="store_true", help="switch fiber bending off")
    p.add_argument("--stretch", choices=["meridian", "paper"], help="meridional stretch measure (default: the preset's)")


def design_from_args(args: argparse.Namespace) -> MuscleDesign:
    d = preset(args.preset)
    changes = {
        k: getattr(args, k)
        for k in ("r_mm", "h_max_mm", "alpha_deg", "t_mm", "n_joints", "stretch")
        if getattr(args, k, None) is not None
    }
    if getattr(args, "no_bending", False):
        changes["fiber_bending"] = False
    return d.with_(**changes) if changes else d


def progress_bar(total: int, enabled: bool, *, desc: str, unit: str, noun: str):
    """A tqdm bar when tqdm is importable (and wanted), else plain lines, or nothing.

    Returns ``(callback(done, total), close())``; the callback takes cumulative counts."""
    if not enabled:
        return None, lambda: None
    try:
        from tqdm import tqdm
    except ImportError:
        def cb(done, n):
            print(f"  {done}/{n} {noun}")

        return cb, lambda: None
    bar = tqdm(total=total, unit=unit, desc=desc)
    state = {"done": 0}

    def cb(done, n):
        bar.update(done - state["done"])
        state["done"] = done

    return cb, bar.close
