"""What the hpam environments share: :class:`MuscleEnv`, a Gymnasium env around a
:class:`~hpam_robot.robots.base.MuscleRobot` (in the manner of Gymnasium's ``MujocoEnv``).

The base owns the robot's config (a ``*_config`` argument plus overrides), the timing (physics
steps per env step and ``dt``), the robot itself (force table and curves
from the process-wide cache of :mod:`._common`), action -> commanded pressure (kPa), the step
(command, ``frame_skip`` physics steps, failure checks, clipping of a failed observation), the
pressure cost, reset options, rendering and closing. The time limit is not the env's: the ids are
registered with a step count (:data:`hpam_robot.envs.MAX_EPISODE_STEPS`) and Gymnasium's
``TimeLimit`` truncates (``gymnasium.make(id, max_episode_steps=n)`` sets another count); an env
built directly from its class never truncates. A subclass sets ``robot_class`` and
supplies what is its own: :meth:`MuscleEnv._reset_robot` (the starting state),
:meth:`MuscleEnv._observe` (after the physics steps), :meth:`MuscleEnv._robot_failure`,
:meth:`MuscleEnv._outcome` (observation, reward, info) and the camera.

The construction order keeps the long work last: the subclass's ``__init__`` calls
``super().__init__`` (checks every shared argument, builds the config), checks its own
arguments, then :meth:`MuscleEnv._build_robot` (table, curves, compiling), then its spaces.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from hpam_core import MuscleDesign

from ..actuation.bank import CurveResolution
from ..actuation.pneumatics import GasConfig
from ..robots.base import MuscleRobot, RobotConfig
from . import _common, randomization, rendering

MUSCLE_EPS_RANGE = (-0.05, 0.95)
"""Contractions outside this range end an episode ("muscle_length"): a muscle stretched 5 % past
h_max (the fiber limit failed) or contracted past 95 %."""


class MuscleEnv(gym.Env):
    """Base of the hpam envs (see the module docstring); not registered itself."""

    metadata: ClassVar[dict] = {"render_modes": list(rendering.RENDER_MODES), "render_fps": 50}
    robot_class: ClassVar[type[MuscleRobot]] = MuscleRobot
    config_arg: ClassVar[str] = "config"
    """The constructor argument that takes a whole robot config (for error messages)."""
    default_control_period_s: ClassVar[float] = 0.02
    reset_option_keys: ClassVar[tuple[str, ...]] = ()
    """The keys ``reset(options=...)`` accepts besides ``"physics"``; any other raises
    ValueError."""
    physics_params: ClassVar[dict[str, tuple[float, float]]] = {"valve_tau_s": (0.0, 10.0)}
    """The physical parameters that domain randomisation may vary, with their allowed ranges
    (closed): ``randomize`` (ranges drawn at every reset) and ``reset(options={"physics": ...})``
    (values for one episode) take these names (see :mod:`hpam_robot.envs.randomization`)."""

    default_config_changes: ClassVar[dict] = {}
    """Changes of the robot config's defaults that make this env's default config (used only
    when no config is given: an explicit config is never overridden by an env default)."""

    def __init__(
        self,
        *,
        design: Any,
        config: RobotConfig | None,
        changes: Mapping[str, Any],
        control_period_s: float | None,
        frame_skip: int | None,
        valve_tau_s: float | None,
        table_resolution: dict | None,
        curve_resolution: CurveResolution | None,
        pressure_cost_weight: float,
        render_mode: str | None,
        width: int,
        height: int,
        stability: str = "raise",
        gas: GasConfig | None = None,
        randomize: Mapping[str, Any] | None = None,
        camera_id: int | None = None,
        camera_name: str | None = None,
        default_camera_config: Mapping[str, Any] | None = None,
    ) -> None:
        ccls = self.robot_class.config_class
        if config is not None and not isinstance(config, ccls):
            raise ValueError(f"{self.config_arg} must be a {ccls.__name__} or None, got "
                             f"{config!r}")
        # the config owns every physical parameter: the env's default config when none is given,
        # then only the arguments passed explicitly (not None) change it
        changes = dict(changes)
        if design is not None:
            changes["design"] = _common.resolve_design(design)
        if valve_tau_s is not None:
            changes["valve_tau_s"] = _common.check_number("valve_tau_s", valve_tau_s, 0.0, 10.0)
        if gas is not None:
            changes["gas"] = gas
            changes["line"] = None  # an explicit gas model replaces the config's line
        if curve_resolution is not None:
            if not isinstance(curve_resolution, CurveResolution):
                raise ValueError(f"curve_resolution must be a CurveResolution or None, got "
                                 f"{curve_resolution!r}")
            changes["curve_resolution"] = curve_resolution
        if table_resolution is not None:
            changes["table_resolution"] = table_resolution
        base = config if config is not None else ccls().with_(**self.default_config_changes)
        self.config = base.with_(**changes)  # the config validates (ValueError names the field)
        self.design = self.config.design
        gas = self.config.gas
        self.width, self.height = _common.check_render_args(
            render_mode, self.metadata["render_modes"], width, height)
        # rendering as Gymnasium's MuJoCo envs (hpam_robot.envs.rendering)
        distance, azimuth, elevation = self._camera()
        self._camera_config = rendering.check_render_options(
            render_mode, camera_id, camera_name, default_camera_config,
            {"distance": distance, "azimuth": azimuth, "elevation": elevation})
        self._camera_ids = (camera_id, camera_name)
        if frame_skip is None and control_period_s is None:
            control_period_s = self.default_control_period_s
        self.frame_skip = _common.frame_skip_of(control_period_s, frame_skip,
                                                self.config.timestep_s)
        self.dt = self.frame_skip * self.config.timestep_s
        if stability not in ("raise", "warn", "off"):
            raise ValueError(f"stability must be one of ('raise', 'warn', 'off'), got "
                             f"{stability!r}")
        self.stability = stability
        if gas is not None and gas.command != "regulator":
            raise ValueError("gas must be None or a GasConfig with command='regulator' (the "
                             f"actions are regulator setpoints), got {gas!r}")
        self.pressure_cost_weight = _common.check_number(
            "pressure_cost_weight", pressure_cost_weight, 0.0, 1e6)
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.dt}
        self.randomize = randomization.check_ranges(randomize, self.physics_params, "randomize")
        if gas is not None and "valve_tau_s" in self.randomize:
            raise ValueError("randomize: valve_tau_s is the first-order valve's; with a gas model "
                             "(gas=...) it has no effect")
        self.rebuilds = 0  # robots rebuilt at reset for new physics (domain randomisation)
        self.physics: dict[str, float] = {}  # this episode's physical parameters

    # the valve and gas model are the config's (one owner); these read it
    @property
    def valve_tau_s(self) -> float:
        """The first-order valve's time constant (s): ``config.valve_tau_s``."""
        return self.config.valve_tau_s

    @property
    def gas(self) -> GasConfig | None:
        """The gas model: ``config.gas``."""
        return self.config.gas

    # ---- the robot (the long work: table, curves, compiling) -----------------------------------
    def _curves_for(self, config: RobotConfig):
        """The curves of a robot of ``config``: from the process-wide cache, keyed on the
        config's table (design, resolution, its table options) and its curve key."""
        cls, cres = self.robot_class, config.curve_resolution
        if isinstance(config.design, MuscleDesign):
            opts = config.table_options()
            res = dict(config.table_resolution or ())
            table = _common.shared_table(config.design, res, opts)
            tkey = _common._table_key(config.design, res, opts)
            return _common.shared_curves(cls.__name__.lower(), cls.curves_key(config, cres),
                                         tkey, lambda: cls.make_curves(table, config, cres))
        # a force lookup of the caller's: used as it is, curves made for this env
        return cls.make_curves(config.design, config, cres)

    def _make_robot(self, config: RobotConfig) -> MuscleRobot:
        """A robot of ``config`` (the stability guard raises before anything is compiled);
        nothing of the env is changed."""
        return self.robot_class(config, curves=self._curves_for(config),
                                stability=self.stability)

    def _build_robot(self) -> None:
        """The robot of ``self.config``, its table and curves from the process-wide cache, and
        the renderer."""
        self._install_robot(self.config, self._make_robot(self.config))

    def _install_robot(self, config: RobotConfig, robot: MuscleRobot) -> None:
        """Make ``robot`` (built from ``config``) the env's."""
        self.config = config
        self.robot = robot
        self.model, self.data, self.bank = robot.model, robot.data, robot.bank
        old = getattr(self, "_renderer", None)
        if old is not None:
            old.close()
        self.p_kpa_max = float(robot.bank.curves.p_kpa_max)
        self._command = np.zeros(robot.n_muscles)
        self._renderer = rendering.EnvRenderer(
            self.model, self.data, self.render_mode, self.width, self.height,
            camera_id=self._camera_ids[0], camera_name=self._camera_ids[1],
            camera_config=self._camera_config, lookat=self._lookat, markers=self._markers)

    def _check_randomize_stable(self) -> None:
        """Every end of every ``randomize`` range that is a config field (the others nominal) is
        accepted by the stability guard, else ValueError now (not one reset in thirty later).
        Called once the robot is built (its curves are the nominal ones). Combinations of ends
        are not tried: of the drawn parameters only the valve enters the guard today."""
        names = [n for n in self.randomize if n in self._config_fields()]
        if not names or self.stability != "raise":
            return
        curves = self.bank.curves
        trials = [{n: self.randomize[n][i]} for n in names for i in (0, 1)]
        for trial in trials:
            try:
                cfg = self.config.with_(**trial)
            except ValueError as exc:
                raise ValueError(f"randomize: {exc}") from None
            a = self.robot_class.assess_config(cfg, curves)
            if a is not None and not a.ok:
                (name, v), = trial.items()
                raise ValueError(
                    f"randomize[{name!r}] = {self.randomize[name]}: at {name} = {v:g} the "
                    f"stability guard refuses the timestep ({a.message}); narrow the range "
                    f"or lower the timestep")

    # ---- physical parameters (domain randomisation) --------------------------------------------
    def _config_fields(self) -> set[str]:
        return {f.name for f in fields(self.config)}

    def _physics_now(self) -> dict[str, float]:
        """The current values of :attr:`physics_params` that are config fields (a subclass adds
        the ones it sets in place)."""
        cf = self._config_fields()
        return {name: float(getattr(self.config, name)) for name in self.physics_params
                if name in cf}

    def _set_physics(self, values: dict[str, float]) -> None:
        """Make ``values`` (every name of :attr:`physics_params`) the robot's, atomically: the
        new config (validated) and the robot built from it (the stability guard included) are
        made before anything of the env is assigned, so a rejected value leaves the env, its
        config and ``physics`` as they were. A changed config rebuilds the robot (model,
        curves from the cache, renderer); then :meth:`_set_physics_in_place` sets what the model
        can take as it is."""
        cf = self._config_fields()
        changes = {k: v for k, v in values.items() if k in cf and v != getattr(self.config, k)}
        self._check_in_place(values)
        if changes:
            config = self.config.with_(**changes)  # ValueError naming the field
            robot = self._make_robot(config)  # ValueError from the stability guard
            self._install_robot(config, robot)
            self._robot_built()
            self.rebuilds += 1
        self._set_physics_in_place(values)
        self.physics = dict(values)

    def _check_in_place(self, values: dict[str, float]) -> None:
        """Raise ValueError for a value :meth:`_set_physics_in_place` could not take (before
        anything is assigned); none by default."""

    def _robot_built(self) -> None:
        """After a rebuild at reset: refresh what the subclass keeps of the robot (addresses)."""

    def _set_physics_in_place(self, values: dict[str, float]) -> None:
        """Set the parameters that need no new model (e.g. a payload mass)."""

    # ---- what a subclass supplies --------------------------------------------------------------
    def _camera(self) -> tuple[float, float, float]:
        """(distance m, azimuth deg, elevation deg) of the render camera: the env's default camera
        config (``default_camera_config`` changes it)."""
        raise NotImplementedError

    def _lookat(self) -> NDArray:
        """Where the render camera looks (m)."""
        raise NotImplementedError

    def _markers(self) -> list:
        """Spheres drawn into a rendered frame: (position (3,) m, radius m, rgba (4,))."""
        return []

    def _reset_robot(self, options: dict) -> tuple[NDArray, dict]:
        """Put the robot in its starting state (``self.np_random`` for anything random); return
        the first observation and info."""
        raise NotImplementedError

    def _observe(self) -> None:
        """After the physics steps of an env step: bring the readouts up to date."""

    def _robot_failure(self) -> str:
        """The robot's own failure checks (the state is finite and MuJoCo raised no warning):
        a termination reason, or ``""``."""
        return ""

    def _outcome(self, cmd: NDArray, reason: str) -> tuple[NDArray, float, dict]:
        """Observation, reward and info of the step just taken (``cmd``: commanded kPa)."""
        raise NotImplementedError

    # ---- shared pieces -------------------------------------------------------------------------
    def _failure(self) -> str:
        d = self.data
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            return "nonfinite_state"
        if d.warning.number.any():  # MuJoCo raised a warning (any kind)
            return "mujoco_warning"
        return self._robot_failure()

    @staticmethod
    def _muscle_length_failed(eps: NDArray) -> bool:
        """A contraction outside :data:`MUSCLE_EPS_RANGE`."""
        return bool(eps.min() < MUSCLE_EPS_RANGE[0] or eps.max() > MUSCLE_EPS_RANGE[1])

    def _pressure_reward(self, cmd: NDArray) -> float:
        """-pressure_cost_weight * dt * sum_k (p_cmd_k / p_max)^2."""
        return -self.pressure_cost_weight * self.dt * float(np.sum((cmd / self.p_kpa_max) ** 2))

    def _info(self, reason: str, **fields) -> dict:
        return {"time_s": float(self.data.time), **fields, "command_kpa": self._command.copy(),
                "termination_reason": reason}

    def _check_options(self, options: dict | None) -> dict:
        options = options or {}
        unknown = set(options) - set(self.reset_option_keys) - {"physics"}
        if unknown:
            allowed = ", ".join(("physics", *self.reset_option_keys))
            raise ValueError(f"reset options: unknown keys {sorted(unknown)}; allowed: {allowed}")
        return options

    # ---- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = self._check_options(options)
        if self.randomize or "physics" in options or self.physics:
            if not self.physics:
                self._nominal = self._physics_now()
            values = randomization.draw(self.randomize, self.np_random)
            values.update(randomization.check_values(options.get("physics"),
                                                     self.physics_params, "options['physics']"))
            self._set_physics({**self._nominal, **values})
        self._command[:] = 0.0
        obs, info = self._reset_robot(options)
        if self.physics:
            info["physics"] = dict(self.physics)
        if self.render_mode == "human":  # as Gymnasium's MuJoCo envs: the viewer follows
            self.render()
        return obs, info

    def step(self, action):
        cmd = self._command_from(action)
        self.robot.step(self.frame_skip)
        out = self._after_physics(cmd)
        if self.render_mode == "human":
            self.render()
        return out

    def _command_from(self, action) -> NDArray:
        """First half of a step: the action's commanded pressures (kPa), set on the robot."""
        cmd = _common.action_to_kpa(action, self.robot.n_muscles, self.p_kpa_max)
        self._command[:] = cmd
        # the robot's set_pressures without its second check: action_to_kpa's pressures are
        # finite and in [0, p_kpa_max], regulator setpoints (the envs refuse valve commands)
        self.bank.command_kpa[:] = cmd
        return cmd

    def _after_physics(self, cmd: NDArray):
        """Second half of a step, after the ``frame_skip`` physics steps (run by :meth:`step`, or
        by a vector env on its batch): observation, reward, termination, truncation, info."""
        self._observe()
        reason = self._failure()
        obs, reward, info = self._outcome(cmd, reason)
        if reason:
            obs = np.clip(np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0),
                          self.observation_space.low, self.observation_space.high)
        return obs, reward, bool(reason), False, info  # the time limit: Gymnasium's TimeLimit

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        return self._renderer.render()

    def close(self) -> None:
        renderer = getattr(self, "_renderer", None)
        if renderer is not None:
            renderer.close()


__all__ = ["MUSCLE_EPS_RANGE", "MuscleEnv"]
