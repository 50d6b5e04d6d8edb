"""The stability guard against measured gait speeds: timestep x valve grid.

For every valve model (ideal, first-order lags, the gas model) the worm crawls the default gait
(TravellingWave, T = 1 s) for a few seconds at each timestep; the reference is the same valve at
dt = 2.5e-5 s. Each row prints the guard's verdict (hpam_robot.actuation.stability: accept, or
refuse with the largest safe dt), the speed, and its error against the reference. The claim
checked: every configuration the guard accepts is within 5 % of its reference.

The robot config is the default at each dt, so the constraints' time constant is
max(2e-4 s, 2 dt) (WormConfig): from dt = 2e-4 s on, the constraints soften with dt, and that is
part of the error measured here (it is what a user gets by changing only the timestep).

Run: ``.venv/bin/python benchmarks/bench_stability.py [--quick]`` (prints one table; a few
minutes on one core; ``--quick``: 2 s runs, fewer timesteps).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hpam_core.table import get_table
from hpam_robot.actuation.pneumatics import GasConfig
from hpam_robot.analysis.locomotion import simulate, summarize
from hpam_robot.control.gait import TravellingWave
from hpam_robot.robots.worm import Worm, WormConfig

TOLERANCE = 0.05  # the guard's promise: accepted runs within 5 % of the reference speed


def valves():
    """(label, Worm keyword arguments) of the valve models of the grid."""
    out = [(f"lag {tau * 1e3:g} ms" if tau else "ideal", {"valve_tau_s": tau})
           for tau in (0.0, 0.005, 0.05, 0.2)]
    out.append(("gas (defaults)", {"gas": GasConfig()}))
    out.append(("gas C x4", {"gas": GasConfig(sonic_conductance_dm3_s_bar=2.0)}))
    return out


def run(cfg: WormConfig, curves, kw: dict, dur: float) -> tuple[float, float]:
    w = Worm(cfg, curves=curves, stability="off", **kw)
    w.reset()
    g = TravellingWave()
    t0 = time.perf_counter()
    s = summarize(simulate(w, g, dur, control_dt_s=0.005), g.period_s)
    return s.speed_mm_s, time.perf_counter() - t0


def main(quick: bool) -> None:
    cfg0 = WormConfig()
    curves = Worm.make_curves(get_table(cfg0.design), cfg0)
    dur = 2.0 if quick else 3.0
    dts = [5e-5, 1e-4, 5e-4, 1e-3] if quick else [5e-5, 1e-4, 2e-4, 5e-4, 1e-3]
    ref_dt = 2.5e-5
    print(f"== Stability guard vs gait speed (default gait, {dur:g} s runs; reference: the same "
          f"valve at dt = {ref_dt:g} s)")
    print(f"{'valve':16} {'dt (s)':>8} {'guard':>7} {'dt_max (s)':>10} {'limiting':>16} "
          f"{'speed mm/s':>11} {'ref mm/s':>9} {'error':>8} {'wall s':>7}")
    bad_accepts = 0
    n_rows = 0
    for label, kw in valves():
        ref, _ = run(cfg0.with_(timestep_s=ref_dt), curves, kw, dur)
        for dt in dts:
            cfg = cfg0.with_(timestep_s=dt)
            a = Worm(cfg, curves=curves, stability="off", **kw).stability
            v, wall = run(cfg, curves, kw, dur)
            err = (v - ref) / abs(ref)
            if a.ok and abs(err) > TOLERANCE:
                bad_accepts += 1
            n_rows += 1
            print(f"{label:16} {dt:8.1e} {'accept' if a.ok else 'refuse':>7} {a.dt_max_s:10.2e} "
                  f"{a.limiting.name:>16} {v:11.2f} {ref:9.2f} {err:8.1%} {wall:7.1f}",
                  flush=True)
    print(f"accepted configurations beyond {TOLERANCE:.0%} of their reference: {bad_accepts} of "
          f"{n_rows} rows")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    main(ap.parse_args().quick)
