"""Arm benchmarks: steady bending angle vs pressure difference, timestep check and the 1e5-step
stability run (steps/s of the in-engine muscles vs bare mj_step: benchmarks/bench_engine.py).

Run: ``.venv/bin/python benchmarks/bench_arm.py [--quick]`` (``make bench`` runs it). Prints
plain-text tables; about a minute on one core (``--quick``: shorter runs).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import _robot_bench

from hpam_core import preset
from hpam_core.table import get_table
from hpam_robot.analysis.stress import random_pressure_run
from hpam_robot.robots.arm import ARM_TIMESTEP_S, Arm, ArmConfig, arm_curves


def bending_table(cv) -> None:
    print("\n== Steady bending angle of segment 0 vs pressure difference (ideal valves, 0.5 s "
          "hold; muscle 0 at p_base + dp, muscles 1 and 2 at p_base; other segments at 0)")
    arm = Arm(ArmConfig(), curves=cv, valve_tau_s=0.0)
    dps = [0.0, 2.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0]
    bases = [0.0, 10.0, 25.0]
    print(f"{'dp (kPa)':>9}" + "".join(f"{f'base {b:g} kPa':>16}" for b in bases) +
          f"{'tip x, base 0':>15}")
    for dp in dps:
        row = f"{dp:9.0f}"
        tipx = np.nan
        for b in bases:
            if b + dp > arm.p_kpa_max:
                row += f"{'-':>16}"
                continue
            arm.reset()
            P = np.zeros((arm.n_segments, 3))
            P[0] = b
            P[0, 0] += dp
            tip = arm.settle(P, 0.5)
            ang = np.degrees(arm.bend_angles_rad()[0])
            row += f"{ang:12.2f} deg"
            if b == 0.0:
                tipx = tip[0] * 1e3
        print(row + f"{tipx:12.1f} mm")
    print("(angle between the plate axes; the unpressurised muscles stay taut at h_max, so at "
          "base 0 the segment turns about their chord; a common base pressure stiffens it)")
    print("\n   all four segments with the same triple (p_base + dp, p_base, p_base):")
    print(f"{'dp (kPa)':>9}" + "".join(f"{f'base {b:g}: total':>18}" for b in bases))
    for dp in dps[1::2]:
        row = f"{dp:9.0f}"
        for b in bases:
            if b + dp > arm.p_kpa_max:
                row += f"{'-':>18}"
                continue
            arm.reset()
            P = np.full((arm.n_segments, 3), b)
            P[:, 0] += dp
            arm.settle(P, 0.5)
            row += f"{np.degrees(arm.bend_angles_rad().sum()):14.2f} deg"
        print(row)


def timestep_check(cv, quick: bool) -> None:
    print("\n== Timestep check: 1 s of random commands (every 10 ms) per timestep")
    print(f"{'dt (s)':>9} {'uniform ok':>11} {'bang-bang ok':>13} {'max stretch':>12} "
          f"{'max KE (J)':>11}")
    for dt in (5e-5, 1e-4, 2e-4, 5e-4):
        rs = []
        for bb in (False, True):
            arm = Arm(ArmConfig(timestep_s=dt), curves=cv)
            rs.append(vars(random_pressure_run(arm, int((0.5 if quick else 1.0) / dt),
                                               np.random.default_rng(7),
                                               control_steps=max(1, round(0.01 / dt)),
                                               bang_bang=bb)))
        ok = [r["finite"] and r["warnings"] == 0 and r["stretch"] < 0.005 for r in rs]
        print(f"{dt:9.1e} {ok[0]!s:>11} {ok[1]!s:>13} {max(r['stretch'] for r in rs):12.2e} "
              f"{max(r['ke'] for r in rs):11.3e}")
    print(f"(default ARM_TIMESTEP_S = {ARM_TIMESTEP_S:.0e} s)")


def long_stability(cv, quick: bool) -> None:
    n = 20_000 if quick else 100_000
    print(f"\n== Stability: {n:.0e} physics steps of random pressures (new command every 10 ms),"
          " default timestep, valve tau 0.05 s")
    _robot_bench.long_stability(lambda: Arm(ArmConfig(), curves=cv), n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    args = ap.parse_args()
    cv = arm_curves(get_table(preset("table1-a60")))
    bending_table(cv)
    timestep_check(cv, args.quick)
    long_stability(cv, args.quick)


if __name__ == "__main__":
    main()
