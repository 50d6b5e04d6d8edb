"""A Gymnasium vector env seen through stable-baselines3's ``VecEnv`` interface.

The two APIs differ in what a step returns when an episode ends:

- stable-baselines3 (``VecEnv.step_wait``) resets a finished sub-env in the same step: it returns
  ``dones[i] = True``, the *reset's* first observation in ``obs[i]``, and the episode's last
  observation in ``infos[i]["terminal_observation"]`` (``infos[i]["TimeLimit.truncated"]`` tells
  a time limit from a termination, for bootstrapping); ``reset()`` returns only observations
  (their infos are in ``reset_infos``) and takes seeds and options set before by ``seed()`` and
  ``set_options()``. Infos are a list of dicts, one per sub-env.
- Gymnasium 1.x vector envs (the native hpam vector envs of :mod:`hpam_robot.envs.vector`,
  ``SyncVectorEnv`` and ``AsyncVectorEnv`` by default) autoreset on the *next* step
  (``AutoresetMode.NEXT_STEP``): the step that ends an episode returns its last observation, and
  the following ``step`` resets that sub-env, ignoring its action, with reward 0. Infos are one
  dict of arrays with ``_key`` masks.

:class:`GymToSB3VecEnv` translates exactly: after a step in which sub-envs ended, it resets those
sub-envs at once (``reset(options={"reset_mask": done})``, no seed: each sub-env's random stream
goes on as in Gymnasium's own autoreset), so the vector env never takes its autoreset step and no
transition is lost or invented. Envs in ``AutoresetMode.SAME_STEP`` are read from their
``final_obs``/``final_info``; ``DISABLED`` is handled as NEXT_STEP. The observation
sequence is then that of Gymnasium's SAME_STEP mode (``tests/robot/learning/test_sb3_vec.py``
checks it bit for bit, without stable-baselines3 installed).

The class is duck-typed (no stable-baselines3 import); :func:`to_sb3` returns an instance of a
subclass that also derives from ``stable_baselines3.common.vec_env.VecEnv`` (imported there),
which is what SB3's algorithms and wrappers (``VecNormalize``) require.

The adapter also counts what a training run reports: env steps, the wall time spent inside the
vector env (``env_time_s``: stepping and resetting; the rest of a run is the learner's), and every
finished episode (return ``r``, length ``l``, and at its end the env steps, the env time and the
wall time since the adapter was made) in ``episodes``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

__all__ = ["GymToSB3VecEnv", "make_training_vec", "split_infos", "to_sb3"]


def split_infos(info: dict, n: int) -> list[dict]:
    """Gymnasium's vector info (dict of arrays with ``_key`` masks, nested dicts alike) as
    stable-baselines3's list of ``n`` dicts; a key is in dict i only where its mask is set."""
    out: list[dict] = [{} for _ in range(n)]
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info.get("_" + key, np.ones(n, dtype=bool))
        if isinstance(value, dict):
            parts = split_infos(value, n)
            for i in np.flatnonzero(mask):
                out[i][key] = parts[i]
        else:
            for i in np.flatnonzero(mask):
                out[i][key] = value[i]
    return out


