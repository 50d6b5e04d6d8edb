"""A training run's directory: config and seeds, training curve (CSV and PNG), evaluation table.

Layout (one directory per run, written by ``examples/train_worm.py`` and ``train_arm.py``)::

    <run>/config.json        every argument, the seeds, versions, the env kwargs
    <run>/policy.zip         the trained policy (stable-baselines3; its loader unpickles parts)
    <run>/policy.vecnormalize.json  the observation normalisation (:mod:`.normalization`)
    <run>/policy.npz         the deterministic policy as plain arrays (:mod:`.policy`): what an
                             evaluation loads, without torch or pickle
    <run>/checkpoints/       policy and normalisation every --checkpoint-min minutes
    <run>/curve.csv          one row per finished training episode: env_steps, wall_s,
                             env_time_s, return, length
    <run>/curve.png          return against env steps and against wall time
    <run>/timing.json        env steps, wall, env and learner time, steps/s
    <run>/eval.csv, eval.md  the evaluation table on held-out seeds, policy beside baselines
    <run>/eval_episodes.csv  one row per evaluation episode (seed, return or final error, ...)
    <run>/eval.rrd           an evaluation episode of the policy (``hpam replay <run>/eval.rrd``)

Every file is written atomically (:mod:`hpam_core.infra.atomic`).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hpam_core.infra.atomic import atomic_write, check_dir_target, save_figure

__all__ = ["CURVE_COLUMNS", "make_run_dir", "plot_curve", "smoothed", "write_csv", "write_json",
           "write_markdown_table"]

CURVE_COLUMNS = ("env_steps", "wall_s", "env_time_s", "return", "length")


def make_run_dir(path, overwrite: bool = False) -> Path:
    """Create the run directory; an existing non-empty one is refused unless ``overwrite``."""
    path = check_dir_target(path, "run directory")
    if path.exists() and any(path.iterdir()) and not overwrite:
        raise ValueError(f"run directory {str(path)!r} exists and is not empty (pass "
                         "--overwrite, or another --out)")
    (path / "checkpoints").mkdir(parents=True, exist_ok=True)
    return path


def write_json(path, obj) -> None:
    with atomic_write(path) as f:
        f.write((json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n").encode())


def write_csv(path, columns: Sequence[str], rows: Sequence[Sequence]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(columns)
    w.writerows(rows)
    with atomic_write(path) as f:
        f.write(buf.getvalue().encode())


def write_markdown_table(path, columns: Sequence[str], rows: Sequence[Sequence],
                         title: str = "") -> str:
    """Write (and return) a Markdown table; floats with 4 significant digits."""
    def cell(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)
    lines = ([f"{title}", ""] if title else []) + [
        "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    text = "\n".join(lines) + "\n"
    with atomic_write(path) as f:
        f.write(text.encode())
    return text


def smoothed(y, window: int) -> np.ndarray:
    """Trailing mean over ``window`` points (fewer at the start)."""
    y = np.asarray(y, dtype=float)
    if y.size == 0:
        return y
    c = np.cumsum(np.insert(y, 0, 0.0))
    idx = np.arange(1, y.size + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def plot_curve(path, episodes: Sequence[dict], *, title: str, baselines: dict | None = None,
               window: int = 20) -> bool:
    """PNG of episode return against env steps and against wall time (raw points and a trailing
    mean over ``window`` episodes), with horizontal lines at ``baselines`` ({label: return}).
    Returns False (and writes nothing) without matplotlib."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    r = np.array([e["r"] for e in episodes], dtype=float)
    xs = {"env steps": np.array([e["env_steps"] for e in episodes], dtype=float),
          "wall time (s)": np.array([e["wall_s"] for e in episodes], dtype=float)}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, (label, x) in zip(axes, xs.items(), strict=True):
        ax.plot(x, r, ".", ms=2, alpha=0.3, color="C0")
        ax.plot(x, smoothed(r, window), color="C0", label=f"policy (mean of {window})")
        for i, (name, value) in enumerate((baselines or {}).items()):
            ax.axhline(value, color=f"C{i + 1}", ls="--", label=name)
        ax.set_xlabel(label)
        ax.set_xlim(left=0.0)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("episode return")
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)
    return True
