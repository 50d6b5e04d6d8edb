"""How much the worm's speed moves with each pneumatic parameter (the gas model's sensitivities).

The worm crawls the default gait (TravellingWave: T = 1 s, 50 kPa) with its muscles on the gas
model (hpam_robot.actuation.pneumatics, in-engine), one parameter changed at a time from the
GasConfig defaults; the first-order valve (today's default, tau = 50 ms) and the ideal valve are
printed beside it. Each row: speed, its change against the gas defaults, the time the chamber
of a still, relaxed muscle takes to reach 90 % of 50 kPa (t90), and wall time.

The defaults are documented values, not measurements (GasConfig's docstring gives each source);
this table says which of them decide the result.

Run: ``.venv/bin/python benchmarks/bench_pneumatics.py [--quick]`` (one table; ~2 minutes on one
core; ``--quick``: 2 s runs).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hpam_core.table import get_table
from hpam_robot.actuation.chamber import ChamberModel
from hpam_robot.actuation.pneumatics import GasConfig
from hpam_robot.analysis.locomotion import simulate, summarize
from hpam_robot.control.gait import TravellingWave
from hpam_robot.robots.worm import Worm, WormConfig


def cases():
    g = GasConfig()
    out = [("gas defaults", {"gas": g})]
    out += [(f"C = {c:g} dm3/(s bar)", {"gas": g.with_(sonic_conductance_dm3_s_bar=c)})
            for c in (0.1, 0.25, 1.0, 2.0)]
    out += [(f"b = {b:g}", {"gas": g.with_(critical_ratio=b)}) for b in (0.1, 0.5)]
    out += [(f"tube {v:g} cm3", {"gas": g.with_(tube_volume_cm3=v)}) for v in (12.6, 50.0)]
    out += [(f"T = {t:g} K", {"gas": g.with_(temperature_k=t)}) for t in (273.15, 313.15)]
    out += [("adiabatic n = 1.4", {"gas": g.with_(polytropic_n=1.4)})]
    out += [("valve, supply 50 kPa", {"gas": g.with_(command="valve")})]
    out += [("lag 50 ms (v0)", {"valve_tau_s": 0.05}), ("lag 5 ms", {"valve_tau_s": 0.005})]
    return out


class ValveGait:
    """The travelling wave as valve openings: open to the supply while the wave asks for
    pressure, to the atmosphere otherwise (bang-bang)."""

    def __init__(self, wave):
        self.wave, self.period_s = wave, wave.period_s

    def command_kpa(self, t, n):
        return np.where(self.wave.command_kpa(t, n) > 0.0, 1.0, -1.0)


def t90_s(curves, kw) -> float:
    """Time (s) a still, relaxed chamber takes from 0 to 45 kPa (regulator at 50 kPa / valve open)."""
    if "gas" not in kw:
        tau = kw["valve_tau_s"]
        return tau * np.log(10.0)
    ch = ChamberModel(kw["gas"], curves)
    u = np.array([50.0 if kw["gas"].command == "regulator" else 1.0])
    L, p, dt = np.array([curves.h_max_m]), np.zeros(1), 1e-5
    for k in range(200000):
        p = p + ch.pressure_rate_kpa_s(p, u, L, np.zeros(1)) * dt
        if p[0] >= 45.0:
            return (k + 1) * dt
    return float("inf")


def main(quick: bool) -> None:
    cfg = WormConfig()
    curves = Worm.make_curves(get_table(cfg.design), cfg)
    dur = 2.0 if quick else 4.0
    wave = TravellingWave()
    print(f"== Worm speed vs pneumatic parameters (default worm and gait, dt = {cfg.timestep_s:g}"
          f" s, {dur:g} s runs, in-engine muscles)")
    print(f"{'case':24} {'speed mm/s':>11} {'vs gas defaults':>16} {'t90 ms':>8} {'wall s':>7}")
    base = None
    for label, kw in cases():
        w = Worm(cfg, curves=curves, **kw)
        w.reset()
        gait = ValveGait(wave) if "gas" in kw and kw["gas"].command == "valve" else wave
        t0 = time.perf_counter()
        s = summarize(simulate(w, gait, dur, control_dt_s=0.005), wave.period_s)
        wall = time.perf_counter() - t0
        if base is None:
            base = s.speed_mm_s
        print(f"{label:24} {s.speed_mm_s:11.2f} {(s.speed_mm_s - base) / abs(base):16.1%} "
              f"{t90_s(curves, kw) * 1e3:8.1f} {wall:7.1f}", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    main(ap.parse_args().quick)
