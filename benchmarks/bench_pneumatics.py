"""How much the worm's speed moves with each pneumatic parameter (the gas model's sensitivities).

The worm crawls the default gait (TravellingWave: T = 1 s, 50 kPa) with its muscles on the gas
model (hpam_robot.actuation.pneumatics, in-engine), one parameter changed at a time from the
GasConfig defaults; the first-order valve (today's default, tau = 50 ms) and the ideal valve are
printed beside it. Each row: speed, its change against the gas defaults, the time the chamber
of a still, relaxed muscle takes to reach 90 % of 50 kPa (t90), and wall time. A first table
checks the gas model against closed forms and a stroke's work against p dV.

The defaults are documented values, not measurements (GasConfig's docstring gives each source);
this table says which of them decide the result.

Run: ``.venv/bin/python benchmarks/bench_pneumatics.py [--quick]`` (two tables; ~2 minutes on one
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
from hpam_robot.actuation import pneumatics as pn
from hpam_robot.actuation.bank import MuscleCurves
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


def _euler(cfg: GasConfig, v_m3: float, p0_pa: float, u: float, t_end: float, n: int):
    """Explicit Euler (the banks' scheme) of a rigid chamber's absolute pressure: t, P."""
    src, gain = pn.source_and_gain(cfg, u)
    dt = t_end / n
    P = np.empty(n + 1)
    P[0] = p0_pa
    for k in range(n):
        q = pn.net_inflow_kg_s(P[k], src, gain, cfg.critical_ratio, cfg.linear_slope)
        P[k + 1] = P[k] + dt * float(pn.pressure_rate_pa_s(P[k], v_m3, 0.0, 0.0, 0.0, q,
                                                           cfg.rt_j_kg, cfg.polytropic_n))
    return np.arange(n + 1) * dt, P


def closed_forms() -> None:
    """The gas model against closed forms (rigid 100 cm^3 chamber, 2000 Euler steps each), and
    a stroke's work against p dV (Table 1 muscle with t = 0 and no bending: F = p dV/dh)."""
    print("== Gas model against closed forms (max relative error over the run)")
    v = 100e-6
    rows = []
    c = GasConfig(command="valve", supply_kpa=600.0)
    ps, pa = (600.0 + c.atmosphere_kpa) * 1e3, c.atmosphere_kpa * 1e3
    rate = c.rt_j_kg * c.flow_gain_kg_s_pa * ps / v
    t_c = (c.critical_ratio * ps - pa) / rate
    t, P = _euler(c, v, pa, 1.0, t_c, 2000)
    rows.append(("choked fill, P linear in t to b Ps", np.max(np.abs(P / (pa + rate * t) - 1))))
    k = c.rt_j_kg * c.flow_gain_kg_s_pa / v
    t_c = np.log(ps * c.critical_ratio / pa) / k
    t, P = _euler(c, v, ps, -1.0, t_c, 2000)
    rows.append(("choked vent, P = P0 exp(-k t)", np.max(np.abs(P / (ps * np.exp(-k * t)) - 1))))
    c0 = GasConfig(critical_ratio=0.0)
    w = c0.rt_j_kg * c0.flow_gain_kg_s_pa / v
    p_set = (50.0 + c0.atmosphere_kpa) * 1e3
    a0 = np.arcsin(pa / p_set)
    t_end = (np.arcsin(0.99) - a0) / w
    t, P = _euler(c0, v, pa, 50.0, t_end, 2000)
    rows.append(("b = 0 fill, P = Ps sin(w t + a0)", np.max(np.abs(P / (p_set * np.sin(w * t + a0))
                                                                   - 1))))
    ch0 = np.arccosh(p_set / pa)
    t_end = (ch0 - np.arccosh(1 / 0.99)) / w
    t, P = _euler(c0, v, p_set, 0.0, t_end, 2000)
    rows.append(("b = 0 vent, P = Pa cosh(c0 - w t)", np.max(np.abs(P / (pa * np.cosh(ch0 - w * t))
                                                                    - 1))))
    for label, err in rows:
        print(f"{label:40} {err:10.2e}")
    # energy: a prescribed stroke eps 0.03 -> 0.20 in 0.1 s, pressure from the gas model
    import dataclasses

    from hpam_core import preset
    from hpam_core.infra.executors import SerialExecutor
    from hpam_core.table import ForceTable

    d = dataclasses.replace(preset("table1-a60"), t_mm=0.0, fiber_bending=False)
    cv = MuscleCurves(ForceTable.build(d, n_p=4, n_eps=32, executor=SerialExecutor()))
    for gas in (GasConfig(), GasConfig(polytropic_n=1.4, tube_volume_cm3=12.6)):
        ch = ChamberModel(gas, cv)
        h, dt, T = cv.h_max_m, 1e-5, 0.1
        tt = np.arange(round(T / dt) + 1) * dt
        eps = 0.03 + 0.17 * 0.5 * (1 - np.cos(np.pi * tt / T))
        deps = 0.17 * 0.5 * np.pi / T * np.sin(np.pi * tt / T)
        p, wm, wg = np.array([40.0]), 0.0, 0.0
        for i in range(tt.size - 1):
            p = p + ch.pressure_rate_kpa_s(p, np.array([50.0]), np.array([h * (1 - eps[i])]),
                                           np.array([-h * deps[i]])) * dt
            wm += float(cv.force_n(0.5 * (eps[i] + eps[i + 1]), p)[0]) * h * (eps[i + 1] - eps[i])
            wg += p[0] * 1e3 * float((ch.volume_m3(eps[i + 1], p) - ch.volume_m3(eps[i], p))[0])
        print(f"{'stroke: sum F h deps vs sum p dV, n = ' + f'{gas.polytropic_n:g}':40} "
              f"{abs(wg / wm - 1):10.2e}   (W = {wm:.3f} J)")


def main(quick: bool) -> None:
    cfg = WormConfig()
    curves = Worm.make_curves(get_table(cfg.design), cfg)
    closed_forms()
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