class GymToSB3VecEnv:
    """stable-baselines3's VecEnv interface over a Gymnasium vector env (see the module docstring).

    Parameters
    ----------
    venv : gymnasium.vector.VectorEnv
        With ``metadata["autoreset_mode"]`` NEXT_STEP (the default), SAME_STEP or DISABLED. The
        adapter owns it (``close`` closes it).
    clock : callable
        Seconds, for ``env_time_s`` (``time.perf_counter``).
    """

    def __init__(self, venv, *, clock=time.perf_counter) -> None:
        self.venv = venv
        self.num_envs = n = int(venv.num_envs)
        self.observation_space = venv.single_observation_space
        self.action_space = venv.single_action_space
        mode = venv.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        self.autoreset_mode = AutoresetMode(mode) if isinstance(mode, str) else mode
        self.render_mode = None
        self.metadata = dict(venv.metadata)
        self.reset_infos: list[dict] = [{} for _ in range(n)]
        self._seeds: list[int | None] = [None] * n
        self._options: list[dict] = [{} for _ in range(n)]
        self._actions = None
        self._clock = clock
        self.env_steps = 0
        self.env_time_s = 0.0
        self.episodes: list[dict] = []
        self._t0 = clock()
        self._ret = np.zeros(n)
        self._len = np.zeros(n, dtype=np.int64)

    # ---- seeds and options for the next reset (stable-baselines3's VecEnv API) -----------------
    def seed(self, seed: int | None = None) -> list[int | None]:
        """Seeds of the next ``reset``: ``seed + i`` for sub-env i (None: unseeded)."""
        self._seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        return list(self._seeds)

    def set_options(self, options: dict | list[dict] | None = None) -> None:
        """Options of the next ``reset`` (the same for every sub-env: a Gymnasium vector env
        takes one options dict)."""
        if isinstance(options, list):
            if any(o != options[0] for o in options):
                raise ValueError("options: a Gymnasium vector env takes one options dict for "
                                 "every sub-env; got different ones")
            options = options[0] if options else {}
        self._options = [dict(options or {}) for _ in range(self.num_envs)]

    # ---- stepping ------------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        t0 = self._clock()
        obs, info = self.venv.reset(seed=seeds, options=dict(self._options[0]) or None)
        self.env_time_s += self._clock() - t0
        self.reset_infos = split_infos(info, self.num_envs)
        self._seeds = [None] * self.num_envs
        self._options = [{} for _ in range(self.num_envs)]
        self._ret[:] = 0.0
        self._len[:] = 0
        return obs

    def step_async(self, actions) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        t0 = self._clock()
        obs, rewards, terms, truncs, info = self.venv.step(self._actions)
        obs = np.array(obs, copy=True)
        rewards = np.asarray(rewards, dtype=np.float64)
        terms, truncs = np.asarray(terms, dtype=bool), np.asarray(truncs, dtype=bool)
        dones = terms | truncs
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            infos = split_infos(info, self.num_envs)
            if dones.any():
                final = split_infos(info["final_info"], self.num_envs)
                for i in np.flatnonzero(dones):
                    self.reset_infos[i] = {k: v for k, v in infos[i].items()
                                           if k not in ("final_obs", "final_info")}
                    infos[i] = final[i]
                    infos[i]["terminal_observation"] = info["final_obs"][i]
        else:  # NEXT_STEP (or DISABLED): reset the finished sub-envs now
            infos = split_infos(info, self.num_envs)
            if dones.any():
                reset_obs, reset_info = self.venv.reset(options={"reset_mask": dones.copy()})
                rinfos = split_infos(reset_info, self.num_envs)
                for i in np.flatnonzero(dones):
                    infos[i]["terminal_observation"] = obs[i].copy()
                    obs[i] = reset_obs[i]
                    self.reset_infos[i] = rinfos[i]
        self.env_time_s += self._clock() - t0
        self.env_steps += self.num_envs
        self._ret += rewards
        self._len += 1
        for i in range(self.num_envs):
            infos[i]["TimeLimit.truncated"] = bool(truncs[i] and not terms[i])
            if dones[i]:
                ep = {"r": float(self._ret[i]), "l": int(self._len[i]),
                      "env_steps": self.env_steps, "env_time_s": self.env_time_s,
                      "wall_s": self._clock() - self._t0}
                infos[i]["episode"] = {"r": ep["r"], "l": ep["l"], "t": ep["env_time_s"]}
                self.episodes.append(ep)
                self._ret[i] = 0.0
                self._len[i] = 0
        return obs, rewards, dones, infos

    def step(self, actions):
        self.step_async(actions)
        return self.step_wait()

    def close(self) -> None:
        self.venv.close()

    # ---- attributes of the sub-envs ------------------------------------------------------------
    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def _sub_envs(self):
        # SyncVectorEnv and the native vector envs, under any VectorWrapper (observation wrappers)
        envs = getattr(getattr(self.venv, "unwrapped", self.venv), "envs", None)
        if envs is None:
            raise AttributeError("this vector env does not expose its sub-envs (envs)")
        return envs

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        envs = self._sub_envs()
        return [getattr(envs[i].unwrapped if hasattr(envs[i], "unwrapped") else envs[i],
                        attr_name) for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        envs = self._sub_envs()
        for i in self._indices(indices):
            setattr(envs[i].unwrapped, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        envs = self._sub_envs()
        return [getattr(envs[i], method_name)(*args, **kwargs) for i in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        out = []
        envs = getattr(getattr(self.venv, "unwrapped", self.venv), "envs", None)
        for i in self._indices(indices):
            e, found = (envs[i] if envs is not None else None), False
            while e is not None and not found:
                found = isinstance(e, wrapper_class)
                e = getattr(e, "env", None)
            out.append(found)
        return out

    def get_images(self) -> list:
        return [None] * self.num_envs

    def render(self, mode: str | None = None):
        return None


def to_sb3(venv) -> GymToSB3VecEnv:
    """``venv`` as an instance of :class:`GymToSB3VecEnv` that is also a
    ``stable_baselines3.common.vec_env.VecEnv`` (imports stable-baselines3; ImportError without
    it)."""
    from stable_baselines3.common.vec_env import VecEnv

    cls = type("SB3GymVecEnv", (GymToSB3VecEnv, VecEnv), {})
    return cls(venv)


def make_training_vec(env_id: str, num_envs: int, *, num_threads: int = 1,
                      randomize: dict | None = None, **env_kwargs):
    """The vector env a training runs on, and its Gymnasium vectorization mode.

    The native ``mujoco.batch`` vector env (``num_threads`` threads) unless ``randomize`` is
    given: its worlds share one model, so it refuses per-episode physics, and randomised training
    runs on a ``SyncVectorEnv``. ``env_id`` is the caller's choice, an older version too
    (made without Gymnasium's "out of date" warning: :func:`hpam_robot.envs.make_vec`).
    Returns ``(venv, mode)``."""
    from hpam_robot.envs import make_vec

    if randomize:
        mode, kw = "sync", {"randomize": randomize}
    else:
        mode, kw = "vector_entry_point", {"num_threads": num_threads}
    return make_vec(env_id, num_envs=num_envs, vectorization_mode=mode, **kw,
                    **env_kwargs), mode
