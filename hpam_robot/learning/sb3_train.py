"""Training with stable-baselines3 on an hpam vector env: budget, progress, checkpoints, timing.

Imports stable-baselines3 (and torch) when called, not at module import: :func:`require_sb3`
tells a script whether the optional extra ``rl`` is installed.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from hpam_core.infra.atomic import atomic_target

from . import RL_INSTALL_HINT
from .sb3_vec import to_sb3

__all__ = ["evaluate_policy_fn", "ramp_attr", "require_sb3", "save_policy", "train"]


def require_sb3(prog: str) -> bool:
    """True if stable-baselines3 and torch import; else print the install command to stderr."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as e:
        print(f"{prog}: {RL_INSTALL_HINT}\n({e})", file=sys.stderr)
        return False
    return True


def save_policy(model, vecnorm, directory: Path, stem: str = "policy") -> Path:
    """``<stem>.zip`` (the model, for stable-baselines3), ``<stem>.vecnormalize.json`` (the
    observation and return statistics, :mod:`.normalization`: no pickle) and ``<stem>.npz`` (the
    deterministic policy as plain arrays, :mod:`.policy`: what an evaluation loads, without torch
    or pickle), each written atomically."""
    from .normalization import ObsNormalization, normalization_path, save_normalization
    from .policy import export_sb3, save_policy_npz

    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{stem}.zip"
    with atomic_target(path, suffix=".zip") as tmp:
        model.save(tmp)
    norm = None
    if vecnorm is not None:
        norm = ObsNormalization.from_vecnormalize(vecnorm)
        save_normalization(normalization_path(directory, stem), norm)
    save_policy_npz(directory / f"{stem}.npz", export_sb3(model, norm))
    return path


def train(algo: str, venv, *, run_dir: Path, seed: int, minutes: float | None,
          steps: int | None, checkpoint_min: float, algo_kwargs: dict,
          progress_s: float = 30.0, log=print, on_step=None):
    """Train ``algo`` ("PPO" or "SAC") on the Gymnasium vector env ``venv`` (through
    :func:`~hpam_robot.learning.sb3_vec.to_sb3` and ``VecNormalize``: observations normalised,
    rewards scaled) until ``steps`` env steps or ``minutes`` of wall time, whichever comes first.

    ``on_step(env_steps, adapter)``, if given, is called after every vector-env step (a schedule
    of the training env's parameters, e.g. :func:`ramp_attr`).

    Returns ``(model, vecnorm, adapter, timing)``; ``timing`` has the env steps, the wall time of
    the training, the time spent in the env (stepping and resetting) and the rest (the learner:
    policy inference, gradient updates, SB3's bookkeeping), and both rates."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    adapter = to_sb3(venv)
    vecnorm = VecNormalize(adapter, norm_obs=True, norm_reward=True, gamma=algo_kwargs.get(
        "gamma", 0.99))
    vecnorm.seed(seed)
    cls = {"PPO": sb3.PPO, "SAC": sb3.SAC}[algo]
    model = cls("MlpPolicy", vecnorm, seed=seed, verbose=0, device="cpu", **algo_kwargs)
    budget_s = None if minutes is None else 60.0 * minutes
    total = int(steps) if steps is not None else 10**12

    class Budget(BaseCallback):
        def _on_training_start(self) -> None:
            self.t0 = time.perf_counter()
            self.next_log = progress_s
            self.next_ckpt = 60.0 * checkpoint_min
            self.env_time0 = adapter.env_time_s
            if on_step is not None:
                on_step(adapter.env_steps, adapter)

        def _on_step(self) -> bool:
            t = time.perf_counter() - self.t0
            if on_step is not None:
                on_step(adapter.env_steps, adapter)
            if t >= self.next_log:
                self.next_log = (t // progress_s + 1) * progress_s  # one line per period
                eps = adapter.episodes[-20:]
                mean_r = np.mean([e["r"] for e in eps]) if eps else float("nan")
                env_s = adapter.env_time_s - self.env_time0
                log(f"  {adapter.env_steps:>9} env steps  {t:7.0f} s  episodes "
                    f"{len(adapter.episodes):>5}  return (last 20) {mean_r:9.2f}  "
                    f"{adapter.env_steps / t:7.0f} steps/s overall, env {env_s / t:4.0%} of "
                    f"the time ({adapter.env_steps / max(env_s, 1e-9):7.0f} steps/s in the env)",
                    flush=True)
            if t >= self.next_ckpt:
                self.next_ckpt = (t // (60.0 * checkpoint_min) + 1) * 60.0 * checkpoint_min
                save_policy(self.model, vecnorm, run_dir / "checkpoints",
                            f"policy_{adapter.env_steps}")
            return budget_s is None or t < budget_s

    cb = Budget()
    t0 = time.perf_counter()
    env0 = adapter.env_time_s
    model.learn(total_timesteps=total, callback=cb)
    wall = time.perf_counter() - t0
    env_s = adapter.env_time_s - env0
    timing = {"env_steps": adapter.env_steps, "episodes": len(adapter.episodes),
              "wall_s": wall, "env_time_s": env_s, "learner_time_s": wall - env_s,
              "steps_per_s_overall": adapter.env_steps / wall,
              "steps_per_s_env_only": adapter.env_steps / max(env_s, 1e-9),
              "num_envs": adapter.num_envs}
    return model, vecnorm, adapter, timing


def ramp_attr(name: str, final: float, over_steps: int, start: float = 0.0):
    """An ``on_step`` schedule for :func:`train`: sets the attribute ``name`` of every sub-env
    to ``start + (final - start) * min(1, env_steps / over_steps)`` (a curriculum: e.g. Worm-v2's
    ``air_cost_weight`` from 0 to its value, so that early random commands are not taught to
    stop drawing air before any gait is found). Writes only when the value changes by more than
    0.1 % of the range; returns the callable (its ``value`` attribute: the last value set)."""
    if not (isinstance(over_steps, (int, np.integer)) and over_steps >= 1):
        raise ValueError(f"over_steps must be an integer >= 1, got {over_steps!r}")
    tol = 1e-3 * abs(final - start)

    def on_step(env_steps: int, adapter) -> None:
        v = start + (final - start) * min(1.0, env_steps / over_steps)
        if on_step.value is None or abs(v - on_step.value) > tol or \
                (v == final and on_step.value != final):
            adapter.set_attr(name, v)
            on_step.value = v

    on_step.value = None
    return on_step


def evaluate_policy_fn(model, vecnorm):
    """The deterministic policy as ``obs (single env) -> action``, with the training's
    observation normalisation."""
    def act(obs):
        o = vecnorm.normalize_obs(np.asarray(obs)[None]) if vecnorm is not None else obs[None]
        a, _ = model.predict(o, deterministic=True)
        return np.asarray(a[0], dtype=np.float32)
    return act
