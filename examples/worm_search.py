"""Black-box search for a better worm gait: the cross-entropy method (CEM), in numpy, on a
``gymnasium.vector`` env of hpam/Worm-v0.

The policy family is the open-loop travelling wave of :mod:`hpam_robot.control.gait` with four
parameters: period T (s, searched in log T over [0.25, 4]), phase lag (cycles, [0, 0.5]), duty
([0.05, 0.95]) and pressure (a fraction of p_max, [0.1, 1]). CEM starts from a Gaussian centred
on the hand-made baseline (``examples/worm_baseline.py``: T = 1 s, lag 1/6, duty 1/3, full
pressure); each generation evaluates ``--population`` gaits (the current mean among them) in
parallel episodes of the vector env, all on the same reset seed (common random numbers, so the
objective is deterministic), and refits the Gaussian to the ``--elite`` best. The best gait found
and the baseline are then evaluated again on held-out seeds. Prints a table per generation and
both returns.

    .venv/bin/python examples/worm_search.py [--generations 5] [--population 8] [--elite 3]
        [--envs 4] [--sync] [--seconds 4] [--segments 6] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import gymnasium as gym
import numpy as np
from worm_baseline import BASELINE, gait_action

import hpam_robot  # noqa: F401  (registers hpam/Worm-v0)
from hpam_robot.control.gait import TravellingWave
from hpam_robot.envs.worm_v0 import DEFAULT_CONTROL_PERIOD_S

NAMES = ("period_s", "phase_lag", "duty", "pressure_frac")
LO = np.array([math.log(0.25), 0.0, 0.05, 0.1])
HI = np.array([math.log(4.0), 0.5, 0.95, 1.0])


def to_gait(x: np.ndarray, p_kpa_max: float) -> TravellingWave:
    x = np.clip(x, LO, HI)
    return TravellingWave(period_s=math.exp(x[0]), phase_lag=x[1], duty=x[2],
                          pressure_kpa=x[3] * p_kpa_max)


def to_params(g: TravellingWave, p_kpa_max: float) -> np.ndarray:
    return np.array([math.log(g.period_s), g.phase_lag, g.duty, g.pressure_kpa / p_kpa_max])


def make_vec(n_envs: int, sync: bool, **env_kwargs) -> gym.vector.VectorEnv:
    fns = [lambda: gym.make("hpam/Worm-v0", **env_kwargs)] * n_envs
    return (gym.vector.SyncVectorEnv if sync else gym.vector.AsyncVectorEnv)(fns)


def evaluate(venv: gym.vector.VectorEnv, gaits: list, seeds: list[int], *,
             with_glide: bool = False):
    """Episode returns of ``gaits[i]`` reset with ``seeds[i]``, run in batches of num_envs.

    With ``with_glide``, also the distance (mm) covered in steps during which no muscle touched
    the wall (wall force < 1 N on every muscle at the start and the end of the step): motion
    that no anchor explains."""
    k = venv.num_envs
    n = venv.get_attr("n")[0]
    pmax = venv.get_attr("p_kpa_max")[0]
    out, glide = [], []
    for s in range(0, len(gaits), k):
        g = list(gaits[s:s + k])
        sd = list(seeds[s:s + k])
        m = len(g)
        g += [g[-1]] * (k - m)  # pad the last batch
        sd += [sd[-1]] * (k - m)
        _, info = venv.reset(seed=sd)
        t = info["time_s"]
        ret, gl = np.zeros(k), np.zeros(k)
        alive = np.ones(k, dtype=bool)
        free = np.ones(k, dtype=bool)  # no wall contact at the start of the step
        while alive.any():  # every episode ends: terminated, or truncated by the TimeLimit
            a = np.stack([gait_action(gi, ti, n, pmax) for gi, ti in zip(g, t)])
            _, r, term, trunc, info = venv.step(a)
            ret += np.where(alive, r, 0.0)
            free_now = info["wall_force_n"].max(axis=1) < 1.0
            gl += np.where(alive & free & free_now, np.abs(info["x_velocity_m_s"]) * 1e3, 0.0)
            free = free_now
            alive &= ~(term | trunc)
            t = info["time_s"]
        out.extend(ret[:m])
        glide.extend(gl[:m] * venv.get_attr("dt")[0])
    return (np.array(out), np.array(glide)) if with_glide else np.array(out)


def cem(venv, *, generations: int, population: int, elite: int, seed: int, log=print) -> dict:
    """CEM over the gait parameters; returns the best gait, its return and the history."""
    pmax = venv.get_attr("p_kpa_max")[0]
    rng = np.random.default_rng(seed)
    mean = to_params(BASELINE, pmax)
    std = np.array([0.5, 0.12, 0.2, 0.3])
    floor = 0.02 * (HI - LO)
    best_x, best_r, history, n_episodes = mean.copy(), -np.inf, [], 0
    log(f"{'gen':>3} {'best':>8} {'mean':>8} {'elite':>8} | " + " ".join(f"{s:>13}" for s in NAMES)
        + "  (mean of the refitted Gaussian)")
    for gen in range(generations):
        xs = np.clip(mean + std * rng.standard_normal((population, 4)), LO, HI)
        xs[0] = np.clip(mean, LO, HI)  # the current mean is always evaluated
        r = evaluate(venv, [to_gait(x, pmax) for x in xs], [seed] * population)
        n_episodes += population
        order = np.argsort(r)[::-1]
        el = xs[order[:elite]]
        if r[order[0]] > best_r:
            best_r, best_x = float(r[order[0]]), xs[order[0]].copy()
        mean = el.mean(axis=0)
        std = np.maximum(el.std(axis=0), floor)
        g = to_gait(mean, pmax)
        history.append({"gen": gen, "best": float(r.max()), "mean": float(r.mean()),
                        "elite": float(r[order[:elite]].mean())})
        log(f"{gen:>3} {r.max():8.2f} {r.mean():8.2f} {r[order[:elite]].mean():8.2f} | "
            f"{g.period_s:13.3f} {g.phase_lag:13.3f} {g.duty:13.3f} {g.pressure_kpa / pmax:13.3f}")
    return {"best_gait": to_gait(best_x, pmax), "best_return": best_r, "history": history,
            "episodes": n_episodes}


def search_vs_baseline(*, generations=5, population=8, elite=3, n_envs=4, sync=False,
                       seconds=4.0, segments=6, seed=0, held_out=(100, 101, 102), log=print):
    """Run the search, then the baseline and the best gait on the search seed and held-out seeds."""
    venv = make_vec(n_envs, sync, n_segments=segments,
                    max_episode_steps=round(seconds / DEFAULT_CONTROL_PERIOD_S))
    try:
        t0 = time.perf_counter()
        res = cem(venv, generations=generations, population=population, elite=elite,
                  seed=seed, log=log)
        res["search_s"] = time.perf_counter() - t0
        seeds = [seed, *held_out]
        gaits = [BASELINE] * len(seeds) + [res["best_gait"]] * len(seeds)
        r, gl = evaluate(venv, gaits, seeds + seeds, with_glide=True)
    finally:
        venv.close()
    k = len(seeds)
    res.update(baseline_return=float(r[0]), search_return=float(r[k]),
               baseline_held_out=float(r[1:k].mean()), search_held_out=float(r[k + 1:].mean()),
               baseline_glide_mm=float(gl[0]), search_glide_mm=float(gl[k]))
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--generations", type=int, default=5)
    ap.add_argument("--population", type=int, default=8)
    ap.add_argument("--elite", type=int, default=3)
    ap.add_argument("--envs", type=int, default=4, help="parallel envs of the vector env")
    ap.add_argument("--sync", action="store_true", help="SyncVectorEnv instead of Async")
    ap.add_argument("--seconds", type=float, default=4.0, help="episode length (simulated s)")
    ap.add_argument("--segments", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if not 1 <= args.elite <= args.population:
        ap.error("--elite must be in [1, --population]")
    print(f"CEM on {'Sync' if args.sync else 'Async'}VectorEnv x {args.envs} of Worm-v0 "
          f"({args.segments} segments, {args.seconds:g} s episodes), population "
          f"{args.population}, elite {args.elite}, {args.generations} generations")
    res = search_vs_baseline(generations=args.generations, population=args.population,
                             elite=args.elite, n_envs=args.envs, sync=args.sync,
                             seconds=args.seconds, segments=args.segments, seed=args.seed)
    g = res["best_gait"]
    print(f"search: {res['episodes']} episodes in {res['search_s']:.0f} s")
    print(f"best gait: period {g.period_s:.3f} s, lag {g.phase_lag:.3f}, duty {g.duty:.3f}, "
          f"{g.pressure_kpa:.1f} kPa")
    print(f"{'':24}{'seed ' + str(args.seed):>12}{'held-out mean':>16}")
    print(f"{'baseline return':24}{res['baseline_return']:12.2f}{res['baseline_held_out']:16.2f}")
    print(f"{'search return':24}{res['search_return']:12.2f}{res['search_held_out']:16.2f}")
    print(f"{'glide (mm, no wall contact)':24}{res['baseline_glide_mm']:12.1f} (baseline), "
          f"{res['search_glide_mm']:.1f} (search), seed {args.seed}")
    beats = res["search_return"] > res["baseline_return"]
    print(f"search beats the baseline: {'yes' if beats else 'no'} "
          f"({res['search_return'] - res['baseline_return']:+.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
