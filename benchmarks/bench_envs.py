"""Environment benchmarks: steps/s of hpam/Worm-v0/v2 and hpam/Arm-v0/v2, single and vectorised
(Sync/Async), against bare physics of the same model; and the gait search's return against the
hand-made baseline (examples/worm_search.py).

Run: ``.venv/bin/python benchmarks/bench_envs.py [--quick] [--no-search]`` (``make bench`` runs
it). Prints plain-text tables. Throughput depends on the machine's load: the shared figures are
for comparison within one run, not absolute.

Columns of the throughput table: env steps/s (one env step = one control period =
``frame_skip`` physics steps), the same in physics steps/s, and the ratio to ``mj_step`` of the
env's own model with the controls held (the muscles run inside it, in the engine plugin; the
env's observation/reward/termination work is the overhead). The in-engine muscles against bare
physics without them: bench_engine.py; native vector envs: bench_batch.py. Issue 22's final
table (v2 beside v1, one env and the native vector env, mj_step beside MuJoCo's humanoid), on a
quiet machine: ``.venv/bin/python benchmarks/bench_batch.py --v2 --idle-table``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "examples"))

import hpam_robot  # noqa: F401

CASES = {
    "hpam/Worm-v0": {},  # defaults: 6 muscles, frame_skip 200
    "hpam/Worm-v2": {},  # dt 2.5e-4 s: frame_skip 80 (issue 22)
    "hpam/Arm-v0": {},  # defaults: 4 segments (12 muscles), frame_skip 200
    "hpam/Arm-v2": {},  # dt 5e-4 s: frame_skip 40
}


def bare_physics(env_id: str, kwargs: dict, n_steps: int) -> float:
    """mj_step/s of the env's model (in-engine muscles) with the controls held, no env."""
    env = gym.make(env_id, **kwargs)
    u = env.unwrapped
    env.reset(seed=0)
    u.bank.set_command(np.full(u.bank.n, 0.5 * u.p_kpa_max))
    u.bank.step(u.frame_skip)  # some contraction, forces in ctrl
    m, d = u.model, u.data
    t0 = time.perf_counter()
    for _ in range(n_steps):
        mujoco.mj_step(m, d)
    rate = n_steps / (time.perf_counter() - t0)
    env.close()
    return rate


def bank_physics(env_id: str, kwargs: dict, n_steps: int) -> float:
    """Physics steps/s through the robot's bank (``bank.step``: mj_step with the in-engine
    muscles), no env."""
    env = gym.make(env_id, **kwargs)
    u = env.unwrapped
    env.reset(seed=0)
    u.bank.set_command(np.full(u.bank.n, 0.5 * u.p_kpa_max))
    t0 = time.perf_counter()
    u.bank.step(n_steps)
    rate = n_steps / (time.perf_counter() - t0)
    env.close()
    return rate


def single_env(env_id: str, kwargs: dict, n_steps: int) -> float:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.action_space.seed(0)
    acts = [env.action_space.sample() for _ in range(n_steps)]
    t0 = time.perf_counter()
    for a in acts:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    rate = n_steps / (time.perf_counter() - t0)
    env.close()
    return rate


def vector_env(env_id: str, kwargs: dict, n_envs: int, n_steps: int, cls) -> float:
    venv = cls([lambda: gym.make(env_id, **kwargs)] * n_envs)
    venv.reset(seed=0)
    venv.action_space.seed(0)
    venv.step(venv.action_space.sample())  # workers warm
    acts = [venv.action_space.sample() for _ in range(n_steps)]
    t0 = time.perf_counter()
    for a in acts:
        venv.step(a)
    rate = n_envs * n_steps / (time.perf_counter() - t0)
    venv.close()
    return rate


def throughput(quick: bool) -> None:
    print(f"\n== Throughput (os.cpu_count() = {os.cpu_count()}; machine shared, load-dependent)")
    hdr = f"{'env':14} {'mode':22} {'env steps/s':>12} {'physics steps/s':>16} {'vs bare':>8}"
    print(hdr)
    print("-" * len(hdr))
    k_steps = 40 if quick else 150
    for env_id, kw in CASES.items():
        probe = gym.make(env_id, **kw).unwrapped
        fs = probe.frame_skip
        probe.close()
        bare = bare_physics(env_id, kw, 20 * k_steps * 10)
        rows = [("bare mj_step", bare / fs), ("muscle bank, no env", bank_physics(
            env_id, kw, 20 * k_steps * 10) / fs), ("single env", single_env(env_id, kw, k_steps))]
        for n_envs in (2, 4):
            rows.append((f"SyncVectorEnv x {n_envs}",
                         vector_env(env_id, kw, n_envs, k_steps // n_envs,
                                    gym.vector.SyncVectorEnv)))
            rows.append((f"AsyncVectorEnv x {n_envs}",
                         vector_env(env_id, kw, n_envs, k_steps // n_envs,
                                    gym.vector.AsyncVectorEnv)))
        for name, rate in rows:
            print(f"{env_id[5:]:14} {name:22} {rate:12.1f} {rate * fs:16.0f} "
                  f"{rate * fs / bare:8.2f}")
        print(f"{'':14} (frame_skip {fs}: one env step = {fs} physics steps)")


def search(quick: bool) -> None:
    from worm_search import search_vs_baseline

    gens, pop = (2, 4) if quick else (5, 8)
    print(f"\n== Gait search (CEM, {gens} generations x {pop}, AsyncVectorEnv x 4, Worm-v0 "
          f"6 segments, 4 s episodes) vs the hand-made baseline")
    res = search_vs_baseline(generations=gens, population=pop, elite=max(2, 3 * pop // 8),
                             n_envs=4, log=lambda *a: None)
    g = res["best_gait"]
    print(f"{'policy':44} {'return seed 0':>14} {'held-out mean':>14} {'glide mm':>9}")
    print(f"{'baseline (T 1 s, lag 1/6, duty 1/3, 50 kPa)':44} {res['baseline_return']:14.2f} "
          f"{res['baseline_held_out']:14.2f} {res['baseline_glide_mm']:9.1f}")
    name = (f"search (T {g.period_s:.2f} s, lag {g.phase_lag:.3f}, duty {g.duty:.2f}, "
            f"{g.pressure_kpa:.0f} kPa)")
    print(f"{name:44} {res['search_return']:14.2f} {res['search_held_out']:14.2f} "
          f"{res['search_glide_mm']:9.1f}")
    print(f"({res['episodes']} search episodes in {res['search_s']:.0f} s; glide: distance "
          f"covered with no muscle touching the wall)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer steps, a shorter search")
    ap.add_argument("--no-search", action="store_true", help="throughput only")
    args = ap.parse_args(argv)
    throughput(args.quick)
    if not args.no_search:
        search(args.quick)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
