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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=5, help="alternating repetitions")
    ap.add_argument("--world-steps", type=int, default=5120,
                    help="physics steps per batch call, over all worlds")
    ap.add_argument("--env-steps", type=int, default=64, help="env steps per timing of one env")
    ap.add_argument("--quick", action="store_true", help="3 repetitions, shorter runs")
    args = ap.parse_args()
    reps = 3 if args.quick else args.reps
    batch_table(reps, args.world_steps // (4 if args.quick else 1))
    env_table(args.env_steps // (4 if args.quick else 1), reps)


if __name__ == "__main__":
    main()
