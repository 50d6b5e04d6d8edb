"""The worm's run time against error: timestep, integrator, curve resolution, contact fidelity,
valve model (issue 11, "Run time against error, per scene"; ``--model v2``, the default, issue 22).

``--model v2``: Worm-v2's own config (its table, gas line, masses, contact settings) over dt
1e-4 .. 2e-3 s x 4 valve models (its gas line, lags of 50 and 5 ms, an ideal valve) x 2 gaits
(the hand-made wave and a CEM-tuned one, :data:`CEM_GAIT`) x 2 friction cones x 2 constraint
time constants (Worm-v2's 2e-3 s and 1e-3 s) x the muscles' integration (``euler``: explicit;
``istiff``: the plugin's implicit stiffness under implicitfast; ``idisc``: the same under
MuJoCo's discrete integrator, Worm-v2's default; the implicit stiffness needs the gas model),
each row against the same configuration at dt 2.5e-5 s (the speed error relative to
max(|v_ref|, 10 mm/s); ``idisc`` rows against the ``istiff`` reference: the integrator moves the
converged run by 0.1 %); explicit implicitfast and RK4 on the default contact; then the guard's
tally (accepted rows within 2 % and beyond 5 %) and the margins a search over the grid would
choose (the calibration of ``stability.CALIBRATED_SAFETY``, ``CALIBRATED_SAFETY_IMPLICIT`` and
``CALIBRATED_SAFETY_DISCRETE``). About 35 CPU minutes (4 s rows), ~40 wall minutes at a load of
10-12 on 2 cores (``benchmarks/results/frontier/worm_v2.txt``); ``--quick``: 2 s, two valves,
one contact setting.

``--model v0`` (below): the v0/v1 study.

Every row is the default worm (WormConfig) crawling the default gait (TravellingWave: T = 1 s,
lag 1/6, duty 1/3, 50 kPa; commands every 10 ms) from rest, with one setting changed. It prints

- CPU s (``time.process_time()`` of the stepping loop: on this shared 2-core machine wall time
  moves with the load, CPU time much less), physics steps per CPU s and simulated seconds per
  CPU s (x realtime: what a user waits for);
- setup CPU s (curves + compile: what the curve resolution costs);
- the gait speed (centroid advance / run time, mm/s) and its error against the reference;
- the muscle-force trace error: RMS over the 10 ms samples and muscles of F - F_ref, relative to
  the RMS of F_ref (it grows with run time where the trajectories drift apart: a trace measure,
  stricter than the speed);
- the stability guard's verdict (hpam_robot.actuation.stability) at that configuration.

The reference of a valve model is the same physical model (same constraint time constant
2e-4 s, same eps_floor, same contacts) at dt = 1.25e-5 s with curves refined 4 x in eps and
p (CurveResolution(2048, 200)); its convergence is shown first: halving dt and doubling the
curve grid again each move the speed by well under 1 %. Above dt = 1e-4 s the constraint time
constant follows 2 dt (WormConfig: MuJoCo allows no stiffer), so those rows carry that
softening too: it is what a user gets by changing only the timestep.

Physical model choices (the valve model: ideal, first-order lags, the gas model) are printed as
sensitivities of the speed against the lag-50 ms reference (Worm-v0's valve), apart from the
numerical error each has against its own reference. The guard claim extended to these axes:
every configuration the guard accepts is within 5 % of its own valve's reference speed.

Run: ``.venv/bin/python benchmarks/bench_frontier_worm.py [--quick] [--valves lag,gas]``
(``--quick``: 2 s runs, fewer rows; the full run is 4 s of simulated time per row, ~30 rows per
valve model and their references: about 5 CPU minutes, 15 wall minutes at a load of 10 on 2
cores). ``*`` marks the frontier: accepted rows no faster accepted row beats on speed error.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hpam_core.table import get_table
from hpam_robot.actuation.bank import CurveResolution
from hpam_robot.actuation.pneumatics import GasConfig
from hpam_robot.control.gait import TravellingWave
from hpam_robot.robots.worm import DEFAULT_LIMIT_TIMECONST_S, Worm, WormConfig

CONTROL_DT_S = 0.01
REF_DT_S = 1.25e-5
REF_RES = CurveResolution(n_eps=2048, n_p=200)
TOLERANCE = 0.05  # the guard's promise: accepted runs within 5 % of the reference speed
DEFAULT_TOL = 0.02  # the issue's target for chosen defaults (gait speed)
CHOSEN = "2 pads, 12 sides"  # hpam/Worm-v1 (hpam_robot.envs.ENV_KWARGS)

INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "rk4": mujoco.mjtIntegrator.mjINT_RK4,
               "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE}


@dataclass(frozen=True)
class Case:
    """One configuration: config changes, curve resolution, integrator, cone, valve."""

    label: str
    axis: str
    config: dict = field(default_factory=dict)
    resolution: CurveResolution = field(default_factory=CurveResolution)
    integrator: str = "euler"
    cone: str = "pyramidal"
    gait: TravellingWave = field(default_factory=TravellingWave)


@dataclass(frozen=True)
class Run:
    speed_mm_s: float
    force_n: np.ndarray  # (samples, n)
    cpu_s: float
    setup_cpu_s: float
    steps: int
    guard_ok: bool
    dt_max_s: float
    duration_s: float
    assessment: object = None


def run(case: Case, valve: dict, dur: float, table, base: WormConfig | None = None) -> Run:
    cfg = (base or WormConfig()).with_(**case.config)
    t0 = time.process_time()
    curves = Worm.make_curves(table, cfg, case.resolution)
    w = Worm(cfg, curves=curves, stability="off", **valve)
    setup = time.process_time() - t0
    w.model.opt.integrator = INTEGRATORS[case.integrator]
    if case.cone == "elliptic":
        w.model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    w.reset()
    g = case.gait
    nsub = round(CONTROL_DT_S / cfg.timestep_s)
    if abs(nsub * cfg.timestep_s - CONTROL_DT_S) > 1e-12:
        raise ValueError(f"timestep {cfg.timestep_s} must divide {CONTROL_DT_S}")
    n_ctrl = round(dur / CONTROL_DT_S)
    bank = w.bank
    forces = np.empty((n_ctrl, w.n))
    x0 = w.centroid_x()
    t1 = time.process_time()
    for i in range(n_ctrl):
        bank.set_command(g.command_kpa(i * CONTROL_DT_S, w.n))
        bank.step(nsub)
        forces[i] = bank.force_n
    cpu = time.process_time() - t1
    v = (w.centroid_x() - x0) / dur * 1e3
    a = w.stability
    return Run(v, forces, cpu, setup, nsub * n_ctrl, a.ok, a.dt_max_s, dur, a)


def trace_error(f: np.ndarray, ref: np.ndarray) -> float:
    return float(np.sqrt(np.mean((f - ref) ** 2)) / np.sqrt(np.mean(ref ** 2)))


def numeric_cases(quick: bool) -> list[Case]:
    out = [Case("today (dt 1e-4, euler, 512x50, 4 pads)", "default")]
    dts = [5e-5, 2e-4, 5e-4, 1e-3] if quick else [2.5e-5, 5e-5, 2e-4, 2.5e-4, 5e-4, 1e-3]
    out += [Case(f"dt {dt:g}", "timestep", {"timestep_s": dt}) for dt in dts]
    # dt = 2e-4 s cannot keep today's constraint time constant (2e-4 s is below MuJoCo's 2 dt
    # floor): this row separates the softening (4e-4 s) from the timestep itself
    out.append(Case("dt 1e-4, constraints 4e-4 s", "timestep", {"limit_timeconst_s": 4e-4}))
    for integ in ("implicitfast", "rk4"):
        for dt in ((1e-4, 2e-4) if quick or integ == "rk4" else (1e-4, 2e-4, 5e-4)):
            out.append(Case(f"{integ} dt {dt:g}", "integrator", {"timestep_s": dt},
                            integrator=integ))
    for ne, npp in ([(64, 50), (128, 50), (512, 10), (2048, 200)] if quick else
                    [(64, 50), (128, 50), (256, 50), (1024, 50), (512, 10), (512, 25),
                     (512, 100), (256, 25), (2048, 200)]):
        out.append(Case(f"curves {ne}x{npp}", "curves", resolution=CurveResolution(ne, npp)))
    contact = [("2 pads, 12 sides", {"n_pads": 2}), ("3 pads, 12 sides", {"n_pads": 3}),
               ("4 pads, 8 sides", {"n_wall_sides": 8}),
               ("4 pads, 24 sides", {"n_wall_sides": 24}),
               ("pipe rings 0.25 m", {"pipe_segment_m": 0.25})]
    if quick:
        contact = contact[:1] + contact[2:3]
    out += [Case(label, "contact", kw) for label, kw in contact]
    out.append(Case("elliptic cones", "contact", cone="elliptic"))
    # candidate defaults: the cheapest rows within the target, combined
    out.append(Case("dt 2e-4, 4 pads 8 sides", "candidate",
                    {"timestep_s": 2e-4, "n_wall_sides": 8}))
    out.append(Case("dt 2e-4, 3 pads 12 sides", "candidate", {"timestep_s": 2e-4, "n_pads": 3}))
    out.append(Case("dt 2e-4, 2 pads 12 sides", "candidate", {"timestep_s": 2e-4, "n_pads": 2}))
    return out


def valves(names: list[str]) -> list[tuple[str, dict]]:
    table = {"lag": ("lag 50 ms (v0)", {"valve_tau_s": 0.05}),
             "gas": ("gas (defaults)", {"gas": GasConfig()})}
    return [table[n] for n in names]


def reference_study(valve: dict, dur: float, table, quick: bool) -> Run:
    """The reference and its two refinements (dt / 2, curves x 2); returns the reference."""
    lim = {"limit_timeconst_s": DEFAULT_LIMIT_TIMECONST_S}
    refs = [("reference dt 1.25e-5, curves 2048x200", Case("ref", "ref",
                                                         {"timestep_s": REF_DT_S, **lim},
                                                         REF_RES)),
            ("dt / 2 = 6.25e-6", Case("dt/2", "ref", {"timestep_s": REF_DT_S / 2, **lim},
                                      REF_RES)),
            ("curves x 2 = 4096x400", Case("res x2", "ref", {"timestep_s": REF_DT_S, **lim},
                                           CurveResolution(4096, 400))),
            ("dt x 2 = 2.5e-5 (coarser)", Case("dt x2", "ref", {"timestep_s": 2 * REF_DT_S,
                                                                 **lim}, REF_RES))]
    if quick:
        refs = refs[:1] + refs[3:]
    print(f"{'reference and refinements':40} {'speed mm/s':>11} {'vs ref':>9} "
          f"{'F trace err':>12} {'CPU s':>7}")
    ref = None
    for label, case in refs:
        r = run(case, valve, dur, table)
        ref = ref or r
        rel = (r.speed_mm_s - ref.speed_mm_s) / abs(ref.speed_mm_s)
        print(f"{label:40} {r.speed_mm_s:11.3f} {rel:9.3%} "
              f"{trace_error(r.force_n, ref.force_n):12.2e} {r.cpu_s:7.1f}", flush=True)
    return ref


def print_rows(rows) -> None:
    """The table; ``*`` marks the frontier: guard-accepted rows that no faster accepted row
    beats on speed error (ties within 0.1 %: the faster wins)."""
    acc = sorted((r for r in rows if r[1].guard_ok), key=lambda r: -r[1].duration_s / r[1].cpu_s)
    front, best = set(), float("inf")
    for case, _, err, _ in acc:
        if abs(err) < best - 1e-3:
            front.add(case.label)
            best = abs(err)
    print(f"\n{'case':40} {'axis':>10} {'guard':>6} {'CPU s':>6} {'steps/s':>8} "
          f"{'x rt':>6} {'setup s':>7} {'speed':>7} {'err':>7} {'F err':>7}")
    for case, r, err, ferr in rows:
        mark = "*" if case.label in front else " "
        print(f"{mark}{case.label:39} {case.axis:>10} {'ok' if r.guard_ok else 'refuse':>6} "
              f"{r.cpu_s:6.2f} {r.steps / r.cpu_s:8.0f} {r.duration_s / r.cpu_s:6.2f} "
              f"{r.setup_cpu_s:7.2f} {r.speed_mm_s:7.2f} {err:7.2%} {ferr:7.1%}")
    today = rows[0][1]
    for case, r, err, _ in rows:
        if case.label == CHOSEN:
            within = "within" if abs(err) <= DEFAULT_TOL else "BEYOND"
            print(f"chosen defaults (Worm-v1: {CHOSEN}): speed error {err:.2%} "
                  f"({within} the {DEFAULT_TOL:.0%} target), "
                  f"{r.steps / r.cpu_s:.0f} steps/s and {r.duration_s / r.cpu_s:.2f} x realtime "
                  f"against today's {today.steps / today.cpu_s:.0f} steps/s and "
                  f"{today.duration_s / today.cpu_s:.2f} x: {today.cpu_s / r.cpu_s:.2f} x faster "
                  "per simulated second (same process)", flush=True)


def main(quick: bool, valve_names: list[str]) -> None:
    table = get_table(WormConfig().design)
    dur = 2.0 if quick else 4.0
    print(f"== Worm: run time against error ({dur:g} s runs of the default gait; CPU time "
          "(time.process_time) of the stepping loop)")
    bad, accepted, lag_ref = 0, 0, None
    for vlabel, vkw in valves(valve_names):
        print(f"\n-- valve: {vlabel}")
        ref = reference_study(vkw, dur, table, quick)
        if lag_ref is None and "valve_tau_s" in vkw:
            lag_ref = ref
        cases = numeric_cases(quick)
        rows = []
        for case in cases:
            r = run(case, vkw, dur, table)
            err = (r.speed_mm_s - ref.speed_mm_s) / abs(ref.speed_mm_s)
            rows.append((case, r, err, trace_error(r.force_n, ref.force_n)))
            if r.guard_ok:
                accepted += 1
                bad += abs(err) > TOLERANCE
        print_rows(rows)
    if lag_ref is not None:
        print(f"\n-- valve model as a sensitivity (dt = 2.5e-5 s, curves 2048x200: converged for "
              f"every valve), speed against the lag-50 ms reference {lag_ref.speed_mm_s:.2f} mm/s")
        sens = [("ideal valve", {"valve_tau_s": 0.0}), ("lag 5 ms", {"valve_tau_s": 0.005}),
                ("lag 200 ms", {"valve_tau_s": 0.2}), ("gas (defaults)", {"gas": GasConfig()}),
                ("gas, C x 4", {"gas": GasConfig(sonic_conductance_dm3_s_bar=2.0)})]
        if quick:
            sens = sens[:1] + sens[3:4]
        c = Case("sens", "valve", {"timestep_s": 2.5e-5}, REF_RES)
        for label, kw in sens:
            r = run(c, kw, dur, table)
            print(f"{label:40} {r.speed_mm_s:11.2f} "
                  f"{(r.speed_mm_s - lag_ref.speed_mm_s) / abs(lag_ref.speed_mm_s):9.1%}",
                  flush=True)
    print(f"\nguard: accepted configurations beyond {TOLERANCE:.0%} of their valve's reference: "
          f"{bad} of {accepted}")


# ---- v2: the scene at a 5-10x larger timestep (issue 22) -------------------------------------
V2_CONTACT = {"n_pads": 2, "wall_contact": "planes", "pad_modulus_pa": 2.45e6,
              "limit_timeconst_s": 2e-3, "guard_model": "calibrated"}
"""The contact settings measured here on top of Worm-v2's physics, until its config carries
them (then they are its own and this is ignored)."""

CEM_GAIT = TravellingWave(period_s=0.309, phase_lag=0.095, duty=0.165, pressure_kpa=47.9)
"""A CEM-tuned gait: 6 generations x 12 of examples/worm_search.py's CEM (seed 0, 4 s, dt
5e-4 s, the lag-50 ms valve, 10 g lids; best 68.6 mm/s against the hand-made wave's ~20). The
fast, short-pulse corner a search finds (50 ms pulses at 3.2 Hz): it tests the timestep harder
than the hand-made wave."""

V2_GAITS = {"wave": TravellingWave(), "CEM": CEM_GAIT}
V2_VALVES = {"v2 line": {}, "lag 50 ms": {"line": None, "gas": None, "valve_tau_s": 0.05},
             "lag 5 ms": {"line": None, "gas": None, "valve_tau_s": 0.005},
             "ideal": {"line": None, "gas": None, "valve_tau_s": 0.0}}
"""Config changes of each valve model: Worm-v2's own line (the gas model through the CKD valve
and 1 m of tube), the first-order lags and the ideal valve."""
V2_REF_DT_S = 2.5e-5
V_FLOOR_MM_S = 10.0
"""Speed errors are relative to max(|v_ref|, 10 mm/s): a gait that barely moves with some valve
is judged on the scale of a working gait, not on its own near-zero speed."""
V2_DTS = (1e-4, 2e-4, 2.5e-4, 5e-4, 1e-3, 2e-3)


def v2_config() -> WormConfig:
    """Worm-v2's WormConfig (hpam_robot.envs.worm_v2.v2_config), with V2_CONTACT where it does
    not set contact settings of its own (wall_contact 'boxes')."""
    from hpam_robot.envs.worm_v2 import v2_config as cfg_v2

    cfg = cfg_v2()
    return cfg if cfg.wall_contact != "boxes" else cfg.with_(**V2_CONTACT)


_TABLES: dict = {}


ISTIFF_ALPHA = 1.0
"""alpha of the rows labelled ``istiff`` (the plugin's implicit stiffness, ``implicitfast``):
Worm-v2's own ``implicit_stiffness`` when it sets one, else this."""


def v2_run(base: WormConfig, dt: float, valve: dict, gait, dur: float,
           integrator="euler", **changes):
    """One v2 row; a string when the config itself refuses the timestep (ValueError).
    ``integrator``: "euler" (explicit muscles: ``implicit_stiffness`` 0), "istiff" (the implicit
    stiffness, alpha :data:`ISTIFF_ALPHA` or the base's; implicitfast), "idisc" (the same under
    MuJoCo's discrete integrator, whose constraint solve sees the implicit damping),
    "implicitfast", "rk4" (explicit muscles)."""
    alpha = base.implicit_stiffness or ISTIFF_ALPHA
    implicit = integrator in ("istiff", "idisc")
    integ_cfg = {"istiff": "implicitfast", "idisc": "discrete"}.get(integrator, "")
    changes = {"implicit_stiffness": alpha if implicit else 0.0, "integrator": integ_cfg,
               **changes}
    if implicit:  # idisc: MuJoCo's discrete integrator (constraints solved in its metric)
        integrator = integ_cfg
    try:
        cfg = base.with_(**valve, **changes, timestep_s=dt)
    except ValueError as e:
        return str(e).split(":")[0]
    key = (repr(cfg.design), tuple(sorted(cfg.table_options().items())))
    if key not in _TABLES:
        _TABLES[key] = cfg.force_lookup()
    return run(Case("v2", "v2", {}, integrator=integrator, gait=gait), {}, dur, _TABLES[key],
               base=cfg)


def _fits(a, margins: dict) -> bool:
    """Would the guard accept this assessment with other margins (element name -> margin)?"""
    return all(a.timestep_s <= margins.get(e.name, a.margin(e)) * e.limit_s
               for e in a.elements)


def v2_main(quick: bool) -> None:
    dur = 2.0 if quick else 4.0
    base = v2_config()
    shown = ("timestep_s", "limit_timeconst_s", "n_pads", "wall_contact", "pad_modulus_pa",
             "cone", "guard_model", "implicit_stiffness", "integrator", "lid_mass_kg",
             "muscle_mass_kg",
             "muscle_table")
    print(f"== Worm-v2: run time against error ({dur:g} s from rest; CPU = time.process_time of "
          f"the stepping loop; reference: the same model at dt {V2_REF_DT_S:g} s)\nconfig: "
          + ", ".join(f"{k}={getattr(base, k)}" for k in shown))
    valves = dict(list(V2_VALVES.items())[:3:2]) if quick else V2_VALVES
    tc0 = base.limit_timeconst_s or 2e-3
    cones = (base.cone, "elliptic" if base.cone == "pyramidal" else "pyramidal")
    contacts = {f"{c[:3]} {tc:g}": {"cone": c, "limit_timeconst_s": tc}
                for tc in (tc0, 1e-3 if tc0 != 1e-3 else 2e-3) for c in cones}
    if quick:
        contacts = dict(list(contacts.items())[:1])
    rows = []
    print(f"\n{'contact':10} {'valve':10} {'gait':5} {'dt s':>7} {'integ':>6} {'guard':>6} "
          f"{'dt_max':>8} {'CPU/sim s':>9} {'x rt':>6} {'us/step':>7} {'speed':>7} {'err':>8}")
    first = next(iter(contacts))
    for cname, cch in contacts.items():
        for vname, vkw in valves.items():
            if cname != first and vname not in ("v2 line", "lag 50 ms"):
                continue  # the other contact settings on the v2 valve and the 50 ms lag only
            gas = base.with_(**vkw).gas is not None
            for gname, gait in V2_GAITS.items():
                refs = {}
                for mode in ("euler", "istiff") if gas else ("euler",):
                    ref = refs[mode] = v2_run(base, V2_REF_DT_S, vkw, gait, dur,
                                              integrator=mode, **cch)
                    print(f"{cname:10} {vname:10} {gname:5} {V2_REF_DT_S:7.1e} {mode:>6} "
                          f"{'ref':>6} {'':8} {ref.cpu_s / dur:9.3f} {dur / ref.cpu_s:6.1f} "
                          f"{ref.cpu_s / ref.steps * 1e6:7.1f} {ref.speed_mm_s:7.2f}",
                          flush=True)
                todo = [(dt, "euler") for dt in V2_DTS]
                if gas:
                    todo += [(dt, "istiff") for dt in V2_DTS]
                    todo += [(dt, "idisc") for dt in V2_DTS]
                if cname == first and vname == "v2 line":
                    todo += [(1e-3, "implicitfast"), (1e-3, "rk4"), (2e-3, "rk4")]
                for dt, integ in todo:
                    # the idisc rows against the implicit stiffness' converged run (the
                    # integrator at 2.5e-5 s moves it by 0.1 %)
                    ref = refs.get("istiff" if integ == "idisc" else integ, refs["euler"])
                    r = v2_run(base, dt, vkw, gait, dur, integrator=integ, **cch)
                    if isinstance(r, str):
                        print(f"{cname:10} {vname:10} {gname:5} {dt:7.1e} {integ:>6} "
                              f"{'config':>6}  {r}")
                        rows.append((cname, vname, gname, dt, integ, None, None))
                        continue
                    err = (r.speed_mm_s - ref.speed_mm_s) / max(abs(ref.speed_mm_s),
                                                                  V_FLOOR_MM_S)
                    rows.append((cname, vname, gname, dt, integ, r, err))
                    print(f"{cname:10} {vname:10} {gname:5} {dt:7.1e} {integ:>6} "
                          f"{'ok' if r.guard_ok else 'refuse':>6} {r.dt_max_s:8.2e} "
                          f"{r.cpu_s / dur:9.3f} {dur / r.cpu_s:6.1f} "
                          f"{r.cpu_s / r.steps * 1e6:7.1f} {r.speed_mm_s:7.2f} {err:8.2%}",
                          flush=True)
    runs = [(row, row[5].assessment, abs(row[6])) for row in rows if row[5] is not None]
    print_guard_calibration(runs)
    default_dt = base.timestep_s
    if default_dt:
        mode = ("idisc" if base.integrator == "discrete" else "istiff") \
            if base.implicit_stiffness else "euler"
        sel = [(row, e) for row, a, e in runs if row[3] == default_dt and row[4] == mode
               and row[0] == first and row[1] == "v2 line"]
        for row, e in sel:
            print(f"v2 default dt {default_dt:g} s, {row[2]} gait: error {e:.2%} "
                  f"({'within' if e <= DEFAULT_TOL else 'BEYOND'} the {DEFAULT_TOL:.0%} target)")


def print_guard_calibration(runs) -> None:
    """The guard on the grid: accepted/refused against the 2 % and 5 % lines, with the shipped
    margins and with the best margins of a small search (the calibration)."""
    def tally(margins):
        acc = [(row, e) for row, a, e in runs if _fits(a, margins)]
        good = sum(e <= DEFAULT_TOL for _, e in acc)
        bad = sum(e > TOLERANCE for _, e in acc)
        good_all = sum(e <= DEFAULT_TOL for _, _, e in runs)
        return len(acc), good, good_all, bad
    n, good, good_all, bad = tally({})
    print(f"\nguard (shipped margins): accepts {n} of {len(runs)} rows; within 2 %: {good} of "
          f"the {good_all} rows within 2 %; accepted beyond 5 %: {bad}")
    best = None
    grid = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5, 2.0, 2.5)
    for s_rest in grid:
        for s_work in grid:
            for s_gas in grid:
                m = {"muscle curve (rest)": s_rest, "muscle curve (working point)": s_work,
                     "gas spring": s_gas}
                n, good, _, bad = tally(m)
                key = (bad == 0, good, -bad, -(s_rest + s_work + s_gas))
                if best is None or key > best[0]:
                    best = (key, m, n, good, bad)
    _, m, n, good, bad = best
    # the implicit stiffness' margin (one for its three muscle elements), on its own rows
    best_i = None
    found = {}
    for kind in ("implicit", "discrete"):
        best_i = None
        for s_imp in grid + (3.0, 3.5, 4.0, 4.5, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0):
            mi = {**m, **{f"{k}{t}": s_imp for k, t in (("muscle curve (rest", f", {kind})"),
                                                        ("muscle curve (working point",
                                                         f", {kind})"),
                                                        ("gas spring", f" ({kind})"))}}
            n, good, _, bad = tally(mi)
            key = (bad == 0, good, -bad, -s_imp)
            if best_i is None or key > best_i[0]:
                best_i = (key, mi, n, good, bad, s_imp)
        _, m, n, good, bad, found[kind] = best_i
    print(f"best margins on this grid: {m}: accepts {n}, within 2 %: {good} of {good_all}, "
          f"beyond 5 %: {bad} (implicit stiffness: implicitfast {found['implicit']:g}, "
          f"discrete {found['discrete']:g})")
    for row, a, e in runs:
        if _fits(a, {}) and e > DEFAULT_TOL:
            print(f"  accepted but beyond 2 %: {row[:5]} {e:.2%} (limiting: {a.limiting.name})")
        if not _fits(a, {}) and e <= DEFAULT_TOL:
            print(f"  refused within 2 %: {row[:5]} {e:.2%} (limiting: {a.limiting.name})")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--valves", default="lag,gas", help="comma list of: lag, gas")
    ap.add_argument("--model", default="v2", choices=("v0", "v2"),
                    help="v0: the v0/v1 study (issue 11); v2: the v2 grid and guard calibration")
    a = ap.parse_args()
    if a.model == "v2":
        v2_main(a.quick)
    else:
        main(a.quick, a.valves.split(","))
