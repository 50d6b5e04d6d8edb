"""Arm tip stiffness: vented soft, pressurised stiffer (issue 11, "A soft arm").

Tables printed:
1. the Must-show: tip deflection under 1 N and 5 N lateral tip forces at 0 and 50 kPa (every
   muscle), three directions, today's arm beside the v0 arm (10 N preload);
2. tip stiffness against pressure: settled secant F / deflection at 1 N and 5 N (+x), the static
   linearisation J K^-1 J^T and the force-table-slope estimate (1.5 k rho^2 per segment);
3. the vented muscle's elastic constants from its fibers and rubber (hpam_core.model.vented);
4. sensitivity of the 1 N / 5 N deflections (+x) to the assumptions that decide them: hinge
   stiffness (the vented muscles' own bending), axial return spring, preload;
5. Arm-v2 (issue 21): its deflections beside v1's with each stated component's share of the
   tip stiffness (``bench_faithful_arm.stiffness_table``), and the v2 deflections against the
   backbone's design (coils, wire) and the plates' mass.

Run: ``.venv/bin/python benchmarks/bench_arm_stiffness.py [--quick]`` (about a minute on one
core; ``--quick``: fewer pressures and sensitivity rows).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hpam_core import preset
from hpam_core.model.vented import vented_stiffness
from hpam_robot.analysis.arm_stiffness import (
    DIRECTIONS,
    antagonistic_bending_nm_per_rad,
    chain_compliance_estimate,
    tip_compliance_linear,
)
from hpam_robot.robots.arm import ARM_V0_CHANGES, Arm, ArmConfig, arm_curves


def _defl_mm(arm: Arm, f: float, p: float, direction: str = "+x") -> float:
    r = arm.tip_deflection(f * np.asarray(DIRECTIONS[direction]), p_kpa=p)
    if not r.converged:
        return float("nan")
    return 1e3 * r.along_force_m


def must_show(cv) -> None:
    print("\n== Tip deflection along a lateral tip force (mm), every muscle at p; settled to rest")
    arms = {"today (v1)": Arm(ArmConfig(), curves=cv),
            "v0 (10 N preload)": Arm(ArmConfig().with_(**ARM_V0_CHANGES), curves=cv)}
    print(f"{'arm':>18} {'dir':>4} {'F (N)':>6} {'0 kPa':>9} {'50 kPa':>9} {'ratio':>7}")
    for name, arm in arms.items():
        for d in DIRECTIONS:
            for f in (1.0, 5.0):
                v, p = _defl_mm(arm, f, 0.0, d), _defl_mm(arm, f, 50.0, d)
                print(f"{name:>18} {d:>4} {f:6.0f} {v:9.3f} {p:9.3f} {v / p:7.2f}")
    print("(ratio: vented / pressurised deflection; > 1 is vented softer. +x pulls the tip towards "
          "muscle 0: the vented segments pivot about muscles 1 and 2, lever rho/2)")


def stiffness_vs_pressure(cv, quick: bool) -> None:
    print("\n== Tip stiffness against pressure, N/mm (settled: F / deflection along F)")
    arm = Arm(ArmConfig(), curves=cv)
    ps = [0.0, 10.0, 25.0, 50.0] if quick else [0.0, 5.0, 10.0, 20.0, 30.0, 40.0, 45.0, 50.0]
    print(f"{'p (kPa)':>8} {'1 N +x':>8} {'5 N +x':>8} {'1 N -x':>8} {'5 N -x':>8} "
          f"{'linearised':>11} {'table slope':>12} {'K_seg (N m/rad)':>16}")
    for p in ps:
        st = " ".join(f"{f / _defl_mm(arm, f, p, d):8.3f}" for d in ("+x", "-x")
                      for f in (1.0, 5.0))
        arm.reset(pressure_kpa=p)
        arm.settle_static()
        try:
            lin = f"{1e-3 / tip_compliance_linear(arm)[0, 0]:11.3f}"
            est = f"{1e-3 / chain_compliance_estimate(arm):12.3f}"
            kseg = f"{antagonistic_bending_nm_per_rad(arm)[0]:16.1f}"
        except ValueError:
            lin, est, kseg = f"{'limits':>11}", f"{'-':>12}", f"{'-':>16}"
        print(f"{p:8.0f} {st} {lin} {est} {kseg}")
    print("(linearised: J K^-1 J^T of springs, muscles and gravity at the unloaded rest state; "
          "'limits': vented, the weight holds the muscles at their fiber limits, no smooth "
          "linearisation. table slope: segments of 1.5 k rho^2 + hinge, k = -dF/deps / h_max, "
          "in series with their levers (+x), K_seg: segment 0's. Vented, -x meets the axial "
          "spring through the full lever rho (pivot about muscle 0), so there the vented arm is "
          "stiffer than a lightly pressurised one, whose bend leaves the spring alone)")


def vented_constants() -> None:
    d = preset("table1-a60")
    v = vented_stiffness(d)
    print("\n== The vented Table 1 muscle's elastic constants (hpam_core.model.vented)")
    rows = [
        ("fiber shell in tension (N/m)", 1e3 * v.fiber_axial_n_per_mm),
        ("fibers buckle at (N, all 60)", v.fiber_buckling_n),
        ("rubber tube, axial (N/m)", 1e3 * v.rubber_axial_n_per_mm),
        ("rubber tube, bending (N m/rad)", 1e-3 * v.rubber_bending_nmm_per_rad),
        ("fibers one by one, bending (N m/rad)", 1e-3 * v.fiber_bending_nmm_per_rad),
        ("untensioned bending (N m/rad)", 1e-3 * v.bending_nmm_per_rad),
        ("taut bending (N m/rad)", 1e-3 * v.taut_bending_nmm_per_rad),
    ]
    for name, val in rows:
        print(f"{name:>40} {val:12.4g}")
    print(f"(rubber: E = 3 mu0 = {3e3 * d.ogden.mu0_mpa:.2f} kPa, the Ogden fit's small-strain "
          f"value; hinge default = 3 x untensioned = "
          f"{ArmConfig().hinge_stiffness_nm_per_rad:.4f} N m/rad)")


def sensitivity(cv, quick: bool) -> None:
    print("\n== Sensitivity of the +x deflection (mm) to the assumptions (one changed at a time)")
    base = ArmConfig()
    h0 = base.hinge_stiffness_nm_per_rad
    cases = [("today", {})]
    hinges = [0.0, 10 * h0, 100 * h0, 0.5] if not quick else [0.0, 100 * h0]
    cases += [(f"hinge {h:.3g} N m/rad", {"bending_stiffness_nm_per_rad": h}) for h in hinges]
    springs = [5e3, 1e4, 4e4] if not quick else [1e4]
    cases += [(f"axial spring {k:g} N/m", {"axial_stiffness_n_per_m": k}) for k in springs]
    preloads = [1.0, 2.0, 5.0, 10.0] if not quick else [2.0, 10.0]
    cases += [(f"preload {f:g} N", {"axial_preload_n": f}) for f in preloads]
    print(f"{'case':>28} {'0 kPa 1 N':>10} {'0 kPa 5 N':>10} {'50 kPa 1 N':>11} "
          f"{'50 kPa 5 N':>11}")
    for name, ch in cases:
        arm = Arm(base.with_(**ch), curves=cv)
        vals = [_defl_mm(arm, f, p) for p in (0.0, 50.0) for f in (1.0, 5.0)]
        print(f"{name:>28} {vals[0]:10.3f} {vals[1]:10.3f} {vals[2]:11.3f} {vals[3]:11.3f}")
    print("(hinge: the vented muscles' own bending, derived 3 x 5.1 N mm/rad; x100 stands for a "
          "rubber 100 times stiffer than the Ogden fit's small-strain modulus; 0.5 was v0's "
          "assumption)")


def v2_parts(quick: bool) -> None:
    from bench_faithful_arm import stiffness_table

    from hpam_robot.robots.arm import ARM_V2_CHANGES
    from hpam_robot.robots.arm_parts import CENTRAL_SPRING, ONYX

    stiffness_table()
    print("\n== Arm-v2: the +x deflection (mm) against its parts' design (one at a time)")
    v2 = ArmConfig().with_(**ARM_V2_CHANGES)
    bb = CENTRAL_SPRING
    cases = [("v2 defaults", v2)]
    for s in ((0.5, 2.0) if quick else (0.5, 0.75, 1.5, 2.0)):
        cases.append((f"backbone coils x{s:g} (rate x{1 / s:.2g})",
                      v2.with_(backbone=replace(bb, active_coils=bb.active_coils * s))))
    cases.append(("no backbone", v2.with_(backbone=None)))
    cases.append(("plates x0.5 density", v2.with_(plate_material=replace(
        ONYX, density_kg_m3=0.5 * ONYX.density_kg_m3))))
    print(f"{'case':>34} {'0 kPa 1 N':>10} {'0 kPa 5 N':>10} {'50 kPa 1 N':>11} {'stops':>6}")
    for name, cfg in cases:
        try:
            arm = Arm(cfg)
        except ValueError as e:  # the stability guard at v2's dt
            print(f"{name:>34} refused: {str(e)[:90]}...")
            continue
        vals = [_defl_mm(arm, f, p) for p, f in ((0.0, 1.0), (0.0, 5.0), (50.0, 1.0))]
        stops = int(arm.at_contact_stop().sum())
        print(f"{name:>34} {vals[0]:10.3f} {vals[1]:10.3f} {vals[2]:11.3f} {stops:>6}")
    print("(nan: not at rest within 5 s. 'stops': muscles at the neighbour-contact stop after the "
          "50 kPa row: there the tip stiffness is the stop's (a constraint), not a modelled "
          "part: the model stops at the contact)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    cfg = ArmConfig()
    cv = arm_curves(cfg.force_lookup(), cfg)
    must_show(cv)
    stiffness_vs_pressure(cv, args.quick)
    vented_constants()
    sensitivity(cv, args.quick)
    v2_parts(args.quick)
    print(f"\n(wall time {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
