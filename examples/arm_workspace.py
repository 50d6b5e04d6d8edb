"""Draw the h-PAM arm's steady tip workspace (PNG) from a grid of steady pressures.

Run: ``.venv/bin/python examples/arm_workspace.py [out.png] [--levels N]`` (default
``arm_workspace.png``, 6 levels per muscle: 216 steady states, ~15 s).
"""

from __future__ import annotations

import argparse

import numpy as np

from hpam_robot.analysis.arm_workspace import plot_workspace


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", nargs="?", default="arm_workspace.png")
    ap.add_argument("--levels", type=int, default=6, help="pressure levels per muscle")
    args = ap.parse_args()
    res = plot_workspace(args.out, n_levels=args.levels)
    mm = res["tips_m"] * 1e3
    r = np.hypot(mm[:, 0], mm[:, 1])
    print(f"wrote {res['path']}: {len(mm)} steady tips, lateral reach up to {r.max():.1f} mm, "
          f"z from {mm[:, 2].min():.1f} to {mm[:, 2].max():.1f} mm")


if __name__ == "__main__":
    main()
