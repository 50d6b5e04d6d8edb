"""Reaching with hpam/Arm-v2: CEM over constant pressure commands for one target, on a vector env.

A reachable target is drawn by the env itself (``target_sampling="reachable"``: random pressures,
settled). The policy is a constant action (one pressure per muscle, held all episode); the
cross-entropy method searches it in numpy, evaluating ``--population`` candidates per generation
in parallel episodes of a ``gymnasium.vector`` env, every episode on the same target (passed as
``reset(options={"target_m": ...})``). Prints the return and the final tip distance of the vented
arm (action -1), of the best of the first generation's random guesses, and of the search.

    .venv/bin/python examples/arm_env_reach.py [--segments 2] [--generations 8]
        [--population 16] [--envs 4] [--seconds 1] [--seed 0] [--sync]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import gymnasium as gym
import numpy as np

import hpam_robot  # noqa: F401  (registers hpam/Arm-v2)
from hpam_robot.envs.arm_v0 import DEFAULT_CONTROL_PERIOD_S


def evaluate(venv, actions: np.ndarray, target, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Returns and final tip distances (m) of constant ``actions`` (rows), batch by batch."""
    k = venv.num_envs
    rets, dists = [], []
    for s in range(0, len(actions), k):
        a = actions[s:s + k]
        m = len(a)
        a = np.concatenate([a, np.repeat(a[-1:], k - m, axis=0)]).astype(np.float32)
        venv.reset(seed=seed, options={"target_m": target})
        ret, alive, dist = np.zeros(k), np.ones(k, dtype=bool), np.full(k, np.nan)
        while alive.any():
            _, r, term, trunc, info = venv.step(a)
            ret += np.where(alive, r, 0.0)
            dist = np.where(alive, info["distance_m"], dist)
            alive &= ~(term | trunc)
        rets.extend(ret[:m])
        dists.extend(dist[:m])
    return np.array(rets), np.array(dists)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--segments", type=int, default=2)
    ap.add_argument("--generations", type=int, default=10)
    ap.add_argument("--population", type=int, default=16)
    ap.add_argument("--elite", type=int, default=4)
    ap.add_argument("--envs", type=int, default=4)
    ap.add_argument("--seconds", type=float, default=1.0, help="episode length (simulated s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sync", action="store_true", help="SyncVectorEnv instead of Async")
    args = ap.parse_args(argv)
    kw = {"n_segments": args.segments,
          "max_episode_steps": round(args.seconds / DEFAULT_CONTROL_PERIOD_S)}
    probe = gym.make("hpam/Arm-v2", **kw)
    _, info = probe.reset(seed=args.seed)
    target = info["target_m"]
    n = probe.action_space.shape[0]
    probe.close()
    cls = gym.vector.SyncVectorEnv if args.sync else gym.vector.AsyncVectorEnv
    venv = cls([lambda: gym.make("hpam/Arm-v2", **kw)] * args.envs)
    rng = np.random.default_rng(args.seed)
    mean, std = np.full(n, -0.7), np.full(n, 0.6)  # start near vented: targets are sparse
    best = (-np.inf, None, None)
    first = None
    t0 = time.perf_counter()
    print(f"Arm-v2, {args.segments} segments ({n} muscles), target "
          f"{np.round(1000 * target, 1)} mm, {args.seconds:g} s episodes")
    print(f"{'gen':>3} {'best return':>12} {'mean return':>12} {'best final distance':>20}")
    try:
        for gen in range(args.generations):
            xs = np.clip(mean + std * rng.standard_normal((args.population, n)), -1, 1)
            xs[0] = np.clip(mean, -1, 1)
            r, d = evaluate(venv, xs, target, args.seed)
            i = int(np.argmax(r))
            if gen == 0:
                first = (r[1:].max(), d[1:][np.argmax(r[1:])])
            if r[i] > best[0]:
                best = (r[i], xs[i].copy(), d[i])
            el = xs[np.argsort(r)[::-1][:args.elite]]
            mean, std = el.mean(axis=0), np.maximum(el.std(axis=0), 0.02)
            print(f"{gen:>3} {r[i]:12.2f} {r.mean():12.2f} {1000 * d[i]:17.2f} mm")
        vent_r, vent_d = evaluate(venv, -np.ones((1, n)), target, args.seed)
    finally:
        venv.close()
    print(f"search: {args.generations * args.population} episodes in "
          f"{time.perf_counter() - t0:.0f} s")
    print(f"{'policy':34} {'return':>10} {'final distance':>15}")
    print(f"{'vented (action -1)':34} {vent_r[0]:10.2f} {1000 * vent_d[0]:12.2f} mm")
    print(f"{'best random guess (generation 0)':34} {first[0]:10.2f} {1000 * first[1]:12.2f} mm")
    print(f"{'CEM, constant pressures':34} {best[0]:10.2f} {1000 * best[2]:12.2f} mm")
    p = 0.5 * (best[1] + 1.0) * 50.0
    print("CEM pressures (kPa, at p_max 50):", np.round(p, 1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
