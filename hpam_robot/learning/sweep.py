"""Many trainings at once (seeds, settings, robots) as independent tasks on the executors the
design maps use (:func:`hpam_core.infra.executors.open_executor`: serial, a local process pool, Dask
on this machine or on a cluster given by its scheduler address), then one table.

A :class:`TrainTask` is one training and its evaluation: the trainer (a script such as
``examples/train_worm.py``, run as ``python SCRIPT ARGS --seed S --out RUN``, or an importable
``module:function`` called as ``function([*ARGS, "--seed", S, "--out", RUN])`` returning an
exit status), then ``hpam eval RUN`` (``examples/eval_policy.py``, called in the worker) on
the sweep's held-out seeds, the policy alone (a baseline is the same for every training seed).
The trainer's and the evaluation's output go to ``<sweep>/logs/<setting>-seed<S>.log``; a task
never raises: a failure is a status in its result. After the trainings, one baseline task per
setting evaluates the baselines (hand-made wave, CEM-tuned wave within the stated budget,
ReachController) on the env of that setting's first finished run, on the same seeds. :func:`collect` pools the evaluation episodes
of every training seed of a setting (mean +- std over training seeds x held-out seeds) and
tabulates the training cost of each run (env steps, wall time, env steps per second, env and
learner shares).

On a Dask cluster every worker must see the same checkout and the same ``<sweep>`` directory
(a shared file system): tasks pass paths, not files. Tasks run one per worker; a training's own
threads (``--threads``) add to that.
"""

from __future__ import annotations

import contextlib
import csv
import importlib
import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

__all__ = ["TrainTask", "collect", "make_tasks", "run_sweep", "run_task"]

EVAL_MAIN = "hpam_robot.learning.eval_command:main"  # examples/eval_policy.py, hpam eval


@dataclass(frozen=True)
class TrainTask:
    """One training and its evaluation (see the module docstring).

    setting   label of the setting (robot, hyperparameters: everything but the seed)
    trainer   a script path (``.py``) or ``module:function``
    argv      the trainer's arguments (without ``--seed`` and ``--out``)
    seed      the training seed
    out       the run directory (``<sweep>/<setting>/seed<seed>``)
    log       the log file
    eval_argv the evaluation's arguments after ``RUN`` (None: no evaluation)
    """

    setting: str
    trainer: str
    argv: tuple
    seed: int
    out: str
    log: str
    eval_argv: tuple | None = ("--no-baselines",)


def _call(target: str, argv: list, log_path: Path) -> int:
    """Run a trainer or the evaluation: a script as a subprocess, a ``module:function`` here;
    the output goes to the log."""
    with open(log_path, "a", encoding="utf-8") as log:
        log.write(f"$ {target} {' '.join(argv)}\n")
        log.flush()
        if target.endswith(".py"):
            env = {**os.environ, "PYTHONUNBUFFERED": "1"}
            return subprocess.run([sys.executable, target, *argv], stdout=log,
                                  stderr=subprocess.STDOUT, env=env, check=False).returncode
        mod, _, fn = target.partition(":")
        func = getattr(importlib.import_module(mod), fn)
        with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            return int(func(list(argv)) or 0)


def run_task(task: TrainTask) -> dict:
    """Train and evaluate; the result (never raises): status ``ok``, ``train failed`` or
    ``eval failed``, the exit codes, the wall times and the paths."""
    log = Path(task.log)
    log.parent.mkdir(parents=True, exist_ok=True)
    res = {**asdict(task), "status": "ok", "train_rc": None, "eval_rc": None,
           "train_wall_s": None, "eval_wall_s": None, "host": os.uname().nodename,
           "pid": os.getpid()}
    t0 = time.perf_counter()
    try:
        rc = _call(task.trainer, [*task.argv, "--seed", str(task.seed), "--out", task.out], log)
    except Exception as e:  # noqa: BLE001 (a trainer that raises: a status, not a lost sweep)
        rc = f"{type(e).__name__}: {e}"
    res["train_rc"], res["train_wall_s"] = rc, time.perf_counter() - t0
    if rc != 0:
        res["status"] = "train failed"
        return res
    if task.eval_argv is not None:
        t0 = time.perf_counter()
        rc = _call(EVAL_MAIN, [task.out, *task.eval_argv], log)
        res["eval_rc"], res["eval_wall_s"] = rc, time.perf_counter() - t0
        if rc != 0:
            res["status"] = "eval failed"
    return res


