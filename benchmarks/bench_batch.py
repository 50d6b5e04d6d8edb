"""Batched worlds: ``mujoco.batch.Batch`` stepping many in-engine worms and arms on threads, and
the native vector envs against Gymnasium's AsyncVectorEnv and one env.

Table 1: physics steps/s (all worlds together) for nsim = 1, 8, 64, 256 worlds and 1, 2 threads,
random pressure commands, median of ``--reps`` alternating repetitions; "x1" is the speed-up
over 1 thread at the same nsim; "loop" says whether every world's final state is bit-identical
to stepping that world alone with ``mj_step``.

Table 2: env steps/s (all envs together) of ``hpam/Worm-v0`` and ``hpam/Arm-v0``: the native
vector env (64 envs, 1 and 2 threads), ``gymnasium.vector.AsyncVectorEnv`` (2 worker
processes, one env each) and one env, random actions, the same run; "bound" is the physics
alone on the same trajectory (a fresh Batch replaying the native 2-thread env's recorded states
and controls, frame_skip steps per env step, on 1 and 2 threads; "2 x t1": twice the 1-thread
figure, the two-core bound) and "of 2 x t1" the native 2-thread env's share
of the two-core bound.

The load average is printed with each table: the machine may be shared, so compare ratios.
Run: ``.venv/bin/python benchmarks/bench_batch.py [--reps R] [--env-steps N] [--quick]``.

Issue 22's table (``--v2``): Worm-v1/v2 and Arm-v1/v2 at their registered defaults (the
timestep and control period are read from each env's config, never assumed here), one env and
the native vector env of 64 envs (its default threads: every core), beside each model's
``mj_step`` per core and MuJoCo's humanoid (Gymnasium's ``humanoid.xml`` asset) in the same
process. On a quiet machine, the final figures in one run of about two minutes:

    .venv/bin/python benchmarks/bench_batch.py --v2 --idle-table

(wall-clock env steps/s judged against the targets: Worm-v2 one env >= 500, native >= 2000,
Arm-v2 native >= 5000; it prints the load average first and says when the machine is not quiet).
``--v2`` alone adds the worm's mj_step profile and judges on CPU time (a loaded machine).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import gymnasium
import mujoco
import mujoco.batch
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import hpam_robot  # noqa: F401  registers the envs and the plugin
from hpam_robot.robots.arm import Arm
from hpam_robot.robots.worm import Worm

STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def _load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def batch_table(reps: int, world_steps: int) -> None:
    print(f"== Batch: physics steps/s of nsim worlds on 1 and 2 threads (median of {reps}), "
          f"{_load()}, {os.cpu_count()} CPUs")
    print(f"{'robot':6} {'nsim':>5} {'nstep':>6} {'1 thread':>11} {'2 threads':>11} {'x1':>6} "
          f"{'loop':>6}")
    for name, cls in (("worm", Worm), ("arm", Arm)):
        robot = cls()
        m, mus = robot.model, robot.bank.actuator_ids
        for nsim in (1, 8, 64, 256):
            nstep = max(10, world_steps // nsim)
            rng = np.random.default_rng(nsim)
            u = rng.uniform(0.0, robot.p_kpa_max, (nsim, mus.size))
            batches = {t: mujoco.batch.Batch(m, nsim, t) for t in (1, 2)}
            times = {1: [], 2: []}
            for _ in range(reps):
                for t, b in batches.items():
                    b.reset()
                    b.bind("ctrl")[:, mus] = u
                    t0 = time.perf_counter()
                    b.step(nstep=nstep)
                    times[t].append(time.perf_counter() - t0)
            rates = {t: nsim * nstep / float(np.median(v)) for t, v in times.items()}
            same = True
            for i in range(nsim):  # the 2-thread batch against each world alone
                d = mujoco.MjData(m)
                d.ctrl[mus] = u[i]
                mujoco.mj_step(m, d, nstep)
                row = np.empty(mujoco.mj_stateSize(m, STATE))
                mujoco.mj_getState(m, d, row, STATE)
                same &= bool(np.array_equal(batches[2].state[i], row))
            print(f"{name:6} {nsim:5d} {nstep:6d} {rates[1]:11.0f} {rates[2]:11.0f} "
                  f"{rates[2] / rates[1]:6.2f} {same!s:>6}")
    print(f"({_load()} at the end; target at nsim = 64: 2 threads >= 1.8 x 1 thread)")


def _env_rate(env, n_steps: int, num: int, rng) -> float:
    env.reset(seed=0)
    a = rng.uniform(-1, 1, (n_steps,) + env.action_space.shape).astype(np.float32)
    t0 = time.perf_counter()
    for k in range(n_steps):
        env.step(a[k])
    return num * n_steps / (time.perf_counter() - t0)


def _env_rates(env, n_steps: int, num: int, rng) -> tuple[float, float]:
    """(env steps per wall second, env steps per CPU second of this process: all its threads)."""
    env.reset(seed=0)
    a = rng.uniform(-1, 1, (n_steps,) + env.action_space.shape).astype(np.float32)
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(n_steps):
        env.step(a[k])
    return num * n_steps / (time.perf_counter() - t0), num * n_steps / (time.process_time() - c0)


class _Recording:
    """Stands in for a native vector env's Batch: forwards every call and keeps, for each
    physics call of the env's step, the worlds' state and controls before it (the trajectory)."""

    def __init__(self, batch) -> None:
        self._batch, self.calls = batch, []

    def step(self, ids, nstep):
        self.calls.append((list(ids), self._batch.state.copy(), self._batch.bind("ctrl").copy()))
        return self._batch.step(ids, nstep=nstep)

    def __getattr__(self, name):
        return getattr(self._batch, name)


def _replay_rate(model, calls, nstep: int, nthread: int) -> float:
    """Env steps/s of bare physics on the recorded trajectory: each call's states and controls
    set, then ``nstep`` physics steps timed (nothing else)."""
    b = mujoco.batch.Batch(model, len(calls[0][1]), nthread)
    state, ctrl, spent, n = b.state, b.bind("ctrl"), 0.0, 0
    for ids, s, c in calls:
        state[:] = s
        ctrl[:] = c
        t0 = time.perf_counter()
        b.step(ids, nstep=nstep)
        spent += time.perf_counter() - t0
        n += len(ids)
    return n / spent


def env_table(env_steps: int, reps: int) -> None:
    print(f"\n== Env steps/s: native vector env (64 envs) vs AsyncVectorEnv (2 workers) vs one "
          f"env, median of {reps}, {_load()}")
    print("'bound': bare mujoco.batch physics replaying the native env's own trajectory (its "
          "states and controls at every env step), on 1 and 2 threads")
    print(f"{'env':13} {'one env':>9} {'async x2':>9} {'native t1':>10} {'native t2':>10} "
          f"{'bound t1':>9} {'bound t2':>9} {'2 x t1':>9} {'of 2 x t1':>9}")
    for env_id in ("hpam/Worm-v0", "hpam/Arm-v0"):
        rng = np.random.default_rng(0)
        single = gymnasium.make(env_id)
        asyn = gymnasium.vector.AsyncVectorEnv([lambda e=env_id: gymnasium.make(e)] * 2)
        native = {t: gymnasium.make_vec(env_id, num_envs=64,
                                        vectorization_mode="vector_entry_point", num_threads=t)
                  for t in (1, 2)}
        rates: dict[str, list] = {k: [] for k in ("one", "async", "t1", "t2", "b1", "b2")}
        fs = native[2].frame_skip
        model = native[2].envs[0].model
        n_native = max(4, env_steps // 8)
        for _ in range(reps):
            rates["one"].append(_env_rate(single, env_steps, 1, rng))
            rates["async"].append(_env_rate(asyn, env_steps, 2, rng))
            rec = None
            for t in (1, 2):
                if t == 2:  # record the 2-thread run's trajectory (its cost is outside the bound)
                    rec = native[t].unwrapped.batch = _Recording(native[t].unwrapped.batch)
                rates[f"t{t}"].append(_env_rate(native[t], n_native, 64, rng))
            native[2].unwrapped.batch = rec._batch
            for t in (1, 2):
                rates[f"b{t}"].append(_replay_rate(model, rec.calls, fs, t))
        r = {k: float(np.median(v)) for k, v in rates.items()}
        print(f"{env_id:13} {r['one']:9.1f} {r['async']:9.1f} {r['t1']:10.1f} {r['t2']:10.1f} "
              f"{r['b1']:9.1f} {r['b2']:9.1f} {2 * r['b1']:9.1f} {r['t2'] / (2 * r['b1']):9.2f}")
        single.close()
        asyn.close()
        for v in native.values():
            v.close()
    print(f"({_load()} at the end; env steps/s summed over the envs; target: native Worm-v0 "
          f">= 0.9 of twice the one-core bound)")


V2_IDS = ("hpam/Worm-v1", "hpam/Worm-v2", "hpam/Arm-v1", "hpam/Arm-v2")
V2_TARGETS = {"hpam/Worm-v2": (500.0, 2000.0), "hpam/Arm-v2": (None, 5000.0)}
"""Issue 22's targets, env steps/s: (one env, native vector env of 64 envs)."""


