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
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import gymnasium as gym

import hpam_robot  # noqa: F401  (registers hpam/Worm-v0)
from hpam_robot.envs.worm_v0 import DEFAULT_CONTROL_PERIOD_S

# the search lives in the library (hpam_robot.learning.baselines); names kept for the callers
from hpam_robot.learning.baselines import CEM_NAMES as NAMES  # noqa: F401
from hpam_robot.learning.baselines import HAND_MADE as BASELINE
from hpam_robot.learning.baselines import cem, evaluate_gaits, make_gait_vec, to_gait, to_params  # noqa: F401


def make_vec(n_envs: int, sync: bool, **env_kwargs) -> gym.vector.VectorEnv:
    # Worm-v0 on purpose: the env of the baseline's and the README's figures, and made in a
    # fraction of a second (Worm-v2 solves its table in its pipe first: ~30 s on a fresh cache);
    # made without Gymnasium's "out of date" warning (make_gait_vec: hpam_robot.envs.make)
    return make_gait_vec(n_envs, sync, "hpam/Worm-v0", **env_kwargs)


def evaluate(venv: gym.vector.VectorEnv, gaits: list, seeds: list[int], *,
             with_glide: bool = False):
    """:func:`hpam_robot.learning.baselines.evaluate_gaits` (the search lives there)."""
    return evaluate_gaits(venv, gaits, seeds, with_glide=with_glide)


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
