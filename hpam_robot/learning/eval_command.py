"""``hpam eval RUN_DIR`` (also ``examples/eval_policy.py RUN_DIR``): rerun a training run's evaluation table from its run directory, on fixed held-out seeds,
beside the baselines under the same physics and the same evaluation.

Loads the policy as plain arrays (``policy.npz`` and ``policy.vecnormalize.json``,
:mod:`hpam_robot.learning.policy`): neither torch nor pickle is needed or used. What the policy
sees (clock features, incremental actions) and the env it is judged on come from the run's
``config.json`` (:func:`hpam_robot.learning.evaluation.spec_from_config`). Baselines:

- worm: the hand-made travelling wave (0 env steps), and an open-loop travelling wave tuned by
  CEM over period, lag, duty and pressure within ``--cem-budget-steps`` env steps
  (:mod:`hpam_robot.learning.baselines`; the tuned gait is kept in ``<out>/baselines.json`` and
  reused by the next run with the same env, budget and seed; ``--retune`` searches again);
- arm: the ``ReachController`` (a fitted steady map of ``--reach-levels``^3 settles, then
  closed-loop Jacobian steps, ideal valves) on the targets of the same seeds.

Every policy runs one episode per held-out seed under the default physics, under randomised
physics (the ranges of the run's config) and, with ``--one-at-a-time``, at each end of each
range, and with ``--variants`` the parts that no episode draws (v2: pipe radius, valve size,
tube length) at each end of their ranges on the first ``--variant-seeds`` seeds. The table
(``<out>/table.md``, ``table.csv``; ``episodes.csv`` has every episode) gives
return mean +- std, speed, air use (NL/m) and cost of transport where the env reports air and
energy ("n/a" otherwise), and the budget each policy used. ``<out>`` is ``RUN_DIR/evaluation``
unless ``--out`` says otherwise. Without a run directory, ``--env ENV_ID`` evaluates the
baselines alone.

    hpam eval RUN_DIR [--seeds 10] [--one-at-a-time] [--variants [--variant-seeds 3]]
        [--cem-budget-steps 16000] [--cem-population 8] [--no-randomized] [--out DIR]
    hpam eval --env hpam/Worm-v2 --out runs/worm-v2-baselines
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["add_arguments", "add_eval_parser", "main", "run"]


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The command's arguments (``examples/eval_policy.py`` and ``hpam eval``)."""
    ap.add_argument("run", nargs="?", type=Path, help="run directory (config.json, policy.npz)")
    ap.add_argument("--env", default=None,
                    help="without RUN: the env id whose baselines to evaluate (default kwargs)")
    ap.add_argument("--seeds", type=int, default=10, help="held-out seeds (episodes per policy "
                    "and condition): the run's evaluation seeds, or 10000.. (worm), 20000.. (arm)")
    ap.add_argument("--max-steps", type=int, default=None,
                    help="episode length in env steps (default: the run's / the env's)")
    ap.add_argument("--no-randomized", dest="randomized", action="store_false",
                    help="skip the randomised-physics condition")
    ap.add_argument("--one-at-a-time", action="store_true",
                    help="also each randomised parameter at each end of its range")
    ap.add_argument("--variants", action="store_true",
                    help="also the robot's parts at the ends of their ranges (v2: pipe radius "
                         "+-1.5 mm, valve C x 0.5 and x 2, tube 0.5 and 2 m; "
                         "hpam_robot.learning.evaluation.variants)")
    ap.add_argument("--variant-seeds", type=int, default=3,
                    help="held-out seeds per variant (the first of --seeds)")
    ap.add_argument("--stem", default="policy",
                    help="the policy's files RUN/STEM.npz and .vecnormalize.json; a checkpoint: "
                         "checkpoints/policy_<env steps> (its budget: those env steps and the "
                         "training's wall time then, from curve.csv)")
    ap.add_argument("--no-policy", action="store_true", help="baselines only")
    ap.add_argument("--no-baselines", action="store_true", help="the run's policy only")
    ap.add_argument("--cem-budget-steps", type=int, default=16_000,
                    help="env steps of the CEM gait search (worm; 0: no CEM baseline)")
    ap.add_argument("--cem-population", type=int, default=8, help="gaits per CEM generation")
    ap.add_argument("--cem-seed", type=int, default=0, help="the search's reset seed")
    ap.add_argument("--retune", action="store_true", help="search the CEM gait again")
    ap.add_argument("--reach-levels", type=int, default=4,
                    help="arm: grid levels per muscle of the ReachController's map (0: skip)")
    ap.add_argument("--out", type=Path, default=None, help="default RUN/evaluation")