def _check_label(label: str) -> str:
    if not label or not all(c.isalnum() or c in "-_." for c in label):
        raise ValueError(f"setting label must be letters, digits, '-', '_' or '.', got {label!r}")
    return label


def make_tasks(settings: dict, seeds: Sequence[int], sweep_dir, *, eval_seeds: int = 10,
               max_steps: int | None = None) -> list[TrainTask]:
    """One task per (setting, seed). ``settings``: ``{label: (trainer, argv)}``."""
    if not settings:
        raise ValueError("settings must hold at least one setting")
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct and at least one, got {list(seeds)!r}")
    sweep_dir = Path(sweep_dir)
    ev = ("--no-baselines", "--seeds", str(int(eval_seeds)))
    if max_steps is not None:
        ev += ("--max-steps", str(int(max_steps)))
    return [TrainTask(setting=_check_label(label), trainer=str(trainer), argv=tuple(argv),
                      seed=int(s), out=str(sweep_dir / label / f"seed{s}"),
                      log=str(sweep_dir / "logs" / f"{label}-seed{s}.log"), eval_argv=ev)
            for label, (trainer, argv) in settings.items() for s in seeds]


def _baseline_task(setting: str, run: str, sweep_dir: Path, eval_argv: tuple) -> TrainTask:
    """The baselines of a setting: eval_policy on its first finished run, --no-policy."""
    return TrainTask(setting=setting, trainer=EVAL_MAIN,
                     argv=(run, "--no-policy", *eval_argv), seed=-1,
                     out=str(sweep_dir / setting / "baselines"),
                     log=str(sweep_dir / "logs" / f"{setting}-baselines.log"), eval_argv=None)


def _run_baseline(task: TrainTask) -> dict:
    log = Path(task.log)
    log.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    try:
        rc = _call(task.trainer, [*task.argv, "--out", task.out], log)
    except Exception as e:  # noqa: BLE001 (a status in the result, as run_task)
        rc = f"{type(e).__name__}: {e}"
    return {**asdict(task), "status": "ok" if rc == 0 else "eval failed", "eval_rc": rc,
            "eval_wall_s": time.perf_counter() - t0}


def run_sweep(tasks: Sequence[TrainTask], sweep_dir, *, engine: str = "process",
              workers: int | None = None, scheduler: str | None = None,
              baseline_argv: tuple | None = ("--cem-budget-steps", "16000"), log=print) -> dict:
    """Run the tasks on an executor (one per worker), then the baselines of each setting (with
    ``baseline_argv`` after ``--no-policy``; None: none), then :func:`collect`. Writes
    ``<sweep>/sweep.json`` (every task's result) and ``<sweep>/table.md``; returns
    ``{"results", "baselines", "table"}``."""
    from hpam_core.infra.executors import open_executor

    from . import runs

    sweep_dir = Path(sweep_dir)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results, base = [], []
    with open_executor(engine, workers=workers, scheduler=scheduler) as ex:
        log(f"sweep: {len(tasks)} trainings on {ex.engine} ({ex.workers} workers) -> "
            f"{sweep_dir}", flush=True)
        futs = {ex.submit(run_task, t): t for t in tasks}
        for f in as_completed(futs):
            r = f.result()
            results.append(r)
            log(f"  [{len(results)}/{len(tasks)}] {r['setting']} seed {r['seed']}: {r['status']}"
                f" (train {r['train_wall_s']:.0f} s"
                + (f", eval {r['eval_wall_s']:.0f} s" if r["eval_wall_s"] is not None else "")
                + f") {time.perf_counter() - t0:.0f} s", flush=True)
        if baseline_argv is not None:
            firsts = {}
            for t in tasks:  # the setting's first finished run, in task order
                ok = [r for r in results if r["out"] == t.out and r["status"] == "ok"]
                if ok and t.setting not in firsts:
                    firsts[t.setting] = t
            btasks = [_baseline_task(s, t.out, sweep_dir,
                                     (*baseline_argv, *_seed_args(t.eval_argv)))
                      for s, t in firsts.items()]
            for f in as_completed([ex.submit(_run_baseline, b) for b in btasks]):
                r = f.result()
                base.append(r)
                log(f"  baselines of {r['setting']}: {r['status']} ({r['eval_wall_s']:.0f} s)",
                    flush=True)
    key = {t.out: i for i, t in enumerate(tasks)}
    results.sort(key=lambda r: key[r["out"]])
    runs.write_json(sweep_dir / "sweep.json", {"tasks": results, "baselines": base,
                                               "engine": engine, "scheduler": scheduler,
                                               "wall_s": time.perf_counter() - t0})
    table = collect(sweep_dir, results, base)
    return {"results": results, "baselines": base, "table": table}


