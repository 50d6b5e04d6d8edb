"""Native Gymnasium vector envs of the hpam robots: many worlds stepped on threads by
:class:`mujoco.batch.Batch`.

``gymnasium.make_vec("hpam/Worm-v0", num_envs=64, vectorization_mode="vector_entry_point")``
(and ``hpam/Arm-v0``) builds a :class:`WormVectorEnv` (:class:`ArmVectorEnv`). It holds
``num_envs`` single envs (their robots' MjData, the observation, reward and info code) and one
persistent ``mujoco.batch.Batch`` of their model. A step

1. turns each action into commanded pressures with the single env's own code and writes them to
   that world's controls in the batch (the muscles run inside MuJoCo, so the controls are all a
   world needs);
2. steps every world ``frame_skip`` physics steps on ``num_threads`` threads (the batch's results
   are bit-identical to a loop over single worlds at any thread count);
3. copies each world back into its env's MjData (``Batch.get_data``: state and derived fields, as
   ``mj_step`` leaves them) and lets the env compute observation, reward and info.

With ``pipeline=k`` > 1, steps 2 and 3 overlap: the worlds in k chunks, a worker thread steps
the next chunk (the batch releases the GIL) while Python computes the outputs of the last one,
so Python's share of the step can run beside the physics instead of after it. The worlds, and so
every output, are the same whatever the chunks. Off by default: on the shared 2-core machine
(load 8-9) it measured 3-7 % fewer env steps per CPU second and no wall-clock gain; the idle
table of ``benchmarks/bench_batch.py --v2 --idle-table`` measures it on a quiet one.

So observations, rewards, terminations, truncations and infos are those of a loop over the
single envs (``tests/robot/envs/test_vector.py`` checks them bit for bit against
``gymnasium.vector.SyncVectorEnv``). Autoreset is Gymnasium 1.x's default, next step: the step
after an episode ends resets that world (reward 0, not terminated or truncated, the reset's
observation and info). ``max_episode_steps`` (from ``make_vec`` or the registration, as for ``gymnasium.make``)
truncates an episode as ``gymnasium.wrappers.TimeLimit`` does. Every other keyword argument
goes to each single env.
"""

from __future__ import annotations

import itertools
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, ClassVar

