"""Train PPO or SAC (stable-baselines3) on hpam/Arm-v2's (or v0's, v1's) reaching and evaluate it beside the
``ReachController`` (fitted steady map + closed-loop Jacobian steps) on held-out targets.

Needs the optional extra ``rl`` (``.venv/bin/pip install -e '.[rl]'``); without it the script
prints that command and exits with status 2. Training runs on the native vector env
(``mujoco.batch``) through stable-baselines3's VecEnv interface
(:mod:`hpam_robot.learning.sb3_vec`); with ``--randomize`` on a ``SyncVectorEnv`` whose valve
time constant and tip payload are drawn at every reset. Budget: ``--steps`` env steps or
``--minutes`` of wall time, whichever comes first; progress every 30 s, a checkpoint every
``--checkpoint-min`` minutes. One run directory (``--out``, layout in
:mod:`hpam_robot.learning.runs`): policy, config and seeds, training curve (CSV, PNG), timing (env
and learner apart), the evaluation table (success = final tip error < 5 mm over
``--eval-episodes`` held-out episodes, the error distribution) and an evaluation episode recording
(``hpam replay <out>/eval.rrd``).

``--incremental STEP`` lets the policy move the command by steps (and see it) instead of setting
it (:mod:`hpam_robot.learning.incremental`), at training and evaluation alike. The measured
settings (README, ``make bench-rl``)::

    .venv/bin/python examples/train_arm.py --env hpam/Arm-v0 --minutes 30 --threads 1
        --incremental 0.1 --log-std-init -0.5 [--algo PPO|SAC] [--steps N] [--envs 8]
        [--segments 4] [--seed 0] [--randomize] [--eval-episodes 50] [--out runs/arm]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np

# v2 the default (the newest: faithful physics); an older one is made on purpose, without
# Gymnasium's "out of date" warning (hpam_robot.envs.make): the measured settings train on v0
ENV_IDS = ("hpam/Arm-v2", "hpam/Arm-v1", "hpam/Arm-v0")
EVAL_SEED0 = 20_000  # held-out episodes: seeds EVAL_SEED0 + i
SUCCESS_MM = 5.0
RANDOMIZE = {"valve_tau_s": (0.035, 0.07), "payload_kg": (0.0, 0.02)}
"""The --randomize ranges: valve time constant about the default 0.05 s, a tip payload of up to
20 g (half the tip plate's 40 g)."""


def parse(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--env", choices=ENV_IDS, default=ENV_IDS[0])
    ap.add_argument("--algo", choices=("PPO", "SAC"), default="PPO")
    ap.add_argument("--minutes", type=float, default=30.0, help="wall-clock budget of training")
    ap.add_argument("--steps", type=int, default=None, help="env-step budget (default: none)")
    ap.add_argument("--envs", type=int, default=8, help="worlds of the vector env")
    ap.add_argument("--threads", type=int, default=2, help="threads of the native vector env and of torch")
    ap.add_argument("--segments", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--randomize", action="store_true", help="train with domain randomisation")
    ap.add_argument("--n-steps", type=int, default=256, help="PPO rollout steps per env")
    ap.add_argument("--batch-size", type=int, default=256)
    ap.add_argument("--n-epochs", type=int, default=10, help="PPO epochs per update")
    ap.add_argument("--lr", type=float, default=3e-4, help="learning rate")
    ap.add_argument("--gamma", type=float, default=0.98)
    ap.add_argument("--ent-coef", type=str, default=None,
                    help="entropy coefficient (PPO: a number, default 0; SAC: a number or "
                         "'auto' / 'auto_INIT', default 'auto' = auto_1.0)")
    ap.add_argument("--log-std-init", type=float, default=0.0,
                    help="initial log std of the Gaussian policy (PPO)")
    ap.add_argument("--net", type=str, default=None,
                    help="hidden layer sizes (default: 128,128 for PPO, 256,256 for SAC)")
    ap.add_argument("--gradient-steps", type=int, default=1,
                    help="SAC gradient steps per vector-env step")
    ap.add_argument("--incremental", type=float, default=None, metavar="STEP",
                    help="incremental actions (hpam_robot.learning.incremental): the policy "
                         "moves the normalised command by STEP * a per step (training and "
                         "evaluation); default: absolute commands")
    ap.add_argument("--train-episode-steps", type=int, default=None, metavar="N",
                    help="time limit of the training episodes (default: the env's, 100 steps = 2 s):"
                         " shorter ones draw more targets per env step (the arm settles in "
                         "~0.3 s); the evaluation keeps the env's")
    ap.add_argument("--eval-episodes", type=int, default=50)
    ap.add_argument("--baseline-levels", type=int, default=4,
                    help="grid levels per muscle of the ReachController's steady map (0: skip)")
    ap.add_argument("--checkpoint-min", type=float, default=5.0)
    ap.add_argument("--out", type=Path, default=None, help="run directory (default runs/arm-<time>)")
    ap.add_argument("--overwrite", action="store_true")
    return ap.parse_args(argv)


def _sac_ent_coef(text):
    if text is None:
        return "auto"
    return text if text.startswith("auto") else float(text)


def policy_episode(env, act, seed: int) -> dict:
    obs, info = env.reset(seed=seed)
    target = np.array(info["target_m"])
    ret, done = 0.0, False
    while not done:
        obs, r, term, trunc, info = env.step(act(obs))
        ret += r
        done = term or trunc
    return {"return": ret, "final_error_mm": 1000.0 * info["distance_m"],
            "reason": info["termination_reason"], "target_m": target}


def error_row(name: str, err_mm, extra: str = "") -> list:
    """Success rate and the distribution of the final errors (mm): mean, quartiles, p90, max."""
    e = np.asarray(err_mm, dtype=float)
    return [name, len(e), float(np.mean(e < SUCCESS_MM)), float(e.mean()),
            float(np.percentile(e, 25)), float(np.median(e)), float(np.percentile(e, 75)),
            float(np.percentile(e, 90)), float(e.max()), extra]


def main(argv=None) -> int:
    args = parse(argv)
    from hpam_robot.learning.sb3_train import require_sb3
    if not require_sb3("train_arm.py"):
        return 2
    import gymnasium as gym
    import stable_baselines3
    import torch

    import hpam_robot  # noqa: F401
    from hpam_robot.control.arm_control import ReachController, SteadyMap
    from hpam_robot.envs import MAX_EPISODE_STEPS
    from hpam_robot.envs import make as make_env
    from hpam_robot.learning import runs
    from hpam_robot.learning.evaluation import DEFAULT_RANDOMIZE, EvalSpec
    from hpam_robot.learning.incremental import IncrementalAction, VectorIncrementalAction
    from hpam_robot.learning.sb3_train import evaluate_policy_fn, save_policy, train
    from hpam_robot.learning.sb3_vec import make_training_vec
    from hpam_robot.recording import RecordRerun
    from hpam_robot.robots.arm import Arm

    ENV_ID = args.env
    torch.set_num_threads(args.threads)  # the learner on as many threads as the env's
    out = args.out or Path("runs") / time.strftime("arm-%Y%m%d-%H%M%S")
    run = runs.make_run_dir(out, args.overwrite)
    steps_per_episode = MAX_EPISODE_STEPS[ENV_ID]
    env_kwargs = {"n_segments": args.segments}
    if args.algo == "PPO":
        net = [int(v) for v in (args.net or "128,128").split(",")]
        hp = {"n_steps": args.n_steps, "batch_size": args.batch_size, "n_epochs": args.n_epochs,
              "learning_rate": args.lr, "gamma": args.gamma, "gae_lambda": 0.95,
              "ent_coef": float(args.ent_coef or 0.0),
              "policy_kwargs": {"net_arch": net, "log_std_init": args.log_std_init}}
    else:
        net = [int(v) for v in (args.net or "256,256").split(",")]
        hp = {"learning_rate": args.lr, "buffer_size": 300_000, "batch_size": args.batch_size,
              "gamma": args.gamma, "tau": 0.02, "train_freq": 1,
              "gradient_steps": args.gradient_steps, "learning_starts": 2000,
              "ent_coef": _sac_ent_coef(args.ent_coef),
              "policy_kwargs": {"net_arch": net}}
    seeds = {"train": args.seed, "train_resets": [args.seed + i for i in range(args.envs)],
             "eval": [EVAL_SEED0 + i for i in range(args.eval_episodes)]}
    randomize = RANDOMIZE if args.randomize else None
    eval_ranges = DEFAULT_RANDOMIZE.get(ENV_ID, RANDOMIZE)  # v2: no valve_tau_s (gas model)
    train_kwargs = dict(env_kwargs, randomize=randomize) if randomize else env_kwargs
    runs.write_json(run / "config.json", {
        "script": "examples/train_arm.py", "argv": sys.argv[1:] if argv is None else argv,
        "args": vars(args), "env_id": ENV_ID, "env_kwargs": train_kwargs,
        "max_episode_steps": steps_per_episode,
        "train_episode_steps": args.train_episode_steps or steps_per_episode,
        "algo": args.algo, "hyperparameters": hp,
        "incremental_step": args.incremental,
        "seeds": seeds, "success_mm": SUCCESS_MM,
        "evaluation": EvalSpec(ENV_ID, env_kwargs, (), args.incremental, steps_per_episode,
                               eval_ranges).to_dict(),  # what examples/eval_policy.py reads
        "versions": {"stable_baselines3": stable_baselines3.__version__,
                     "torch": torch.__version__, "gymnasium": gym.__version__,
                     "python": platform.python_version()}})

    vec_kwargs = dict(env_kwargs)
    if args.train_episode_steps is not None:
        vec_kwargs["max_episode_steps"] = args.train_episode_steps
    venv, mode = make_training_vec(ENV_ID, args.envs, num_threads=args.threads,
                                   randomize=randomize, **vec_kwargs)
    if args.incremental is not None:
        venv = VectorIncrementalAction(venv, args.incremental)
    print(f"{args.algo} on {ENV_ID} ({args.segments} segments, {steps_per_episode} steps per "
          f"episode), {args.envs} envs ({mode}), budget {args.minutes} min / {args.steps} steps, "
          f"seed {args.seed} -> {run}", flush=True)
    model, vecnorm, adapter, timing = train(
        args.algo, venv, run_dir=run, seed=args.seed, minutes=args.minutes, steps=args.steps,
        checkpoint_min=args.checkpoint_min, algo_kwargs=hp)
    save_policy(model, vecnorm, run)
    runs.write_csv(run / "curve.csv", runs.CURVE_COLUMNS,
                   [[e["env_steps"], e["wall_s"], e["env_time_s"], e["r"], e["l"]]
                    for e in adapter.episodes])
    runs.plot_curve(run / "curve.png", adapter.episodes,
                    title=f"{args.algo} on {ENV_ID} (seed {args.seed}"
                          f"{', randomized' if args.randomize else ''})")
    vecnorm.close()
    print(f"trained: {timing['env_steps']} env steps in {timing['wall_s']:.0f} s: "
          f"{timing['steps_per_s_overall']:.0f} steps/s overall; env {timing['env_time_s']:.0f} s "
          f"({timing['steps_per_s_env_only']:.0f} steps/s), learner {timing['learner_time_s']:.0f} s",
          flush=True)

    # ---- evaluation: the policy on held-out episodes, then the ReachController on their targets
    t0 = time.perf_counter()
    policy = evaluate_policy_fn(model, vecnorm)
    rows, targets, episodes = [], [], []
    for label, kw in (("default physics", env_kwargs),
                      ("randomized physics", dict(env_kwargs, randomize=eval_ranges))):
        def make(kw=kw):
            e = make_env(ENV_ID, **kw)
            return IncrementalAction(e, args.incremental) if args.incremental is not None else e
        env = make()
        res = []
        for j, s in enumerate(seeds["eval"]):
            if label == "default physics" and j == 0:
                rec = RecordRerun(env, run / "eval.rrd")
                res.append(policy_episode(rec, policy, s))
                rec.close()
                env = make()
            else:
                res.append(policy_episode(env, policy, s))
            if label == "default physics":
                targets.append(res[-1]["target_m"])
        env.close()
        episodes += [[f"{args.algo} ({label})", sd, x["final_error_mm"], x["return"], x["reason"]]
                     for sd, x in zip(seeds["eval"], res, strict=True)]
        fails = sum(1 for x in res if x["reason"])
        rows.append([f"{args.algo} ({label})", *error_row("", [x["final_error_mm"] for x in res],
                                                        f"{fails} failures")[1:]])
    baseline = {}
    if args.baseline_levels > 0:
        tb = time.perf_counter()
        arm = Arm(env.unwrapped.config, valve_tau_s=0.0)
        ctl = ReachController(arm, SteadyMap.from_grid(arm, n_levels=args.baseline_levels))
        errs = []
        for t in targets:
            arm.reset()
            errs.append(1000.0 * ctl.reach(t).error_m)
        baseline = {"wall_s": time.perf_counter() - tb, "levels": args.baseline_levels}
        episodes += [["ReachController (default physics)", sd, e, "", ""]
                     for sd, e in zip(seeds["eval"], errs, strict=True)]
        rows.append(error_row("ReachController (default physics)", errs,
                              f"steady map of {args.baseline_levels}^3 settles"))
    cols = ["policy", "episodes", f"success (< {SUCCESS_MM:g} mm)", "mean error mm",
            "p25 error mm", "median error mm", "p75 error mm", "p90 error mm", "max error mm",
            "note"]
    runs.write_csv(run / "eval.csv", cols, rows)
    runs.write_csv(run / "eval_episodes.csv",
                   ["policy", "seed", "final error mm", "return", "termination"], episodes)
    note = (f"{args.algo}: {timing['env_steps']} env steps, {timing['wall_s']:.0f} s wall "
            f"({timing['env_time_s']:.0f} s env, {timing['learner_time_s']:.0f} s learner). "
            f"Held-out seeds {seeds['eval'][0]}..{seeds['eval'][-1]}; the error is the tip-target "
            f"distance at the end of the {steps_per_episode}-step episode (ReachController: after "
            "its corrections, from the relaxed arm, ideal valves).")
    text = runs.write_markdown_table(run / "eval.md", cols, rows,
                                     title=f"# {ENV_ID} evaluation\n\n{note}")
    runs.write_json(run / "timing.json", {**timing, "baseline": baseline,
                                          "eval_wall_s": time.perf_counter() - t0})
    print(text)
    print(f"recording of an evaluation episode: hpam replay {run / 'eval.rrd'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