def _seed_args(eval_argv) -> tuple:
    """The held-out seeds and episode length of the trainings' evaluation, for the baselines."""
    out, a = [], list(eval_argv or ())
    for flag in ("--seeds", "--max-steps"):
        if flag in a:
            out += [flag, a[a.index(flag) + 1]]
    return tuple(out)


def _episodes(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if k not in ("condition", "policy", "failure", "budget_note"):
                try:
                    r[k] = float(v) if v not in ("", "None") else None
                except ValueError:
                    continue
                if k in ("seed", "steps", "budget_env_steps") and r[k] is not None:
                    r[k] = int(r[k])
    return rows


def collect(sweep_dir, results: Sequence[dict], baselines: Sequence[dict] = ()) -> str:
    """The sweep's tables (Markdown, also written to ``<sweep>/table.md``): the evaluation pooled
    over each setting's training seeds (the policy named by its algorithm), the baselines beside
    it, and each run's training cost."""
    from hpam_core.infra.atomic import atomic_write

    from .evaluation import format_table, robot_kind, summarize

    sweep_dir = Path(sweep_dir)
    by_kind: dict[str, list] = {}
    cost = []
    for r in list(results) + list(baselines):
        if r["status"] != "ok":
            continue
        run = Path(r["out"])
        ev = run / "evaluation" if r["seed"] >= 0 else run
        if not (ev / "episodes.csv").is_file():
            continue
        spec = json.loads((ev / "evaluation.json").read_text())["spec"]
        recs = _episodes(ev / "episodes.csv")
        for e in recs:
            e["setting"] = r["setting"]
            if r["seed"] >= 0:  # a trained policy: one row over its training seeds
                e["policy"] = e["policy"].rsplit(" (", 1)[0] + " (seeds pooled)"
                e["budget_env_steps"] = "per run"
                e["budget_note"] = ""
        by_kind.setdefault(robot_kind(spec["env_id"]), []).extend(recs)
        if r["seed"] >= 0 and (run / "timing.json").is_file():
            t = json.loads((run / "timing.json").read_text())
            w = float(t.get("wall_s") or float("nan"))
            cost.append([r["setting"], r["seed"], t.get("env_steps"), f"{w / 60:.1f}",
                         f"{t.get('steps_per_s_overall', float('nan')):.0f}",
                         f"{t.get('steps_per_s_env_only', float('nan')):.0f}",
                         f"{t.get('env_time_s', float('nan')) / w:.0%}",
                         f"{t.get('learner_time_s', float('nan')) / w:.0%}"])
    parts = [f"# Sweep {sweep_dir.name}\n",
             (f"{sum(r['status'] == 'ok' for r in results)} of {len(results)} trainings "
              "finished; mean +- std over training seeds x held-out seeds.\n")]
    keys = ("setting", "condition", "policy")
    for kind, recs in by_kind.items():
        recs.sort(key=lambda e: (e["setting"], e["condition"] != "default", e["condition"]))
        cols, cells = format_table(summarize(recs, keys), kind, keys)
        parts.append(_md(cols, cells))
    if cost:
        parts.append("Training cost (env steps per second during training; env and learner "
                     "shares of the wall time)\n")
        parts.append(_md(["setting", "seed", "env steps", "wall min", "steps/s overall",
                          "steps/s in env", "env share", "learner share"], cost))
    failed = [r for r in results if r["status"] != "ok"]
    if failed:
        parts.append("Failed: " + ", ".join(f"{r['setting']} seed {r['seed']} ({r['status']}, "
                                             f"log {r['log']})" for r in failed) + "\n")
    text = "\n".join(parts)
    with atomic_write(sweep_dir / "table.md") as f:
        f.write(text.encode())
    return text


def _md(cols, cells) -> str:
    return "\n".join(["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
                     + ["| " + " | ".join(str(c) for c in row) + " |" for row in cells]) + "\n"