def _check(ap: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.Namespace:
    if (args.run is None) == (args.env is None):
        ap.error("give a run directory or --env ENV_ID (not both)")
    if args.seeds < 1:
        ap.error("--seeds must be >= 1")
    if args.no_policy and args.no_baselines:
        ap.error("--no-policy and --no-baselines leave nothing to evaluate")
    if args.run is None:
        args.no_policy = True
        if args.out is None:
            ap.error("--env needs --out")
    return args


def _cem_candidate(spec, args, out: Path, log):
    from hpam_robot.control.gait import TravellingWave
    from hpam_robot.learning.baselines import cem_within_budget

    steps = args.max_steps or spec.max_episode_steps or _registered_steps(spec.env_id)
    key = {"env": spec.to_dict(), "budget_env_steps": args.cem_budget_steps,
           "population": args.cem_population, "seed": args.cem_seed, "episode_steps": steps}
    path = out / "baselines.json"
    cached = json.loads(path.read_text()) if path.is_file() else {}
    hit = cached.get("cem") if cached.get("cem", {}).get("key") == key else None
    if hit is None or args.retune:
        t0 = time.perf_counter()
        log(f"CEM gait search on {spec.env_id}: budget {args.cem_budget_steps} env steps, "
            f"population {args.cem_population}, {steps}-step episodes", flush=True)
        res = cem_within_budget(spec.env_id, spec.env_kwargs,
                                budget_env_steps=args.cem_budget_steps, episode_steps=steps,
                                population=args.cem_population, seed=args.cem_seed,
                                n_envs=min(4, args.cem_population), log=log)
        g = res["best_gait"]
        hit = {"key": key, "env_steps": res["env_steps"], "generations": res["generations"],
               "wall_s": time.perf_counter() - t0, "best_return_on_search_seed": res["best_return"],
               "gait": {"period_s": g.period_s, "phase_lag": g.phase_lag, "duty": g.duty,
                        "pressure_kpa": g.pressure_kpa}}
        from hpam_robot.learning import runs
        runs.write_json(path, {**cached, "cem": hit})
    g = TravellingWave(**hit["gait"])
    return g, hit


def _checkpoint_budget(run: Path, stem: str):
    """(env steps, wall s) of a checkpoint ``checkpoints/policy_<env steps>``: the steps from
    its name, the wall time of the training's last episode that ended by then (curve.csv);
    None where unknown."""
    import csv
    import re

    m = re.search(r"_(\d+)$", Path(stem).name)
    steps = int(m.group(1)) if m else None
    wall = None
    curve = run / "curve.csv"
    if steps is not None and curve.is_file():
        with curve.open() as f:
            rows = [r for r in csv.DictReader(f) if int(float(r["env_steps"])) <= steps]
        wall = float(rows[-1]["wall_s"]) if rows else None
    return steps, wall


def _registered_steps(env_id: str) -> int:
    import gymnasium as gym

    import hpam_robot  # noqa: F401

    return int(gym.spec(env_id).max_episode_steps)


def _reach_records(spec, seeds, levels: int) -> list:
    """The ReachController on the targets of the held-out seeds (ideal valves, from the relaxed
    arm), as evaluation records."""
    from hpam_robot.control.arm_control import ReachController, SteadyMap
    from hpam_robot.learning.evaluation import SUCCESS_MM
    from hpam_robot.robots.arm import Arm

    env = spec.make_env()
    try:
        targets = [np.array(env.reset(seed=int(s))[1]["target_m"]) for s in seeds]
        arm = Arm(env.unwrapped.config, valve_tau_s=0.0)
    finally:
        env.close()
    ctl = ReachController(arm, SteadyMap.from_grid(arm, n_levels=levels))
    out = []
    for s, t in zip(seeds, targets, strict=True):
        arm.reset()
        err = 1000.0 * ctl.reach(t).error_m
        rec = {k: float("nan") for k in ("return", "advance_mm", "speed_mm_s", "glide_mm",
                                         "air_nl", "air_nl_per_m", "energy_j",
                                         "cost_of_transport", "command_hz",
                                         "command_kpa_mean")}
        rec.update(seed=int(s), steps=0, duration_s=float("nan"), failure="",
                   final_error_mm=err, success=float(err < SUCCESS_MM), condition="default",
                   policy="ReachController", budget_env_steps=None,
                   budget_note=f"steady map of {levels}^3 settles, ideal valves")
        out.append(rec)
    return out


def parse(argv):
    ap = argparse.ArgumentParser(prog="eval_policy.py", description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    add_arguments(ap)
    return _check(ap, ap.parse_args(argv))


def add_eval_parser(sub) -> None:
    """``hpam eval`` (the ``hpam.commands`` entry point)."""
    from hpam_core.cli import RawDescriptionHelpFormatter

    p = sub.add_parser("eval", help="rerun a training run's evaluation table beside the "
                       "baselines (no torch, no pickle)", description=__doc__,
                       formatter_class=RawDescriptionHelpFormatter)
    add_arguments(p)
    p.set_defaults(func=lambda args: run(_check(p, args)))


def main(argv=None) -> int:
    return run(parse(argv))


def run(args: argparse.Namespace) -> int:
    from hpam_core.infra.atomic import check_dir_target
    from hpam_robot.envs import make
    from hpam_robot.learning import runs
    from hpam_robot.learning.baselines import HAND_MADE, gait_policy
    from hpam_robot.learning.evaluation import (
        EVAL_SEED0,
        Candidate,
        EvalSpec,
        evaluate,
        format_table,
        spec_from_config,
        summarize,
    )
    from hpam_robot.learning.policy import load_run_policy

    log = print
    cfg, timing = {}, {}
    if args.run is not None:
        if not (args.run / "config.json").is_file():
            print(f"eval: {args.run}: no config.json (not a run directory)",
                  file=sys.stderr)
            return 2
        cfg = json.loads((args.run / "config.json").read_text())
        spec = spec_from_config(cfg)
        if (args.run / "timing.json").is_file():
            timing = json.loads((args.run / "timing.json").read_text())
    else:
        from hpam_robot.learning.evaluation import DEFAULT_RANDOMIZE
        spec = EvalSpec(args.env, randomize=DEFAULT_RANDOMIZE.get(args.env))
    default_out = None if args.run is None else args.run / (
        "evaluation" if args.stem == "policy" else f"evaluation-{Path(args.stem).name}")
    out = check_dir_target(args.out or default_out, "evaluation directory")
    out.mkdir(parents=True, exist_ok=True)
    kind = spec.kind
    run_seeds = (cfg.get("seeds") or {}).get("eval") or []
    seeds = (list(run_seeds) + [EVAL_SEED0[kind] + i for i in range(len(run_seeds), args.seeds)]
             )[:args.seeds]

    candidates = []
    if not args.no_policy:
        try:
            policy = load_run_policy(args.run, args.stem)
        except ValueError as e:
            print(f"eval: {e}", file=sys.stderr)
            return 2
        env = spec.make_env()
        shapes = (env.observation_space.shape, env.action_space.shape)
        env.close()
        if shapes != ((policy.obs_dim,), (policy.n_actions,)):
            print(f"eval: the policy maps {policy.obs_dim} observations to "
                  f"{policy.n_actions} actions; {spec.env_id} {spec.env_kwargs} (with the run's "
                  f"wrappers) observes {shapes[0]} and takes {shapes[1]}", file=sys.stderr)
            return 2
        algo = cfg.get("algo", "policy")
        note = (f"{algo}, {timing['env_steps']} env steps, {timing['wall_s'] / 60:.0f} min"
                if timing else algo)
        name, budget = f"{algo} ({args.run.name})", timing.get("env_steps")
        if args.stem != "policy":
            budget, wall_s = _checkpoint_budget(args.run, args.stem)
            name = f"{algo} ({args.run.name}, {Path(args.stem).name})"
            note = (f"{algo} checkpoint, {budget} env steps" if budget is not None else
                    f"{algo} checkpoint") + (f", {wall_s / 60:.1f} min" if wall_s else "")
        candidates.append(Candidate(name, policy.act, budget, note))
    cem_info = None
    if kind == "worm" and not args.no_baselines:
        probe = make(spec.env_id, **spec.env_kwargs).unwrapped  # the run's env (v0 too)
        n, pmax = probe.n, probe.p_kpa_max
        probe.close()
        candidates.append(Candidate("TravellingWave (hand-made)", gait_policy(HAND_MADE, n, pmax),
                                    0, "none"))
        if args.cem_budget_steps > 0:
            g, cem_info = _cem_candidate(spec, args, out, log)
            candidates.append(Candidate(
                "TravellingWave (CEM-tuned)", gait_policy(g, n, pmax), cem_info["env_steps"],
                f"CEM {cem_info['generations']} x {args.cem_population}, T {g.period_s:.3f} s, "
                f"lag {g.phase_lag:.3f}, duty {g.duty:.3f}, {g.pressure_kpa:.1f} kPa"))
    t0 = time.perf_counter()
    log(f"evaluating {len(candidates)} policies on {spec.env_id} {spec.env_kwargs}, seeds "
        f"{seeds[0]}..{seeds[-1]}", flush=True)
    records = evaluate(spec, candidates, seeds, randomized=args.randomized,
                       one_at_a_time=args.one_at_a_time, max_episode_steps=args.max_steps,
                       with_variants=args.variants, variant_seeds=args.variant_seeds, log=log)
    if kind == "arm" and args.reach_levels > 0 and not args.no_baselines:
        records += _reach_records(spec, seeds, args.reach_levels)
    wall = time.perf_counter() - t0
    rows = summarize(records)
    cols, cells = format_table(rows, kind)
    title = (f"# {spec.env_id} evaluation{f' of {args.run.name}' if args.run else ''}\n\n"
             f"Held-out seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} episodes per policy and "
             f"condition); mean +- std over the episodes; {wall:.0f} s of evaluation. Env "
             f"{spec.env_id} {spec.env_kwargs}"
             + (f", clock {list(spec.clock_periods_s)} s" if spec.clock_periods_s else "")
             + (f", incremental step {spec.incremental_step:g}" if spec.incremental_step else "")
             + (f"; randomised: {spec.randomize}" if args.randomized and spec.randomize else ""))
    text = runs.write_markdown_table(out / "table.md", cols, cells, title=title)
    runs.write_csv(out / "table.csv", list(rows[0]), [[r[k] for k in rows[0]] for r in rows])
    runs.write_csv(out / "episodes.csv", list(records[0]),
                   [[r.get(k, float("nan")) for k in records[0]] for r in records])
    runs.write_json(out / "evaluation.json", {"spec": spec.to_dict(), "seeds": seeds,
                                              "args": {k: str(v) for k, v in vars(args).items()
                                                       if k != "func"},
                                              "wall_s": wall, "cem": cem_info})
    print(text)
    print(json.dumps({"out": str(out)}))
    return 0

