"""The baselines a learned worm policy is judged against, on the same env and evaluation.

- the hand-made gait :data:`HAND_MADE`: :class:`~hpam_robot.control.gait.TravellingWave` at its
  defaults (period 1 s, lag 1/6, duty 1/3, 50 kPa), no tuning (0 env steps);
- an open-loop travelling wave tuned by the cross-entropy method (:func:`cem`) over period T
  (searched in log T over [0.1, 4] s: down to 5 control steps of 0.02 s a period, past the
  5.9 Hz of the Worm-v2 policy that learned a gait), phase lag ([0, 0.5] cycles), duty ([0.05, 0.95]) and
  pressure (a fraction of p_max, [0.1, 1]), with a stated budget of env steps
  (:func:`cem_within_budget`). Every gait of a generation runs on the same reset seed (common
  random numbers: the objective is deterministic); the Gaussian starts at the hand-made gait and
  is refitted to the elite.

A gait is a policy of the evaluation through :func:`gait_policy` (``act(obs, info)``, open loop in
``info["time_s"]``). Works on any hpam worm env id (v0, v1, v2): the envs are built by
``hpam_robot.envs.make(env_id, **env_kwargs)`` (Gymnasium's make, without its "out of date"
warning for an older version given on purpose); the default is the newest, Worm-v2.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from hpam_robot.control.gait import TravellingWave

__all__ = ["CEM_NAMES", "HAND_MADE", "cem", "cem_within_budget", "evaluate_gaits", "gait_action",
           "gait_policy", "make_gait_vec", "to_gait", "to_params"]

HAND_MADE = TravellingWave()  # period 1 s, lag 1/6, duty 1/3, 50 kPa
CEM_NAMES = ("period_s", "phase_lag", "duty", "pressure_frac")
LO = np.array([math.log(0.1), 0.0, 0.05, 0.1])
HI = np.array([math.log(4.0), 0.5, 0.95, 1.0])


def gait_action(gait: TravellingWave, t_s, n: int, p_kpa_max: float) -> np.ndarray:
    """Normalised action(s) of a gait at env time(s) t_s: shape (n,) or (len(t_s), n)
    (a = 2 p / p_max - 1, the command capped at p_max)."""
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    p = np.array([gait.command_kpa(ti, n) for ti in t])
    a = (2.0 * np.minimum(p, p_kpa_max) / p_kpa_max - 1.0).astype(np.float32)
    return a[0] if np.ndim(t_s) == 0 else a


def gait_policy(gait: TravellingWave, n: int, p_kpa_max: float):
    """The gait as ``act(obs, info) -> action`` (open loop in ``info["time_s"]``)."""
    def act(obs, info):
        return gait_action(gait, info["time_s"], n, p_kpa_max)
    return act


def to_gait(x: np.ndarray, p_kpa_max: float) -> TravellingWave:
    x = np.clip(x, LO, HI)
    return TravellingWave(period_s=math.exp(x[0]), phase_lag=x[1], duty=x[2],
                          pressure_kpa=x[3] * p_kpa_max)


def to_params(g: TravellingWave, p_kpa_max: float) -> np.ndarray:
    return np.array([math.log(g.period_s), g.phase_lag, g.duty, g.pressure_kpa / p_kpa_max])


def make_gait_vec(n_envs: int, sync: bool = True, env_id: str = "hpam/Worm-v2",
                  **env_kwargs) -> gym.vector.VectorEnv:
    """A Sync (or Async) vector env of ``n_envs`` single envs ``make(env_id, ...)``
    (:func:`hpam_robot.envs.make`: an older version given on purpose does not warn)."""
    from hpam_robot.envs import make

    fns = [lambda: make(env_id, **env_kwargs)] * n_envs
    return (gym.vector.SyncVectorEnv if sync else gym.vector.AsyncVectorEnv)(fns)


def evaluate_gaits(venv: gym.vector.VectorEnv, gaits: list, seeds: list[int], *,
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
            a = np.stack([gait_action(gi, ti, n, pmax) for gi, ti in zip(g, t, strict=True)])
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
    """CEM over the gait parameters; returns the best gait, its return, the history and the
    number of episodes run."""
    if not (isinstance(population, int) and population >= 1):
        raise ValueError(f"population must be an integer >= 1, got {population!r}")
    if not (isinstance(elite, int) and 1 <= elite <= population):
        raise ValueError(f"elite must be an integer in [1, population], got {elite!r}")
    pmax = venv.get_attr("p_kpa_max")[0]
    rng = np.random.default_rng(seed)
    mean = to_params(HAND_MADE, pmax)
    std = np.array([0.5, 0.12, 0.2, 0.3])
    floor = 0.02 * (HI - LO)
    best_x, best_r, history, n_episodes = mean.copy(), -np.inf, [], 0
    log(f"{'gen':>3} {'best':>8} {'mean':>8} {'elite':>8} | "
        + " ".join(f"{s:>13}" for s in CEM_NAMES) + "  (mean of the refitted Gaussian)")
    for gen in range(generations):
        xs = np.clip(mean + std * rng.standard_normal((population, 4)), LO, HI)
        xs[0] = np.clip(mean, LO, HI)  # the current mean is always evaluated
        r = evaluate_gaits(venv, [to_gait(x, pmax) for x in xs], [seed] * population)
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


def cem_within_budget(env_id: str, env_kwargs: dict, *, budget_env_steps: int,
                      episode_steps: int, population: int = 8, elite: int | None = None,
                      seed: int = 0, n_envs: int = 1, log=lambda *a: None) -> dict:
    """CEM with as many generations as ``budget_env_steps`` allows (each generation costs
    ``population * episode_steps`` env steps; episodes that end early are counted in full, so
    the budget is an upper bound). Returns :func:`cem`'s result with ``generations``,
    ``env_steps`` (the budget used) and ``budget_env_steps``; ValueError if the budget does not
    buy one generation."""
    for name, v in (("budget_env_steps", budget_env_steps), ("episode_steps", episode_steps),
                    ("population", population), ("n_envs", n_envs)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    per_gen = population * episode_steps
    generations = int(budget_env_steps) // per_gen
    if generations < 1:
        raise ValueError(f"budget_env_steps {budget_env_steps} buys no generation "
                         f"(population {population} x {episode_steps} steps = {per_gen})")
    elite = max(1, population // 3) if elite is None else elite
    venv = make_gait_vec(min(n_envs, population), True, env_id,
                         max_episode_steps=episode_steps, **env_kwargs)
    try:
        res = cem(venv, generations=generations, population=population, elite=elite, seed=seed,
                  log=log)
    finally:
        venv.close()
    res.update(generations=generations, env_steps=res["episodes"] * episode_steps,
               budget_env_steps=int(budget_env_steps), population=population, elite=elite,
               seed=seed)
    return res
