"""Train PPO (stable-baselines3) on hpam/Worm-v0 and compare it with the hand-made gait.

stable-baselines3 is an optional extra, not a dependency: install it with
``pip install -e '.[rl]'``. Without it this script prints that command and exits with status 2.
(The full training, with a run directory and baselines: ``examples/train_worm.py``.)

Observations are normalised with ``VecNormalize`` (the raw ones mix m, m/s and kPa); training
runs ``--envs`` worker processes (``SubprocVecEnv``; the env is made by
``functools.partial(hpam_robot.envs.make, "hpam/Worm-v0")``, pickled by reference, so each worker
imports and registers the envs itself; Worm-v0 on purpose, the env of ``worm_baseline.py``'s
figures, made without Gymnasium's "out of date" warning). The deterministic policy is then
evaluated for one episode next to the baseline gait of ``examples/worm_baseline.py``. (Not run
in this project's CI: stable-baselines3 is not installed there.) PPO needs
far more than the default budget to crawl well: the default is a smoke run (minutes on 2 cores).

    .venv/bin/python examples/worm_ppo.py [--timesteps 20000] [--envs 2] [--seconds 4]
        [--segments 6] [--seed 0] [--save out/worm_ppo.zip]
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

ENV_ID = "hpam/Worm-v0"  # an older version on purpose (the docstring)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--timesteps", type=int, default=20_000, help="PPO env steps")
    ap.add_argument("--envs", type=int, default=2, help="worker processes")
    ap.add_argument("--seconds", type=float, default=4.0, help="episode length (simulated s)")
    ap.add_argument("--segments", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--save", type=Path, default=None, help="write the trained model here")
    args = ap.parse_args(argv)
    try:
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize
    except ImportError:
        from hpam_robot.learning import RL_INSTALL_HINT
        print(f"worm_ppo.py: {RL_INSTALL_HINT}", file=sys.stderr)
        return 2

    from worm_baseline import BASELINE, run_episode

    import hpam_robot  # noqa: F401
    from hpam_robot.envs import make
    from hpam_robot.envs.worm_v0 import DEFAULT_CONTROL_PERIOD_S

    kw = {"n_segments": args.segments,
          "max_episode_steps": round(args.seconds / DEFAULT_CONTROL_PERIOD_S)}
    make_worm = functools.partial(make, ENV_ID)  # SB3 calls it with env_kwargs
    venv = make_vec_env(make_worm, n_envs=args.envs, seed=args.seed, env_kwargs=kw,
                        vec_env_cls=SubprocVecEnv if args.envs > 1 else None)
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True)
    model = PPO("MlpPolicy", venv, n_steps=512, batch_size=64,
                gamma=0.99, learning_rate=3e-4, seed=args.seed, verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    train_s = time.perf_counter() - t0
    if args.save:
        args.save.parent.mkdir(parents=True, exist_ok=True)
        model.save(args.save)
        from hpam_robot.learning.normalization import ObsNormalization, save_normalization
        save_normalization(args.save.with_suffix(".vecnormalize.json"),
                           ObsNormalization.from_vecnormalize(venv))  # JSON, not a pickle

    # evaluation: one deterministic episode with the training normalisation, raw rewards
    ev = make_vec_env(make_worm, n_envs=1, seed=args.seed, env_kwargs=kw)
    ev = VecNormalize(ev, training=False, norm_obs=True, norm_reward=False)
    ev.obs_rms = venv.obs_rms
    obs = ev.reset()
    ppo_return, done = 0.0, False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, r, dones, _ = ev.step(action)
        ppo_return += float(r[0])
        done = bool(dones[0])
    ev.close()
    venv.close()
    base = run_episode(make(ENV_ID, **kw), BASELINE, seed=args.seed)
    print(f"PPO: {args.timesteps} steps on {args.envs} envs in {train_s:.0f} s")
    print(f"PPO return       {ppo_return:10.2f}")
    print(f"baseline return  {base['return']:10.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
