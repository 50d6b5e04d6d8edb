"""Worm benchmarks: timestep study, speed and slip over the gait parameters, wall force against
p * A, and the 1e5-step stability run (steps/s of the in-engine muscles vs bare mj_step:
benchmarks/bench_engine.py).

Run: ``.venv/bin/python benchmarks/bench_worm.py [--quick]`` (``make bench`` runs it). Prints
plain-text tables; takes a few minutes on one core (``--quick``: shorter runs).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import _robot_bench

from hpam_core import preset
from hpam_core.table import get_table
from hpam_robot import units
from hpam_robot.analysis.locomotion import simulate, summarize
from hpam_robot.analysis.stress import random_pressure_run
from hpam_robot.control.gait import TravellingWave
from hpam_robot.robots.worm import DEFAULT_TIMESTEP_S, Worm, WormConfig, wall_force_n, worm_curves


def random_run(worm: Worm, n_steps: int, rng: np.random.Generator, control_steps: int,
               bang_bang: bool = False) -> dict:
    return vars(random_pressure_run(worm, n_steps, rng, control_steps=control_steps,
                                    bang_bang=bang_bang))


def timestep_study(table, quick: bool) -> None:
    print("\n== Timestep study (default worm; constraint time constant max(2e-4 s, 2 dt): the same"
          " model for dt <= 1e-4 s)")
    cv = worm_curves(table, WormConfig())
    k = cv.max_stiffness_n_per_m()
    m_lid = WormConfig().lid_mass_kg
    print(f"steepest muscle stiffness |dF/dL| at 50 kPa (eps >= eps_floor "
          f"{cv.resolution.eps_floor}): {k:.3g} N/m; explicit limit for a lid between two such "
          f"muscles, dt < 1/sqrt(2 k / m_lid) = {1 / np.sqrt(2 * k / m_lid):.2e} s")
    dts = [2.5e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3]
    dur = 2.0 if quick else 3.0
    rows = []
    ref = None
    for dt in dts:
        cfg = WormConfig(timestep_s=dt)
        w = Worm(cfg, curves=cv, stability="off")  # the study shows what the guard refuses
        w.reset()
        t0 = time.perf_counter()
        tr = simulate(w, TravellingWave(), dur)
        wall = time.perf_counter() - t0
        adv = tr.advance_m()
        if ref is None:
            ref = adv
        stab = []
        for name, kw in (("uniform", {}), ("bang-bang", {"bang_bang": True})):
            w2 = Worm(cfg, curves=cv, stability="off")
            r = random_run(w2, int(1.0 / dt), np.random.default_rng(7), max(1, round(0.01 / dt)),
                           **kw)
            stab.append(r)
        # tug of war: strong anchors (friction 1.5) hold neighbours while a muscle is re-pressurised
        wf = Worm(cfg.with_(friction=1.5), curves=cv, stability="off")
        rf = random_run(wf, int(1.0 / dt), np.random.default_rng(8), max(1, round(0.02 / dt)),
                        bang_bang=True)
        stab.append(rf)
        ok = all(s["finite"] and s["warnings"] == 0 and s["stretch"] < 0.005 for s in stab)
        rows.append((dt, adv, (adv - ref) / ref, ok, max(s["stretch"] for s in stab),
                     max(s["ke"] for s in stab), wall / dur))
    print(f"{'dt (s)':>9} {'advance (mm)':>13} {'vs finest':>10} {'stable':>7} "
          f"{'max stretch':>12} {'max KE (J)':>11} {'wall s / sim s':>15}")
    for dt, adv, rel, ok, st, ke, ws in rows:
        print(f"{dt:9.1e} {units.m_to_mm(adv):13.3f} {rel:10.2%} {ok!s:>7} {st:12.2e} "
              f"{ke:11.3e} {ws:15.2f}")
    print("(stable: finite, no MuJoCo warnings, no muscle > 0.5 % past h_max in 1 s of uniform "
          "random, bang-bang random, and bang-bang with friction 1.5 tug-of-war commands)")
    good = [r for r in rows if r[3] and abs(r[2]) < 0.02]
    if good:
        best = max(r[0] for r in good)
        print(f"largest stable dt within 2 % of the finest run's advance: {best:.1e} s; "
              f"default DEFAULT_TIMESTEP_S = {DEFAULT_TIMESTEP_S:.1e} s (a margin below it: "
              f"the explicit bound of the steepest curve above, and ideal-valve snaps)")


def gait_table(table, quick: bool) -> None:
    print("\n== Speed and slip over the gait parameters (default: T = 1 s, lag = 1/6, duty = 1/3,"
          " 50 kPa)")
    cv = worm_curves(table, WormConfig())
    w = Worm(WormConfig(), curves=cv)
    base = TravellingWave()
    cases = [("default", base)]
    cases += [(f"period {T:g} s", base.with_(period_s=T)) for T in (0.5, 2.0)]
    cases += [(f"lag {lag:.3f}", base.with_(phase_lag=lag)) for lag in (0.0, 1 / 12, 1 / 4, 1 / 3,
                                                                         -1 / 6)]
    cases += [(f"duty {du:.3f}", base.with_(duty=du)) for du in (1 / 6, 1 / 2, 2 / 3)]
    cases += [(f"pressure {p:g} kPa", base.with_(pressure_kpa=p)) for p in (10.0, 20.0, 35.0)]
    print(f"{'case':20} {'speed mm/s':>11} {'mm/cycle':>9} {'strokes/cyc':>12} "
          f"{'BL/cycle':>9} {'no-slip mm':>11} {'slip':>7}")
    stroke = w.stroke_max_m
    for name, g in cases:
        w.reset()
        dur = max(2.0 if quick else 4.0, 3 * g.period_s)
        tr = simulate(w, g, dur, control_dt_s=0.005)
        s = summarize(tr, g.period_s)
        print(f"{name:20} {s.speed_mm_s:11.2f} {s.advance_per_cycle_mm:9.2f} "
              f"{s.strokes_per_cycle:12.2f} {s.body_lengths_per_cycle:9.4f} "
              f"{s.reference_advance_mm:11.2f} {s.slip:7.1%}")
    print(f"(stroke = eps_max(50 kPa) h_max = {units.m_to_mm(stroke):.2f} mm; body length "
          f"{units.m_to_mm(w.config.body_length_m):.0f} mm; slip = 1 - advance / no-slip advance "
          "from the muscles' strain history and wall grip)")


def wall_force_table(table) -> None:
    print("\n== Wall normal force of one contracted muscle: contacts vs p * A (band model)")
    cv = worm_curves(table, WormConfig())
    w = Worm(WormConfig(), curves=cv)
    print(f"{'p kPa':>6} {'eps':>7} {'r_max mm':>9} {'contact N':>10} {'p*A N':>9} "
          f"{'grip mu N':>10} {'muscle F N':>11}")
    for p in (5.0, 10.0, 20.0, 35.0, 50.0):
        w.reset()
        cmd = np.zeros(w.n)
        cmd[2] = p
        w.bank.set_command(cmd)
        w.bank.step(4000)
        eps = float(w.bank.eps[2])
        F, _, r_mm = table.lookup(eps, p)
        pa = float(wall_force_n(w.config, eps, p, units.mm_to_m(r_mm)))
        got = float(w.wall_force_n()[2])
        print(f"{p:6.0f} {eps:7.4f} {float(r_mm):9.3f} {got:10.2f} {pa:9.2f} "
              f"{w.config.friction * got:10.2f} {float(F):11.2f}")


def long_stability(table, quick: bool) -> None:
    n = 20_000 if quick else 100_000
    print(f"\n== Stability: {n:.0e} physics steps of random pressures (new uniform command "
          "every 10 ms), default timestep")
    cv = worm_curves(table, WormConfig())
    _robot_bench.long_stability(lambda: Worm(WormConfig(), curves=cv), n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    args = ap.parse_args()
    table = get_table(preset("table1-a60"))
    wall_force_table(table)
    timestep_study(table, args.quick)
    gait_table(table, args.quick)
    long_stability(table, args.quick)


if __name__ == "__main__":
    main()
