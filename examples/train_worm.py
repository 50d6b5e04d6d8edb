"""Train PPO (stable-baselines3) on hpam/Worm-v2 (or ``--env`` v0, v1) and evaluate it beside the hand-made gait and the
CEM gait search, on held-out seeds.

Needs the optional extra ``rl`` (``.venv/bin/pip install -e '.[rl]'``); without it the script
prints that command and exits with status 2. Training runs on the native vector env
(``mujoco.batch``, :mod:`hpam_robot.envs.vector`) seen through stable-baselines3's VecEnv
interface (:mod:`hpam_robot.learning.sb3_vec`); with ``--randomize`` on a ``SyncVectorEnv`` of
single envs whose friction, floor friction, pipe radius and valve time constant are drawn at every
reset (:mod:`hpam_robot.envs.randomization`). The run stops at ``--steps`` env steps or
``--minutes`` of wall time, whichever comes first, printing progress every 30 s and saving a
checkpoint every ``--checkpoint-min`` minutes. It writes one directory (``--out``, layout in
:mod:`hpam_robot.learning.runs`): policy, config and seeds, training curve (CSV, PNG), timing
(env and learner time apart), the evaluation table (eval.md, eval.csv) and an evaluation episode
recording (``hpam replay <out>/eval.rrd``).

Training may run on another env than the evaluation's (``--train-env hpam/Worm-v1
--train-timestep 2e-4``: 2 pads, twice the timestep, ~3x the steps per CPU second); the
evaluation is on ``--env``'s default episode and physics (hpam/Worm-v2, the newest, by default;
the evaluation env is also the default training env; the measured settings below evaluate on
Worm-v0 on purpose, the env the committed policies were judged on). ``--env``/``--train-env``
given an older version make it without Gymnasium's "out of date" warning
(:func:`hpam_robot.envs.make`). ``--clock`` appends sin/cos
of the env time to the observation (:mod:`hpam_robot.learning.clock`), at training and
evaluation alike. The measured settings (README, ``make bench-rl``)::

    .venv/bin/python examples/train_worm.py --minutes 30 --threads 1 --env hpam/Worm-v0
        --train-env hpam/Worm-v1 --train-timestep 2e-4 --clock 1.0 --sde --log-std-init -1
        [--randomize --train-valve-tau 0.04 0.07] [--seed 0] [--eval-seeds 10] [--out runs/worm]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np

ENV_ID = "hpam/Worm-v2"  # the default evaluation env (--env), on its default episode and physics
TRAIN_ENVS = ("hpam/Worm-v0", "hpam/Worm-v1", "hpam/Worm-v2")
EVAL_SEED0 = 10_000  # held-out seeds: EVAL_SEED0 + i (training resets use seed + i, i < envs)
RANDOMIZE = {"friction": (0.45, 0.75), "floor_friction": (0.45, 0.75),
             "pipe_radius_m": (0.0295, 0.0305), "valve_tau_s": (0.035, 0.07)}
"""The --randomize ranges: +-25 % about the default friction coefficients (0.6), the pipe radius
+-0.5 mm about 30 mm, the valve time constant 0.035..0.07 s about 0.05 s."""


def parse(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--minutes", type=float, default=30.0, help="wall-clock budget of training")
    ap.add_argument("--steps", type=int, default=None, help="env-step budget (default: none)")
    ap.add_argument("--envs", type=int, default=8, help="worlds of the vector env")
    ap.add_argument("--threads", type=int, default=2, help="threads of the native vector env and of torch")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--segments", type=int, default=6)
    ap.add_argument("--randomize", action="store_true", help="train with domain randomisation")
    ap.add_argument("--train-valve-tau", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                    help="with --randomize: the training's valve time constant range (s) instead "
                         "of RANDOMIZE's 0.035..0.07 (the stability guard refuses 0.035 s at "
                         "dt 2e-4 s; evaluation keeps RANDOMIZE)")
    ap.add_argument("--eval-seeds", type=int, default=10, help="held-out evaluation episodes")
    ap.add_argument("--cem-generations", type=int, default=4, help="CEM baseline (0: skip it)")
    ap.add_argument("--cem-population", type=int, default=8)
    ap.add_argument("--env", choices=TRAIN_ENVS, default=ENV_ID,
                    help="the evaluation env (its default episode and physics)")
    ap.add_argument("--train-env", choices=TRAIN_ENVS, default=None,
                    help="env trained on (default: --env)")
    ap.add_argument("--train-timestep", type=float, default=None,
                    help="physics timestep (s) of the training env (default: the env's, 1e-4)")
    ap.add_argument("--clock", type=str, default="1.0",
                    help="periods (s, comma-separated) of the sin/cos clock appended to the "
                         "observation (hpam_robot.learning.clock), at training and evaluation; "
                         "'' for none")
    ap.add_argument("--n-steps", type=int, default=256, help="PPO rollout steps per env")
    ap.add_argument("--batch-size", type=int, default=256)
    ap.add_argument("--n-epochs", type=int, default=10)
    ap.add_argument("--lr", type=float, default=3e-4, help="PPO learning rate")
    ap.add_argument("--gamma", type=float, default=0.99)
    ap.add_argument("--gae-lambda", type=float, default=0.95)
    ap.add_argument("--ent-coef", type=float, default=0.0)
    ap.add_argument("--log-std-init", type=float, default=0.0,
                    help="initial log std of the Gaussian policy")
    ap.add_argument("--sde", action="store_true",
                    help="generalized state-dependent exploration (noise held for --sde-freq steps)")
    ap.add_argument("--sde-freq", type=int, default=-1,
                    help="resample the gSDE noise every this many steps (-1: once per rollout)")
    ap.add_argument("--net", type=str, default="64,64", help="hidden layer sizes")
    ap.add_argument("--air-warmup", type=int, default=0, metavar="STEPS",
                    help="Worm-v2: train with the air cost ramped from 0 to the env's "
                         "air_cost_weight over the first STEPS env steps (a curriculum: random "
                         "commands otherwise learn to draw no air before a gait is found); the "
                         "evaluation is on the env's own reward; 0: no ramp")
    ap.add_argument("--eval-randomized", action=argparse.BooleanOptionalAction, default=True,
                    help="also evaluate PPO and the hand-made gait under randomised physics")
    ap.add_argument("--checkpoint-min", type=float, default=5.0)
    ap.add_argument("--out", type=Path, default=None, help="run directory (default runs/worm-<time>)")
    ap.add_argument("--overwrite", action="store_true")
    args = ap.parse_args(argv)
    if args.train_env is None:
        args.train_env = args.env
    if args.steps is None and args.minutes is None:
        ap.error("give --steps or --minutes")
    return args


def policy_episode(env, act, seed: int) -> dict:
    """One episode of ``act(obs, info) -> action``; return, advance (mm), speed (mm/s), and the
    glide: the distance (mm) covered in steps during which no muscle touched the wall (wall force
    < 1 N on every muscle at the start and the end of the step, as in worm_search.evaluate):
    motion that no anchor explains."""
    obs, info = env.reset(seed=seed)
    x0, t0, ret, done, glide = info["x_centroid_m"], info["time_s"], 0.0, False, 0.0
    free = True
    while not done:
        obs, r, term, trunc, info = env.step(act(obs, info))
        ret += r
        free_now = float(np.max(info["wall_force_n"])) < 1.0
        if free and free_now:
            glide += 1000.0 * abs(info["x_velocity_m_s"]) * env.unwrapped.dt
        free = free_now
        done = term or trunc
    adv = 1000.0 * (info["x_centroid_m"] - x0)
    return {"return": ret, "advance_mm": adv, "speed_mm_s": adv / (info["time_s"] - t0),
            "glide_mm": glide, "reason": info["termination_reason"]}


def evaluate(policies: dict, seeds, env_kwargs: dict, clock: tuple = (),
             rrd: Path | None = None, env_id: str = ENV_ID) -> dict:
    """Every policy on every held-out seed, on fresh single ``env_id`` envs, with the training's
    clock features in the observation if ``clock`` (periods, s) is given (``rrd``: record the
    first policy's first episode)."""
    from hpam_robot.envs import make as make_env
    from hpam_robot.learning.clock import ClockObservation
    from hpam_robot.recording import RecordRerun

    def make():
        e = make_env(env_id, **env_kwargs)
        return ClockObservation(e, clock) if clock else e

    out = {}
    for k, (name, act) in enumerate(policies.items()):
        env = make()
        res = []
        for j, s in enumerate(seeds):
            e = RecordRerun(env, rrd) if (rrd is not None and k == 0 and j == 0) else env
            res.append(policy_episode(e, act, s))
            if e is not env:
                e.close()
                env = make()
        env.close()
        out[name] = res
    return out


def table_rows(results: dict, label: str) -> list:
    rows = []
    for name, res in results.items():
        r = np.array([x["return"] for x in res])
        v = np.array([x["speed_mm_s"] for x in res])
        g = np.array([x["glide_mm"] for x in res])
        fails = sum(1 for x in res if x["reason"])
        rows.append([label, name, len(res), float(r.mean()), float(r.std()), float(r.min()),
                     float(r.max()), float(v.mean()), float(v.std()), float(g.mean()), fails])
    return rows


def main(argv=None) -> int:
    args = parse(argv)
    from hpam_robot.learning.sb3_train import require_sb3
    if not require_sb3("train_worm.py"):
        return 2
    import gymnasium as gym
    import stable_baselines3
    import torch
    from worm_baseline import BASELINE, gait_action
    from worm_search import cem

    import hpam_robot
    from hpam_robot.envs import MAX_EPISODE_STEPS
    from hpam_robot.envs import make as make_env
    from hpam_robot.learning import runs
    from hpam_robot.learning.baselines import make_gait_vec
    from hpam_robot.learning.clock import VectorClockObservation, check_periods
    from hpam_robot.learning.evaluation import DEFAULT_RANDOMIZE, EvalSpec
    from hpam_robot.learning.sb3_train import evaluate_policy_fn, ramp_attr, save_policy, train
    from hpam_robot.learning.sb3_vec import make_training_vec

    torch.set_num_threads(args.threads)  # the learner on as many threads as the env's
    out = args.out or Path("runs") / time.strftime("worm-%Y%m%d-%H%M%S")
    run = runs.make_run_dir(out, args.overwrite)
    ENV_ID = args.env
    steps_per_episode = MAX_EPISODE_STEPS[ENV_ID]
    env_kwargs = {"n_segments": args.segments}
    clock = check_periods(args.clock.split(",")) if args.clock.strip() else ()
    net = [int(v) for v in args.net.split(",")]
    ppo = {"n_steps": args.n_steps, "batch_size": args.batch_size, "n_epochs": args.n_epochs,
           "learning_rate": args.lr, "gamma": args.gamma, "gae_lambda": args.gae_lambda,
           "clip_range": 0.2, "ent_coef": args.ent_coef, "use_sde": args.sde,
           "sde_sample_freq": args.sde_freq,
           "policy_kwargs": {"net_arch": net, "log_std_init": args.log_std_init}}
    seeds = {"train": args.seed, "train_resets": [args.seed + i for i in range(args.envs)],
             "eval": [EVAL_SEED0 + i for i in range(args.eval_seeds)], "cem": args.seed}
    randomize = dict(RANDOMIZE) if args.randomize else None
    eval_ranges = DEFAULT_RANDOMIZE.get(ENV_ID, RANDOMIZE)
    if randomize and args.train_valve_tau is not None:
        randomize["valve_tau_s"] = tuple(args.train_valve_tau)
    train_kwargs = dict(env_kwargs)
    if args.train_timestep is not None:
        train_kwargs["timestep_s"] = args.train_timestep
    vec_kwargs = dict(train_kwargs)
    if randomize:
        train_kwargs["randomize"] = randomize
    config = {"script": "examples/train_worm.py", "argv": sys.argv[1:] if argv is None else argv,
              "args": vars(args), "env_id": ENV_ID, "train_env_id": args.train_env,
              "train_env_kwargs": train_kwargs, "eval_env_kwargs": env_kwargs,
              "clock_periods_s": list(clock), "air_warmup_env_steps": args.air_warmup,
              "max_episode_steps": steps_per_episode, "algo": "PPO", "ppo": ppo, "seeds": seeds,
              "evaluation": EvalSpec(ENV_ID, env_kwargs, clock, None, steps_per_episode,
                                     eval_ranges).to_dict(),  # what examples/eval_policy.py reads
              "versions": {"hpam": hpam_robot.__version__ if hasattr(hpam_robot, "__version__")
                           else None, "stable_baselines3": stable_baselines3.__version__,
                           "torch": torch.__version__, "gymnasium": gym.__version__,
                           "python": platform.python_version()}}
    runs.write_json(run / "config.json", config)

    venv, mode = make_training_vec(args.train_env, args.envs, num_threads=args.threads,
                                   randomize=randomize, **vec_kwargs)
    if clock:
        venv = VectorClockObservation(venv, clock)
    print(f"PPO on {args.train_env} ({vec_kwargs}, {steps_per_episode} steps per episode, clock "
          f"{clock or 'none'}), evaluated on {ENV_ID}'s defaults; "
          f"{args.envs} envs ({mode}), budget {args.minutes} min / {args.steps} steps, "
          f"seed {args.seed} -> {run}", flush=True)
    on_step = None
    if args.air_warmup > 0:
        weight = venv.unwrapped.envs[0].unwrapped.air_cost_weight  # the env's own
        on_step = ramp_attr("air_cost_weight", weight, args.air_warmup)
        print(f"air cost ramped 0 -> {weight:g} mm/NL over {args.air_warmup} env steps",
              flush=True)
    model, vecnorm, adapter, timing = train(
        "PPO", venv, run_dir=run, seed=args.seed, minutes=args.minutes, steps=args.steps,
        checkpoint_min=args.checkpoint_min, algo_kwargs=ppo, on_step=on_step)
    save_policy(model, vecnorm, run)
    runs.write_json(run / "timing.json", timing)
    runs.write_csv(run / "curve.csv", runs.CURVE_COLUMNS,
                   [[e["env_steps"], e["wall_s"], e["env_time_s"], e["r"], e["l"]]
                    for e in adapter.episodes])
    vecnorm.close()
    print(f"trained: {timing['env_steps']} env steps in {timing['wall_s']:.0f} s: "
          f"{timing['steps_per_s_overall']:.0f} steps/s overall; env {timing['env_time_s']:.0f} s "
          f"({timing['steps_per_s_env_only']:.0f} steps/s), learner {timing['learner_time_s']:.0f} s",
          flush=True)

    # ---- baselines and evaluation -------------------------------------------------------------
    policy = evaluate_policy_fn(model, vecnorm)
    probe = make_env(ENV_ID, **env_kwargs).unwrapped
    n, pmax = probe.n, probe.p_kpa_max
    probe.close()
    policies = {"PPO": lambda obs, info: policy(obs),
                "TravellingWave (hand-made)": lambda obs, info: gait_action(
                    BASELINE, info["time_s"], n, pmax)}
    cem_info = {}
    if args.cem_generations > 0:
        t0 = time.perf_counter()
        cvenv = make_gait_vec(min(args.cem_population, 4), True, ENV_ID,
                              max_episode_steps=steps_per_episode, **env_kwargs)
        res = cem(cvenv, generations=args.cem_generations, population=args.cem_population,
                  elite=max(1, args.cem_population // 3), seed=args.seed, log=lambda *a: None)
        cvenv.close()
        g = res["best_gait"]
        cem_info = {"episodes": res["episodes"], "wall_s": time.perf_counter() - t0,
                    "env_steps": res["episodes"] * steps_per_episode,
                    "gait": {"period_s": g.period_s, "phase_lag": g.phase_lag, "duty": g.duty,
                             "pressure_kpa": g.pressure_kpa}}
        policies["CEM gait search"] = lambda obs, info, g=g: gait_action(g, info["time_s"], n,
                                                                          pmax)
    t0 = time.perf_counter()
    results = evaluate(policies, seeds["eval"], env_kwargs, clock, rrd=run / "eval.rrd",
                       env_id=ENV_ID)
    rows = table_rows(results, "default physics")
    dr = {}
    if args.eval_randomized:  # PPO and the hand-made gait only (the CEM gait costs as much again)
        dr = evaluate({k: v for k, v in policies.items() if k != "CEM gait search"},
                      seeds["eval"], dict(env_kwargs, randomize=eval_ranges), clock,
                      env_id=ENV_ID)
        rows += table_rows(dr, "randomized physics")
    cols = ["physics", "policy", "episodes", "return mean", "return std", "return min",
            "return max", "speed mm/s", "speed std", "glide mm", "failures"]
    runs.write_csv(run / "eval.csv", cols, rows)
    runs.write_csv(run / "eval_episodes.csv",
                   ["physics", "policy", "seed", "return", "advance mm", "speed mm/s", "glide mm",
                    "termination"],
                   [[label, name, sd, x["return"], x["advance_mm"], x["speed_mm_s"],
                     x["glide_mm"], x["reason"]]
                    for label, res_all in (("default physics", results),
                                           ("randomized physics", dr))
                    for name, res in res_all.items()
                    for sd, x in zip(seeds["eval"], res, strict=True)])
    note = (f"PPO: {timing['env_steps']} env steps, {timing['wall_s']:.0f} s wall "
            f"({timing['env_time_s']:.0f} s env, {timing['learner_time_s']:.0f} s learner). "
            + (f"CEM: {cem_info['env_steps']} env steps, {cem_info['wall_s']:.0f} s. "
               if cem_info else "")
            + f"Held-out seeds {seeds['eval'][0]}..{seeds['eval'][-1]}, "
            f"{steps_per_episode}-step episodes.")
    text = runs.write_markdown_table(run / "eval.md", cols, rows,
                                     title=f"# {ENV_ID} evaluation\n\n{note}")
    runs.write_json(run / "timing.json", {**timing, "cem": cem_info,
                                          "eval_wall_s": time.perf_counter() - t0})
    base = {name: float(np.mean([x["return"] for x in res]))
            for name, res in results.items() if name != "PPO"}
    runs.plot_curve(run / "curve.png", adapter.episodes, baselines=base,
                    title=f"PPO on {args.train_env} (seed {args.seed}"
                          f"{', randomized' if args.randomize else ''})")
    print(text)
    print(f"recording of an evaluation episode: hpam replay {run / 'eval.rrd'}")
    print(json.dumps({"run": str(run)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
