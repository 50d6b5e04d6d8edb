"""The arm's run time against tip-position error: timestep x integrator x curve resolution,
against a converged reference (issue 11, "Run time against error, per scene", the arm).

``--model v2`` (the default, issue 22): Arm-v2's config over dt 1e-4 .. 2.5e-3 s x 5 valve
models (its gas model, the gas with 4 x the conductance, lags of 50 and 5 ms, an ideal valve),
the tip's largest distance from the same configuration at dt 1e-5 s (and at the end of each
held command), with the stability guard's verdict and its tally. ~1 CPU minute.
``--model v0``: the study below (the v0/v1 arm).

Scene: the default arm (4 segments, first-order valves tau = 0.05 s), from rest, a fixed
schedule of random per-muscle pressure commands in [0, 50] kPa held 0.1 s each for 1 s (seed 3);
the tip sampled every 5 ms. The physical model is the same in every run: the fiber limits' solref
time constant is the default arm's 2e-4 s wherever MuJoCo allows it (2 dt is its floor, so above
dt = 1e-4 s the limits get softer: that is part of those timesteps' error).

Reference: dt = 1e-5 s, RK4, fine curves (n_eps 2048, n_p 200); its own error is shown by the
row at dt = 5e-6 s. Error: the largest tip distance from the reference over the run (mm), and
that as a % of the reference tip's largest excursion from its rest position. Wall time is the
median of ``--repeat`` runs of the whole second (mj_step with the in-engine muscles); the load
of the machine makes absolute figures noisy, the ratio to today's default in the same run less so.

What it showed (load ~10 on 2 cores, one repeat) and the defaults chosen from it:

- 50 ms valves: explicit Euler stays within 0.9 % of the reference up to dt = 1e-3 s; the error is
  set by the curves (coarse 128 x 10: ~1 %, default 512 x 50: 0.29 %, fine 2048 x 200: 0.10 % at
  dt = 1e-4 s) more than by dt. implicitfast matches Euler's error at no gain (the arm's springs
  and dampers are joint-local), RK4 costs 4-5 x per step and is unstable from dt = 2.5e-4 s.
- ideal valves (``--valve-tau 0``, a pressure step on a muscle at h_max: the stiff end of the
  curve): Euler 1.0 % at dt = 1e-4 s, 3.3 % at 2.5e-4 s, 5.5 % at 5e-4 s, 13.6 % at 1e-3 s.
- Defaults kept: dt = 1e-4 s, Euler, 512 x 50 curves, the largest timestep within 2 % of the
  reference for both valve models (dt = 1e-3 s would be 10 x faster with 50 ms valves but
  13.6 % off with ideal ones). Fine curves cut the error 3 x at no cost per step, but put 16 x
  the curve data into the model (``models/arm.xml`` would grow from 0.5 MB to about 8 MB).

Run: ``.venv/bin/python benchmarks/bench_arm_frontier.py [--quick] [--repeat N] [--valve-tau S]``
(``--valve-tau 0``: ideal valves, the stiffest case: a step of pressure on a muscle at h_max).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hpam_robot.actuation.bank import CurveResolution
from hpam_robot.robots.arm import Arm, ArmConfig, arm_curves

DURATION_S = 1.0
HOLD_S = 0.1
SAMPLE_S = 0.005
LIMIT_TC_S = 2e-4  # the default arm's fiber-limit time constant (2 x its 1e-4 s timestep)
INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "rk4": mujoco.mjtIntegrator.mjINT_RK4}
RESOLUTIONS = {"coarse": CurveResolution(n_eps=128, n_p=10),
               "default": CurveResolution(),
               "fine": CurveResolution(n_eps=2048, n_p=200)}
DEFAULT = (1e-4, "euler", "default")


def schedule(n_muscles: int) -> np.ndarray:
    """(holds, n_muscles) commanded pressures (kPa)."""
    rng = np.random.default_rng(3)
    return rng.uniform(0.0, 50.0, (round(DURATION_S / HOLD_S), n_muscles))


def run(dt: float, integ: str, curves, cmds: np.ndarray, valve_tau_s: float = 0.05
        ) -> tuple[np.ndarray, float, bool]:
    """Tip samples (n, 3) m, wall seconds, and whether MuJoCo stayed finite and quiet."""
    cfg = ArmConfig(timestep_s=dt, limit_timeconst_s=max(LIMIT_TC_S, 2 * dt))
    arm = Arm(cfg, curves=curves, valve_tau_s=valve_tau_s, stability="off")  # the study itself
    arm.model.opt.integrator = INTEGRATORS[integ]
    t0 = time.perf_counter()
    out, ok = tip_trace(arm, cmds)
    return out, time.perf_counter() - t0, ok


def tip_trace(arm, cmds: np.ndarray) -> tuple[np.ndarray, bool]:
    """Run the schedule ``cmds`` (holds, n_muscles) kPa on ``arm`` from its reset: tip samples
    (n, 3) m every SAMPLE_S, and whether MuJoCo stayed finite and quiet."""
    arm.reset()
    per_sample = round(SAMPLE_S / arm.model.opt.timestep)
    per_hold = round(HOLD_S / SAMPLE_S)
    out = np.empty((cmds.shape[0] * per_hold, 3))
    k = 0
    for row in cmds:
        arm.set_pressures(row)
        for _ in range(per_hold):
            arm.step(per_sample)
            out[k] = arm.data.site_xpos[arm.tip_site_id]
            k += 1
    ok = bool(np.all(np.isfinite(out))) and not arm.data.warning.number.any()
    return out, ok


# ---- v2: the arm at a larger timestep (issue 22) ---------------------------------------------
V2_REF_DT_S = 1e-5
V2_DTS = (1e-4, 2.5e-4, 5e-4, 6.25e-4, 1e-3, 1.25e-3, 2.5e-3)  # each divides SAMPLE_S
V2_TOL, V2_BAD = 0.02, 0.05
ISTIFF_ALPHA = 1.0
"""alpha of the ``istiff`` rows (the plugin's implicit stiffness, gas models only): Arm-v2's
own ``implicit_stiffness`` when it sets one, else this."""


def v2_valves() -> dict:
    from hpam_robot.actuation.pneumatics import GasConfig
    from hpam_robot.envs.arm_v2 import v2_gas

    g = v2_gas()
    fast = GasConfig(**{**{f: getattr(g, f) for f in g.__dataclass_fields__},
                        "sonic_conductance_dm3_s_bar": 4 * g.sonic_conductance_dm3_s_bar})
    lag = {"gas": None}  # config changes: the config owns its pneumatics
    return {"gas (v2)": {"gas": g}, "gas C x4": {"gas": fast},
            "lag 50 ms": {**lag, "valve_tau_s": 0.05}, "lag 5 ms": {**lag, "valve_tau_s": 0.005},
            "ideal": {**lag, "valve_tau_s": 0.0}}


def v2_config():
    """The Arm-v2 config (its registered defaults, ARM_V2_CHANGES)."""
    from hpam_robot.robots.arm import ARM_V2_CHANGES

    return ArmConfig(**ARM_V2_CHANGES)


def v2_main(quick: bool) -> int:
    """Arm-v2: tip error against the same model at dt 1e-5 s (Euler, the same curves) over
    timesteps and valves, with the stability guard's verdict; the guard's tally."""
    base = v2_config()
    tc = base.limit_timeconst_s or 2e-3
    table = base.force_lookup()
    curves = arm_curves(table, base)
    cmds = schedule(base.n_muscles)
    valves = v2_valves()
    if quick:
        valves = {k: valves[k] for k in ("gas (v2)", "lag 50 ms")}
    rest = np.array([0.0, 0.0, -base.length_m])
    print(f"== Arm-v2: tip error against the same model at dt {V2_REF_DT_S:g} s (Euler, default "
          f"curves; constraints' time constant {tc:g} s whatever dt); CPU = process time; "
          f"{DURATION_S:g} s of random commands held {HOLD_S:g} s (seed 3)")
    print(f"{'valve':16} {'dt s':>8} {'guard':>6} {'dt_max':>8} {'us/step':>8} {'CPU/sim s':>9} "
          f"{'trace err mm':>12} {'%':>6} {'hold-end %':>10}")
    rows = []
    alpha = base.implicit_stiffness or ISTIFF_ALPHA
    modes = {}
    for vname, vkw in valves.items():
        modes[vname] = {**vkw, "implicit_stiffness": 0.0}
        if base.with_(**vkw).gas is not None:  # the implicit stiffness needs the gas model
            modes[f"{vname} istiff"] = {**vkw, "implicit_stiffness": alpha}
    for vname, vkw in modes.items():
        def go(dt, vkw=vkw):
            cfg = base.with_(**vkw, timestep_s=dt, limit_timeconst_s=tc)
            arm = Arm(cfg, curves=curves, stability="off")
            t0 = time.process_time()
            tips, ok = tip_trace(arm, cmds)
            return tips, ok, time.process_time() - t0, arm.stability
        ref, ok, cpu, _ = go(V2_REF_DT_S)
        assert ok, f"the reference run failed ({vname})"
        exc = float(np.max(np.linalg.norm(ref - rest, axis=1)))
        per_hold = round(HOLD_S / SAMPLE_S)
        ends = slice(per_hold - 1, None, per_hold)
        for dt in V2_DTS:
            if 2 * dt > tc:
                print(f"{vname:16} {dt:8.2e} {'config':>6}  (limit_timeconst_s {tc:g} < 2 dt)")
                continue
            tips, ok, cpu, a = go(dt)
            err = float(np.max(np.linalg.norm(tips - ref, axis=1))) / exc if ok else np.inf
            end = float(np.max(np.linalg.norm(tips[ends] - ref[ends], axis=1))) / exc \
                if ok else np.inf
            rows.append((vname, dt, a, err))
            print(f"{vname:16} {dt:8.2e} {'ok' if a.ok else 'refuse':>6} {a.dt_max_s:8.2e} "
                  f"{cpu / DURATION_S * dt * 1e6:8.1f} {cpu / DURATION_S:9.3f} "
                  f"{1e3 * err * exc:12.3f} {100 * err:6.2f} {100 * end:10.2f}", flush=True)
    acc = [r for r in rows if r[2].ok]
    good_all = sum(r[3] <= V2_TOL for r in rows)
    print(f"\nguard: accepts {len(acc)} of {len(rows)}; within 2 %: "
          f"{sum(r[3] <= V2_TOL for r in acc)} of the {good_all} rows within 2 %; accepted "
          f"beyond 5 %: {sum(r[3] > V2_BAD for r in acc)}")
    for vname, dt, a, err in rows:
        if a.ok != (err <= V2_TOL):
            print(f"  {'accepted' if a.ok else 'refused'} at {100 * err:.2f} %: {vname} dt {dt:g} "
                  f"(limiting: {a.limiting.name}, dt / limit {dt / a.limiting.limit_s:.2f})")
    if base.timestep_s:
        for vname, dt, a, err in rows:
            default = "gas (v2) istiff" if base.implicit_stiffness else "gas (v2)"
            if dt == base.timestep_s and vname == default:
                print(f"Arm-v2 default dt {dt:g} s (gas): tip error {100 * err:.2f} % "
                      f"({'within' if err <= V2_TOL else 'BEYOND'} 2 %)")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer timesteps and integrators")
    ap.add_argument("--model", default="v2", choices=("v0", "v2"),
                    help="v0: the v0/v1 study (issue 11); v2: Arm-v2's grid and guard")
    ap.add_argument("--repeat", type=int, default=1, help="wall-time repeats (median)")
    ap.add_argument("--valve-tau", type=float, default=0.05,
                    help="valve time constant (s), 0: ideal valves (the reference uses it too)")
    args = ap.parse_args(argv)
    if args.model == "v2":
        return v2_main(args.quick)
    cfg = ArmConfig()
    table = cfg.force_lookup()
    t0 = time.perf_counter()
    curves = {name: arm_curves(table, cfg, res) for name, res in RESOLUTIONS.items()}
    print(f"(curves built in {time.perf_counter() - t0:.1f} s)")
    cmds = schedule(cfg.n_muscles)
    vt = args.valve_tau
    ref, ref_wall, ok = run(1e-5, "rk4", curves["fine"], cmds, vt)
    assert ok, "the reference run failed"
    rest = np.array([0.0, 0.0, -cfg.length_m])
    excursion = float(np.max(np.linalg.norm(ref - rest, axis=1)))
    print(f"valve time constant {vt:g} s; reference: dt 1e-5 s, rk4, fine curves; tip excursion {1e3 * excursion:.1f} mm, "
          f"{ref_wall:.1f} s wall")
    dts = [5e-5, 1e-4, 2.5e-4, 5e-4] if args.quick else [2e-5, 5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3]
    integs = ["euler", "rk4"] if args.quick else list(INTEGRATORS)
    rows = []
    check, _, _ = run(5e-6, "rk4", curves["fine"], cmds, vt)
    e = float(np.max(np.linalg.norm(check - ref, axis=1)))
    print(f"reference's own error (against dt 5e-6 s): {1e3 * e:.4f} mm "
          f"({100 * e / excursion:.3f} %)")
    for dt in dts:
        for integ in integs:
            for res in RESOLUTIONS:
                if res != "default" and integ != "euler" and args.quick:
                    continue
                walls = []
                for _ in range(max(1, args.repeat)):
                    tips, wall, ok = run(dt, integ, curves[res], cmds, vt)
                    walls.append(wall)
                err = float(np.max(np.linalg.norm(tips - ref, axis=1))) if ok else np.inf
                rows.append((dt, integ, res, float(np.median(walls)), err, ok))
    base = next(r for r in rows if r[:3] == DEFAULT)
    order = sorted(rows, key=lambda r: r[3])
    best = np.inf
    front = set()
    for r in order:
        if r[4] < best:
            best = r[4]
            front.add(r[:3])
    print(f"\n{'dt (s)':>8} {'integrator':>12} {'curves':>8} {'wall (s)':>9} {'x default':>10} "
          f"{'steps/s':>9} {'err (mm)':>9} {'err (%)':>8} {'frontier':>9}")
    for r in sorted(rows, key=lambda r: (r[0], r[1], r[2])):
        dt, integ, res, wall, err, ok = r
        steps = DURATION_S / dt / wall
        es = f"{1e3 * err:9.3f} {100 * err / excursion:8.2f}" if ok else f"{'unstable':>9} {'-':>8}"
        mark = "*" if r[:3] in front else ""
        note = "  <- today's default" if r[:3] == DEFAULT else ""
        print(f"{dt:8.1e} {integ:>12} {res:>8} {wall:9.3f} {base[3] / wall:10.2f} {steps:9.0f} "
              f"{es} {mark:>9}{note}")
    within = [r for r in rows if r[5] and r[4] <= 0.02 * excursion]
    if within:
        pick = min(within, key=lambda r: r[3])
        print(f"\nfastest within 2 % of the reference: dt {pick[0]:g} s, {pick[1]}, {pick[2]} "
              f"curves: {pick[3]:.3f} s wall, {base[3] / pick[3]:.2f} x today's default speed, "
              f"error {100 * pick[4] / excursion:.2f} %")
    print("(frontier *: no faster configuration has a smaller error; "
          "'x default': wall time of today's default / this one's)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