import mujoco
import mujoco.batch
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .arm_v0 import ArmEnv
from .arm_v1 import ArmEnv as ArmEnvV1
from .arm_v2 import ArmEnv as ArmEnvV2
from .base import MuscleEnv
from .worm_v0 import WormEnv
from .worm_v2 import WormEnv as WormEnvV2

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class MuscleVectorEnv(VectorEnv):
    """``num_envs`` copies of ``env_class`` on one persistent ``mujoco.batch.Batch``.

    Parameters
    ----------
    num_envs : int, in [1, 4096]
    num_threads : int or None
        Threads the batch steps the worlds on, in [1, 256]; None: the CPU count, at most
        ``num_envs``. Results do not depend on it.
    max_episode_steps : int or None
        Truncate after this many steps of an episode (as ``TimeLimit``), in [1, 1e9]; None: no
        time limit.
    pipeline : int
        Chunks of worlds whose physics (a worker thread) overlaps the env code of the previous
        chunk (the module docstring), in [1, 64]; 1 (default): no worker thread. Results do not
        depend on it.
    **env_kwargs : the single env's arguments; ``render_mode`` ``"rgb_array"`` or
        ``"depth_array"`` (each world's env renders its own MjData, brought up to date after
        every step): ``render()`` returns a tuple of ``num_envs`` frames, as
        ``gymnasium.vector.SyncVectorEnv`` does. ``"human"`` (a window per world) is refused.
    """

    env_class: ClassVar[type[MuscleEnv]] = MuscleEnv
    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.NEXT_STEP,
                                "render_modes": ["rgb_array", "depth_array"]}

    def __init__(self, num_envs: int, *, num_threads: int | None = None,
                 max_episode_steps: int | None = None, pipeline: int = 1,
                 **env_kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or \
                not 1 <= num_envs <= 4096:
            raise ValueError(f"num_envs must be an integer in [1, 4096], got {num_envs!r}")
        if num_threads is None:
            num_threads = max(1, min(int(num_envs), os.cpu_count() or 1))
        if isinstance(num_threads, bool) or not isinstance(num_threads, (int, np.integer)) or \
                not 1 <= num_threads <= 256:
            raise ValueError(f"num_threads must be an integer in [1, 256] or None, got "
                             f"{num_threads!r}")
        if max_episode_steps is not None and (
                isinstance(max_episode_steps, bool) or
                not isinstance(max_episode_steps, (int, np.integer)) or
                not 1 <= max_episode_steps <= 1e9):
            raise ValueError(f"max_episode_steps must be an integer in [1, 1e9] or None, got "
                             f"{max_episode_steps!r}")
        if isinstance(pipeline, bool) or not isinstance(pipeline, (int, np.integer)) or \
                not 1 <= pipeline <= 64:
            raise ValueError(f"pipeline must be an integer in [1, 64], got {pipeline!r}")
        if env_kwargs.get("randomize"):
            raise ValueError("randomize: the native vector env steps one model for every world; "
                             "for domain randomisation use gymnasium.make_vec(..., "
                             "vectorization_mode='sync') (or 'async')")
        render_mode = env_kwargs.get("render_mode")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']} "
                             f"for the vector env (human: a single env), got {render_mode!r}")
        self.num_envs = int(num_envs)
        self.num_threads = int(num_threads)
        self.pipeline = int(pipeline)
        self._worker: ThreadPoolExecutor | None = None
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.envs = [self.env_class(**env_kwargs) for _ in range(self.num_envs)]
        e0 = self.envs[0]
        for e in self.envs:
            if e.robot.actuation != "engine":
                raise ValueError("the vector env needs the in-engine actuator")
        self.single_observation_space = e0.observation_space
        self.single_action_space = e0.action_space
        self.observation_space = batch_space(e0.observation_space, self.num_envs)
        self.action_space = batch_space(e0.action_space, self.num_envs)
        self.metadata = {**type(self).metadata, "render_fps": e0.metadata["render_fps"]}
        self.render_mode = render_mode
        self.spec = None
        self.frame_skip = e0.frame_skip
        self.batch = mujoco.batch.Batch(e0.model, self.num_envs, self.num_threads,
                                        persistent=True)
        self._state = self.batch.state  # (num_envs, nstate): the worlds' integration state rows
        self._ctrl = self.batch.bind("ctrl")
        self._obs = np.zeros((self.num_envs,) + e0.observation_space.shape,
                             dtype=e0.observation_space.dtype)
        self._rewards = np.zeros(self.num_envs)
        self._terminations = np.zeros(self.num_envs, dtype=np.bool_)
        self._truncations = np.zeros(self.num_envs, dtype=np.bool_)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)

    # ---- worlds <-> batch ----------------------------------------------------------------------
    def _load(self, ids: list[int]) -> None:
        """Make the batch's worlds ``ids`` those of their envs (after the envs' resets)."""
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)  # fresh MjData: no warnings
        for i in ids:
            e = self.envs[i]
            mujoco.mj_getState(e.model, e.data, self._state[i], _STATE)

    def _physics(self, ids: list[int]) -> None:
        """Step worlds ``ids`` ``frame_skip`` physics steps and copy each back into its env's
        MjData (the one thread using the batch while it runs)."""
        self.batch.step(ids, nstep=self.frame_skip)
        for i in ids:
            self.batch.get_data(i, self.envs[i].data)

    def _start_physics(self, active: list[int]) -> dict[int, Any]:
        """Start the physics of the ``active`` worlds: chunk by chunk on the worker thread
        (``pipeline`` > 1), or here. The future of each world's chunk (None: done)."""
        k = min(self.pipeline, len(active))
        if k <= 1:
            if active:
                self._physics(active)
            return dict.fromkeys(active)
        if self._worker is None:
            self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="hpam-batch")
        bounds = np.linspace(0, len(active), k + 1).round().astype(int)
        done: dict[int, Any] = {}
        for a, b in itertools.pairwise(bounds.tolist()):
            chunk = active[a:b]
            fut = self._worker.submit(self._physics, chunk)  # one worker: in order
            done.update(dict.fromkeys(chunk, fut))
        return done

    @staticmethod
    def _wait(done: dict[int, Any]) -> None:
        """Every chunk finished (errors ignored: the step is being abandoned)."""
        for fut in set(done.values()) - {None}:
            try:
                fut.result()
            except Exception:  # noqa: BLE001, S110  the first error is the one raised
                pass

    def _add_info(self, vector_infos: dict[str, Any], env_info: dict[str, Any],
                  env_num: int) -> dict[str, Any]:
        """Gymnasium's ``VectorEnv._add_info``, the same dict: a key already batched gets its
        value and mask entry written in place (Gymnasium allocates a fresh mask for every key
        of every env before finding the one it has); a new key, a dict or ``final_obs`` goes to
        Gymnasium's own."""
        for key, value in env_info.items():
            array = vector_infos.get(key)
            if array is None or key == "final_obs" or isinstance(value, dict):
                super()._add_info(vector_infos, {key: value}, env_num)
                continue
            array[env_num] = value
            vector_infos["_" + key][env_num] = True
        return vector_infos

    def _reset_env(self, i: int, seed=None, options=None):
        obs, info = self.envs[i].reset(seed=seed, options=options)
        self._elapsed[i] = 0
        return obs, info

    # ---- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: a list of {self.num_envs} seeds, got {len(seeds)}")
        options = dict(options or {})
        if "physics" in options:
            raise ValueError("options['physics']: the native vector env steps one model for every "
                             "world; use vectorization_mode='sync' for domain randomisation")
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=np.bool_)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and
                  mask.shape == (self.num_envs,)):
            raise ValueError(f"options['reset_mask'] must be a bool array of shape "
                             f"({self.num_envs},)")
        infos: dict[str, Any] = {}
        ids = [int(i) for i in np.flatnonzero(mask)]
        for i in ids:
            self._obs[i], info = self._reset_env(i, seeds[i], options or None)
            infos = self._add_info(infos, info, i)
        self._load(ids)
        self._autoreset[ids] = False
        return self._obs.copy(), infos

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape[:1] != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs}, ...), got "
                             f"{actions.shape}")
        resets = [int(i) for i in np.flatnonzero(self._autoreset)]
        active = [int(i) for i in np.flatnonzero(~self._autoreset)]
        cmds = {}
        for i in active:
            e = self.envs[i]
            cmds[i] = e._command_from(actions[i])  # the env's checks and its ctrl
            self._ctrl[i] = e.data.ctrl
        done = self._start_physics(active)
        infos: dict[str, Any] = {}
        try:
            for i in range(self.num_envs):
                if self._autoreset[i]:
                    self._obs[i], info = self._reset_env(i)
                    self._rewards[i] = 0.0
                    self._terminations[i] = self._truncations[i] = False
                else:
                    fut = done[i]
                    if fut is not None:
                        fut.result()  # world i stepped and copied into its env
                    e = self.envs[i]
                    (self._obs[i], self._rewards[i], self._terminations[i],
                     self._truncations[i], info) = e._after_physics(cmds[i])
                    self._elapsed[i] += 1
                    if self.max_episode_steps is not None and \
                            self._elapsed[i] >= self.max_episode_steps:
                        self._truncations[i] = True
                infos = self._add_info(infos, info, i)
        finally:
            self._wait(done)  # no chunk left running into the next call
        if resets:
            self._load(resets)
        self._autoreset = np.logical_or(self._terminations, self._truncations)
        return (self._obs.copy(), self._rewards.copy(), self._terminations.copy(),
                self._truncations.copy(), infos)

    def render(self) -> tuple | None:
        """Each world's frame (see the class docstring), or None without a render_mode."""
        if self.render_mode is None:
            return None
        return tuple(e.render() for e in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        if self._worker is not None:
            self._worker.shutdown(wait=True)
            self._worker = None
        for e in self.envs:
            e.close()


class WormVectorEnv(MuscleVectorEnv):
    """``hpam/Worm-v0`` as a native vector env (see the module docstring and
    :class:`~hpam_robot.envs.worm_v0.WormEnv` for the spaces, rewards and arguments)."""

    env_class = WormEnv


class WormV2VectorEnv(MuscleVectorEnv):
    """``hpam/Worm-v2`` as a native vector env (:class:`~hpam_robot.envs.worm_v2.WormEnv`; the
    plugin meters the air after every physics step in each world's state, as in the single
    env)."""

    env_class = WormEnvV2


class ArmVectorEnv(MuscleVectorEnv):
    """``hpam/Arm-v0`` as a native vector env (see the module docstring and
    :class:`~hpam_robot.envs.arm_v0.ArmEnv` for the spaces, rewards and arguments)."""

    env_class = ArmEnv


class ArmV1VectorEnv(MuscleVectorEnv):
    """``hpam/Arm-v1`` as a native vector env (:class:`~hpam_robot.envs.arm_v1.ArmEnv`)."""

    env_class = ArmEnvV1


class ArmV2VectorEnv(MuscleVectorEnv):
    """``hpam/Arm-v2`` as a native vector env (:class:`~hpam_robot.envs.arm_v2.ArmEnv`)."""

    env_class = ArmEnvV2


__all__ = ["ArmV1VectorEnv", "ArmV2VectorEnv", "ArmVectorEnv", "MuscleVectorEnv",
           "WormV2VectorEnv", "WormVectorEnv"]
