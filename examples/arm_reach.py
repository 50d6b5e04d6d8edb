"""Move the h-PAM arm's tip to 5 reachable targets and print the final errors.

Controller (hpam_robot.control.arm_control): every segment gets the same pressure triple u (kPa); the
steady map u -> tip is sampled on a grid and fitted (thin-plate-spline RBF); the fitted inverse
gives the feedforward command, then damped least-squares steps on the measured tip error (the
fit's Jacobian) refine it in closed loop. Targets are steady tips of random pressure triples
(seeded), so they are reachable and off the grid.

Run: ``.venv/bin/python examples/arm_reach.py [--levels 5] [--targets 5] [--seed 0]`` (~20 s).
"""

from __future__ import annotations

import argparse

import numpy as np

from hpam_robot.control.arm_control import ReachController, SteadyMap, reachable_targets
from hpam_robot.robots.arm import Arm


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--levels", type=int, default=5, help="grid levels per muscle for the fit")
    ap.add_argument("--targets", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    arm = Arm(valve_tau_s=0.0)
    model = SteadyMap.from_grid(arm, n_levels=args.levels)
    targets = reachable_targets(arm, args.targets, np.random.default_rng(args.seed))
    ctl = ReachController(arm, model)
    arm.reset()
    print(f"{'target (mm)':>28} {'final tip (mm)':>28} {'feedforward err':>16} {'final err':>10}"
          f" {'iters':>6}")
    errs = []
    for t in targets:
        r = ctl.reach(t)
        errs.append(r.error_m)
        f = lambda v: "(" + ", ".join(f"{x:7.2f}" for x in v * 1e3) + ")"
        print(f"{f(r.target_m):>28} {f(r.tip_m):>28} {r.feedforward_error_m * 1e3:13.3f} mm"
              f" {r.error_m * 1e3:7.3f} mm {r.n_iter:6d}")
    errs = np.array(errs) * 1e3
    print(f"max final error {errs.max():.3f} mm (target < 5 mm): "
          f"{'OK' if errs.max() < 5 else 'FAILED'}")


if __name__ == "__main__":
    main()
