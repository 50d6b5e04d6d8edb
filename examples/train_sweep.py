"""Many trainings at once: seeds x settings (robots, hyperparameters) as independent tasks on
the executors of the design maps (serial, a local process pool, Dask locally or on a cluster
with ``--scheduler``), each evaluated on the same held-out seeds, then the baselines of each
setting, and one table (:mod:`hpam_robot.learning.sweep`).

A setting is ``LABEL=TRAINER ARGS...``: the trainer script (or ``module:function``) and its
arguments, without ``--seed`` and ``--out`` (the sweep gives them: ``--seed S --out
<out>/LABEL/seedS``). Every setting runs with every ``--seeds``. The sweep directory gets the run
directories, ``logs/``, ``sweep.json`` (each task's status, exit codes, wall times, host) and
``table.md`` (the evaluation pooled over training seeds x held-out seeds, the baselines, each
run's training cost).

    .venv/bin/python examples/train_sweep.py --out runs/sweep-v2 --seeds 0 1 2 \\
        --setting "worm-v2=examples/train_worm.py --env hpam/Worm-v2 --minutes 10 --threads 1" \\
        --setting "arm-v2=examples/train_arm.py --env hpam/Arm-v2 --minutes 10 --threads 1" \\
        [--engine process --workers 2 | --scheduler tcp://HOST:8786] [--eval-seeds 10]
        [--cem-budget-steps 16000]
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def parse_setting(text: str):
    label, sep, rest = text.partition("=")
    words = shlex.split(rest)
    if not sep or not words:
        raise ValueError(f"--setting must be LABEL=TRAINER ARGS..., got {text!r}")
    trainer = words[0]
    if trainer.endswith(".py"):
        path = Path(trainer) if Path(trainer).is_absolute() else Path.cwd() / trainer
        if not path.is_file():
            raise ValueError(f"--setting {label}: no trainer script {trainer!r}")
        trainer = str(path.resolve())
    elif ":" not in trainer:
        raise ValueError(f"--setting {label}: the trainer must be a .py script or "
                         f"module:function, got {trainer!r}")
    return label.strip(), (trainer, words[1:])


def main(argv=None) -> int:
    from hpam_core.infra.executors import ENGINES

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--setting", action="append", required=True, metavar="LABEL=TRAINER ARGS")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--out", type=Path, required=True, help="the sweep directory")
    ap.add_argument("--engine", choices=ENGINES, default="process")
    ap.add_argument("--workers", type=int, default=None, help="default: the CPU count")
    ap.add_argument("--scheduler", default=None, help="a running Dask scheduler's address")
    ap.add_argument("--eval-seeds", type=int, default=10, help="held-out seeds per training")
    ap.add_argument("--max-steps", type=int, default=None,
                    help="evaluation episode length (default: the run's)")
    ap.add_argument("--cem-budget-steps", type=int, default=16_000,
                    help="the CEM baseline's budget (worm; 0: no CEM)")
    ap.add_argument("--no-baselines", action="store_true")
    args = ap.parse_args(argv)
    from hpam_robot.learning.sweep import make_tasks, run_sweep

    try:
        settings = dict(parse_setting(s) for s in args.setting)
        if len(settings) != len(args.setting):
            raise ValueError("--setting labels must be distinct")
        tasks = make_tasks(settings, args.seeds, args.out, eval_seeds=args.eval_seeds,
                           max_steps=args.max_steps)
    except ValueError as e:
        ap.error(str(e))
    res = run_sweep(tasks, args.out, engine=args.engine, workers=args.workers,
                    scheduler=args.scheduler,
                    baseline_argv=None if args.no_baselines else
                    ("--cem-budget-steps", str(args.cem_budget_steps)))
    print(res["table"])
    return 0 if all(r["status"] == "ok" for r in res["results"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