def humanoid_model() -> mujoco.MjModel:
    """MuJoCo's humanoid as shipped with the installed Gymnasium wheel (read in place)."""
    path = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "humanoid.xml"
    return mujoco.MjModel.from_xml_path(str(path))


def _mj_rate(m, d, seconds: float) -> float:
    """mj_step per CPU second (``time.process_time``: the CPU this process got, so the shared
    machine's load moves it less than wall time) over about ``seconds`` of CPU."""
    n, t0 = 0, time.process_time()
    while time.process_time() - t0 < seconds:
        for _ in range(200):
            mujoco.mj_step(m, d)
        n += 200
    return n / (time.process_time() - t0)


TIMERS = ("STEP", "POS_COLLISION", "COL_BROAD", "COL_NARROW", "POS_MAKE", "CONSTRAINT",
          "POS_KINEMATICS", "ACTUATION")


def profile_table(seconds: float = 1.0) -> None:
    """Where a worm's mj_step goes (MuJoCo's own timers, ``data.timer``, microseconds per step)
    on the hand-made wave: Worm-v1, Worm-v1 with the pads on explicit planes, Worm-v2; and the
    constraint solver's mean iterations. MuJoCo's timers are wall-clock: on a loaded machine a
    preemption lands in whichever phase was running (run it quiet, or read the ratios)."""
    from hpam_robot.control.gait import TravellingWave
    from hpam_robot.envs.worm_v2 import v2_config
    from hpam_robot.robots.worm import WormConfig

    v1 = WormConfig(n_pads=2)
    cases = {"Worm-v1 (boxes)": v1, "Worm-v1, planes": v1.with_(wall_contact="planes"),
             "Worm-v2": v2_config()}
    print(f"\n== Worm mj_step profile (MuJoCo timers, us per step, {seconds:g} s of the hand-made "
          f"wave; {_load()})")
    print(f"{'model':18} {'dt s':>8} " + " ".join(f"{t.lower()[:11]:>11}" for t in TIMERS)
          + f" {'solver it':>9}")
    g = TravellingWave()
    for name, cfg in cases.items():
        w = Worm(cfg)
        w.reset()
        nsub, its = round(0.01 / cfg.timestep_s), []
        for i in range(round(seconds / 0.01)):
            w.set_pressures(g.command_kpa(i * 0.01, w.n))
            w.step(nsub)
            its.append(w.data.solver_niter[0])
        t = {k: w.data.timer[getattr(mujoco.mjtTimer, f"mjTIMER_{k}")] for k in TIMERS}
        print(f"{name:18} {cfg.timestep_s:8.1e} " + " ".join(
            f"{1e6 * t[k].duration / max(1, t[k].number):11.1f}" for k in TIMERS)
            + f" {np.mean(its):9.2f}")


def v2_table(env_steps: int, reps: int, idle: bool = False) -> None:
    """Issue 22: the v2 scenes beside v1, in one process: one env and the native vector env (64
    envs, its default thread count: every core) in env steps/s, and each model's mj_step per
    core beside MuJoCo's humanoid (Gymnasium's asset), alternating, median of ``reps``.
    ``idle``: the final table of a quiet machine, targets judged on the wall-clock figures
    (else on the CPU figures, which a shared machine's load moves less)."""
    load = os.getloadavg()[0]
    print(f"\n== v2 throughput (issue 22): env steps/s, median of {reps}, {_load()} at the "
          f"start, {os.cpu_count()} CPUs")
    if idle:
        quiet = load < 0.5
        print(f"(--idle-table: targets judged on the wall figures; the machine is "
              f"{'quiet' if quiet else 'NOT quiet: these figures are loaded ones'})")
    else:
        print("(a shared machine: a loaded figure; compare the ratios)")
    print("wall: env steps per wall second (what the load leaves us); CPU: per CPU second of "
          "this process (one env: one core's worth; native: over its threads, so x 2 cores is "
          "its quiet-machine estimate); targets judged on the "
          f"{'wall' if idle else 'CPU'} figures")
    if idle:
        print("pipe4: the native env with pipeline=4 (physics of the next chunk of worlds beside "
              "the env code of the last; hpam_robot.envs.vector), wall")
    print(f"{'env':13} {'dt s':>8} {'skip':>5} {'one wall':>9} {'one CPU':>9} {'nat wall':>9} "
          f"{'nat CPU':>9} {'nat x2':>8}" + (f" {'pipe4':>8}" if idle else "")
          + f" {'one: target':>13} {'native: target':>15}")
    rng = np.random.default_rng(0)
    models = {}
    for env_id in V2_IDS:
        if env_id not in gymnasium.registry:
            print(f"{env_id:13} (not registered)")
            continue
        one = gymnasium.make(env_id)
        native = gymnasium.make_vec(env_id, num_envs=64, vectorization_mode="vector_entry_point")
        piped = gymnasium.make_vec(env_id, num_envs=64, vectorization_mode="vector_entry_point",
                                   pipeline=4) if idle else None
        r1, r64, rp = [], [], []
        for _ in range(reps):
            r1.append(_env_rates(one, env_steps, 1, rng))
            r64.append(_env_rates(native, max(4, env_steps // 8), 64, rng))
            if piped is not None:
                rp.append(_env_rates(piped, max(4, env_steps // 8), 64, rng)[0])
        u = one.unwrapped
        models[env_id] = (u.model, u.bank)
        t_one, t_nat = V2_TARGETS.get(env_id, (None, None))
        (aw, ac), (bw, bc) = np.median(r1, axis=0), np.median(r64, axis=0)
        b2 = 2.0 * bc
        one_fig, nat_fig = (aw, bw) if idle else (ac, b2)
        tgt1 = "" if t_one is None else f">= {t_one:g}: {'yes' if one_fig >= t_one else 'NO'}"
        tgt2 = "" if t_nat is None else f">= {t_nat:g}: {'yes' if nat_fig >= t_nat else 'NO'}"
        pipe = f" {float(np.median(rp)):8.1f}" if idle else ""
        print(f"{env_id:13} {u.model.opt.timestep:8.1e} {u.frame_skip:5d} {aw:9.1f} {ac:9.1f} "
              f"{bw:9.1f} {bc:9.1f} {b2:8.1f}{pipe} {tgt1:>13} {tgt2:>15}", flush=True)
        one.close()
        native.close()
        if piped is not None:
            piped.close()
    print(f"\nmj_step per CPU second (one thread, in this process, alternating; {_load()}); "
          "the humanoid as shipped (its own options: "
          "solver, iterations, timestep), from its initial pose")
    hum = humanoid_model()
    hd = mujoco.MjData(hum)
    hum2 = humanoid_model()  # MuJoCo's defaults, as in its own humanoid benchmark
    hum2.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    hum2.opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    hum2.opt.iterations = 100
    hd2 = mujoco.MjData(hum2)
    rates: dict[str, list] = {"humanoid": [], "humanoid2": []}
    for env_id, (m, bank) in models.items():
        rates[env_id] = []
    datas = {}
    for env_id, (m, bank) in models.items():
        d = mujoco.MjData(m)
        d.ctrl[bank.actuator_ids] = 0.5 * bank.curves.p_kpa_max  # muscles working
        datas[env_id] = d
    for _ in range(reps):
        rates["humanoid"].append(_mj_rate(hum, hd, 0.3))
        rates["humanoid2"].append(_mj_rate(hum2, hd2, 0.3))
        for env_id, (m, _) in models.items():
            rates[env_id].append(_mj_rate(m, datas[env_id], 0.3))
    h = float(np.median(rates["humanoid"]))
    print(f"{'model':13} {'steps/s':>10} {'us/step':>8} {'vs humanoid':>12} {'sim s per CPU s':>16}")
    print(f"{'humanoid':13} {h:10.0f} {1e6 / h:8.1f} {1.0:12.2f} {h * hum.opt.timestep:16.1f}"
          "  (as shipped: RK4, PGS, 50 iterations)")
    h2 = float(np.median(rates["humanoid2"]))
    print(f"{'humanoid':13} {h2:10.0f} {1e6 / h2:8.1f} {h2 / h:12.2f} "
          f"{h2 * hum2.opt.timestep:16.1f}  (Euler, Newton: MuJoCo's defaults)")
    for env_id, (m, _) in models.items():
        r = float(np.median(rates[env_id]))
        print(f"{env_id[5:]:13} {r:10.0f} {1e6 / r:8.1f} {r / h:12.2f} "
              f"{r * m.opt.timestep:16.1f}")
    print(f"({_load()} at the end)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=5, help="alternating repetitions")
    ap.add_argument("--world-steps", type=int, default=5120,
                    help="physics steps per batch call, over all worlds")
    ap.add_argument("--env-steps", type=int, default=64, help="env steps per timing of one env")
    ap.add_argument("--quick", action="store_true", help="3 repetitions, shorter runs")
    ap.add_argument("--v2", action="store_true", help="only the issue-22 table (v2 beside v1)")
    ap.add_argument("--idle-table", action="store_true",
                    help="with --v2: the final table on a quiet machine (wall-clock targets, "
                         "no profile; about two minutes)")
    args = ap.parse_args()
    reps = 3 if args.quick else args.reps
    if args.v2 and args.idle_table:
        v2_table(args.env_steps, 3, idle=True)
        return
    if args.v2:
        profile_table(0.5 if args.quick else 2.0)
        v2_table(args.env_steps // (2 if args.quick else 1), reps)
        return
    batch_table(reps, args.world_steps // (4 if args.quick else 1))
    env_table(args.env_steps // (4 if args.quick else 1), reps)


if __name__ == "__main__":
    main()
