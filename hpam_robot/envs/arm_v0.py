"""``hpam/Arm-v0``: a hanging soft arm of h-PAM segments reaching for a target."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..actuation.bank import CurveResolution
from ..robots.arm import Arm, ArmConfig, arm_curves
from . import _common

DEFAULT_CONTROL_PERIOD_S = 0.02
TARGET_SAMPLINGS = ("reachable", "fixed")
TERMINATION_REASONS = ("nonfinite_state", "mujoco_warning", "muscle_speed", "muscle_length",
                       "plate_position")


class ArmEnv(gym.Env):
    r"""A soft arm of ``n`` segments (three h-PAMs each) hanging from a fixed base; the goal is to
    put its tip on a target.

    ## Description

    The arm of :mod:`hpam_robot.robots.arm`: ``n`` segments in series between ``n + 1`` rigid plates,
    hanging along world -z from a base plate fixed at the origin. Each segment has three muscles
    at azimuths 0, 120 and 240 deg; equal pressures shorten a segment, unequal ones bend it
    towards the strongest muscle. Muscle forces come from the design's force table F(eps, p);
    chamber pressures follow the commands through first-order valves of time constant
    ``valve_tau_s``. Each episode draws a target point (see Starting State); the reward is the
    negative tip-target distance plus a bonus while the tip is within ``success_radius_m``.

    ## Action Space

    ``Box(-1, 1, (3 n,), float32)``: one normalised pressure command per muscle, muscle ``3 k + i``
    being muscle i of segment k (segment 0 at the base). The commanded chamber pressure is

        p_cmd_j = p_max * (a_j + 1) / 2   kPa,   p_max = the table's p_kpa_max (50 kPa by default)

    Actions outside [-1, 1] are clipped; a NaN action raises ValueError. The command is held for
    one control period (``frame_skip`` physics steps).

    | Index          | Action                                  | Min | Max | Unit                 |
    |----------------|-----------------------------------------|-----|-----|----------------------|
    | 3k+i, i = 0..2 | pressure command of muscle i, segment k | -1  | 1   | normalised (-> 0..p_max kPa) |

    ## Observation Space

    ``Box(low, high, (16 n + 9,), float64)``, from the state at the end of the step (MuJoCo's
    kinematics are recomputed after the last physics step, so nothing lags). m = 3 n muscles;
    L = the arm's relaxed length (``ArmConfig.length_m``); default n = 4: shape (73,).

    | Index               | Observation                                        | Min      | Max     | Unit |
    |---------------------|----------------------------------------------------|----------|---------|------|
    | 0 .. m-1            | contraction eps_j = 1 - L_j / h_max of muscle j    | -1       | 1       | 1    |
    | m .. 2m-1           | contraction rate d eps_j / dt                      | -v_max/h_max | v_max/h_max | 1/s |
    | 2m .. 3m-1          | chamber pressure p_j                               | 0        | p_max   | kPa  |
    | 3m .. 3m+3n-1       | centre (x, y, z) of plate k = 1..n (world frame)   | -1.1 L   | 1.1 L   | m    |
    | 3m+3n .. 3m+7n-1    | orientation (w, x, y, z) of plate k = 1..n         | -1       | 1       | 1 (unit quaternion) |
    | 3m+7n .. 3m+7n+2    | tip position (x, y, z)                             | -1.1 L   | 1.1 L   | m    |
    | 3m+7n+3 .. 3m+7n+5  | target position (x, y, z)                          | -1.1 L   | 1.1 L   | m    |
    | 3m+7n+6 .. 3m+7n+8  | target - tip                                       | -2.2 L   | 2.2 L   | m    |

    The base plate (plate 0) is fixed (centre at the origin, quaternion (0, 1, 0, 0): turned half
    a turn about x so the arm hangs along -z) and is not observed. v_max =
    ``max_muscle_speed_m_s``. The episode terminates before an observation can leave these
    bounds; the last observation of a terminated episode is clipped into them (non-finite values
    become 0).

    ## Rewards

    Per step, with d = |tip - target| (m) at the end of the step:

        reward          = reward_distance + reward_success + reward_pressure
        reward_distance = -distance_reward_weight * d           (default 100 per m: -1 per cm)
        reward_success  = success_bonus if d < success_radius_m else 0     (default 1, 3 mm)
        reward_pressure = -pressure_cost_weight * dt * sum_j (p_cmd_j / p_max)^2    (default 0)

    Each term is in ``info``, with ``distance_m`` and ``is_success``. Reaching the target does
    not end the episode.

    ## Starting State

    The target is drawn first (``target_sampling``):

    - ``"reachable"`` (default): each muscle is inflated with probability 1/2 to a pressure
      uniform in [0, p_max] (else vented), the arm is run from rest for ``target_settle_s`` with
      these pressures, and the tip's resting position is the target: every target is reachable
      (for n = 2 the targets spread ~2 cm sideways and ~1.5 cm vertically). Should that run
      be unstable (a timestep too large for the muscles' stiffness), the target falls back to
      the relaxed tip position (0, 0, -L) and the reset's ``info["target_fallback"]`` is True.
    - ``"fixed"``: the target is ``target_m`` every episode.

    ``reset(options={"target_m": (x, y, z)})`` sets the target of one episode instead. Then the
    arm starts relaxed, straight and at rest, pressures 0, with uniform noise of amplitude
    ``reset_noise`` on its joints (slides in [-noise, 0] h_max, hinges in [-noise, noise] rad).
    Everything random comes from the env's seeded ``np_random``: the same seed and actions give
    bit-identical observations.

    ## Episode End

    - ``terminated`` on a physical failure, with ``info["termination_reason"]`` one of
      ``"nonfinite_state"``, ``"mujoco_warning"`` (MuJoCo flagged bad accelerations, ...),
      ``"muscle_speed"`` (a muscle length changing faster than ``max_muscle_speed_m_s``),
      ``"muscle_length"`` (a muscle stretched 5 % past h_max or contracted past 95 %),
      ``"plate_position"`` (a plate or the tip more than 1.1 L from the base); else ``""``.
    - ``truncated`` once ``max_episode_seconds`` of simulated time have passed.

    ## Info

    ``time_s``, ``distance_m``, ``is_success``, ``reward_distance``, ``reward_success``,
    ``reward_pressure``, ``command_kpa`` (3 n,), ``target_m`` (3,), ``termination_reason``; the
    reset's info also has ``target_fallback``.

    ## Arguments

    ``gymnasium.make("hpam/Arm-v0", **kwargs)`` (after ``import hpam_robot``), or
    ``ArmEnv(**kwargs)``:

    | Argument               | Default       | Meaning |
    |------------------------|---------------|---------|
    | design                 | "table1-a60"  | muscle design: preset name or ``hpam_core.MuscleDesign`` |
    | n_segments             | 4             | segments n, in [1, 16] |
    | arm_config             | None          | an :class:`ArmConfig` for every other model parameter; the arguments above override its fields |
    | timestep_s             | 1e-4          | physics timestep (s) |
    | control_period_s       | None (0.02)   | seconds per env step, a multiple of timestep_s, in (0, 10] |
    | frame_skip             | None          | physics steps per env step, in [1, 1e5] (instead of control_period_s) |
    | valve_tau_s            | 0.05          | valve time constant (s), in [0, 10] |
    | table_resolution       | None          | dict of ``get_table`` keys; None: the shipped default |
    | curve_resolution       | None          | :class:`CurveResolution` of the per-step lookup |
    | target_sampling        | "reachable"   | "reachable" or "fixed" |
    | target_m               | None          | the fixed target (3,) m, within 1.1 L of the base; required by "fixed" |
    | target_settle_s        | 0.3           | settling time of a reachable target (s), in (0, 10] |
    | max_episode_seconds    | 2.0           | simulated seconds before truncation, in (0, 1e5] |
    | distance_reward_weight | 100.0         | per m, in [0, 1e6] |
    | success_radius_m       | 0.003         | in (0, 1] |
    | success_bonus          | 1.0           | per step, in [0, 1e6] |
    | pressure_cost_weight   | 0.0           | in [0, 1e6] |
    | reset_noise            | 0.01          | joint noise amplitude (fraction of h_max / rad), in [0, 0.5] |
    | max_muscle_speed_m_s   | 10.0          | muscle length rate that counts as instability (m/s), in (0, 1e3] |
    | render_mode            | None          | None or "rgb_array" |
    | width, height          | 640, 480      | rendered image size (pixels) |

    Bad values raise ValueError naming the argument and its range.

    ## Rendering

    ``render_mode="rgb_array"``: an (height, width, 3) uint8 image from a free camera looking at
    the arm, the target drawn as a green sphere. The ``mujoco.Renderer`` is created on the first
    ``render()`` (nothing is allocated with ``render_mode=None``); headless machines need
    ``MUJOCO_GL=egl`` before ``mujoco`` is first imported.

    ## Force table

    Shared per process and across processes exactly as for ``hpam/Worm-v0``
    (:mod:`hpam_robot.envs._common`).

    ## Version History

    - v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}  # noqa: RUF012 (gym API)

    def __init__(
        self,
        design: Any = "table1-a60",
        n_segments: int | None = None,
        arm_config: ArmConfig | None = None,
        timestep_s: float | None = None,
        control_period_s: float | None = None,
        frame_skip: int | None = None,
        valve_tau_s: float = 0.05,
        table_resolution: dict | None = None,
        curve_resolution: CurveResolution | None = None,
        target_sampling: str = "reachable",
        target_m=None,
        target_settle_s: float = 0.3,
        max_episode_seconds: float = 2.0,
        distance_reward_weight: float = 100.0,
        success_radius_m: float = 0.003,
        success_bonus: float = 1.0,
        pressure_cost_weight: float = 0.0,
        reset_noise: float = 0.01,
        max_muscle_speed_m_s: float = 10.0,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if arm_config is not None and not isinstance(arm_config, ArmConfig):
            raise ValueError(
                f"arm_config must be an ArmConfig or None, got {arm_config!r}")
        base = arm_config or ArmConfig()
        d = _common.resolve_design(design)
        changes: dict = {"design": d}
        if n_segments is not None:
            changes["n_segments"] = _common.check_int("n_segments", n_segments, 1, 16)
        if timestep_s is not None:
            changes["timestep_s"] = timestep_s
        config = base.with_(**changes)
        self.width, self.height = _common.check_render_args(
            render_mode, self.metadata["render_modes"], width, height)
        self.frame_skip, self.dt, self.max_episode_steps = _common.episode_timing(
            control_period_s, frame_skip, config.timestep_s, max_episode_seconds,
            DEFAULT_CONTROL_PERIOD_S)
        valve_tau_s = _common.check_number("valve_tau_s", valve_tau_s, 0.0, 10.0)
        self.distance_reward_weight = _common.check_number(
            "distance_reward_weight", distance_reward_weight, 0.0, 1e6)
        self.success_radius_m = _common.check_number("success_radius_m", success_radius_m, 0.0,
                                                     1.0, lo_open=True)
        self.success_bonus = _common.check_number("success_bonus", success_bonus, 0.0, 1e6)
        self.pressure_cost_weight = _common.check_number(
            "pressure_cost_weight", pressure_cost_weight, 0.0, 1e6)
        self.reset_noise = _common.check_number("reset_noise", reset_noise, 0.0, 0.5)
        self.max_muscle_speed_m_s = _common.check_number(
            "max_muscle_speed_m_s", max_muscle_speed_m_s, 0.0, 1e3, lo_open=True)
        self.target_settle_s = _common.check_number("target_settle_s", target_settle_s, 0.0,
                                                    10.0, lo_open=True)
        if target_sampling not in TARGET_SAMPLINGS:
            raise ValueError(f"target_sampling must be one of {list(TARGET_SAMPLINGS)}, got "
                             f"{target_sampling!r}")
        self.target_sampling = target_sampling
        self.reach_m = 1.1 * config.length_m
        self.fixed_target = None
        if target_m is not None:
            self.fixed_target = self._check_target(target_m, "target_m")
        elif target_sampling == "fixed":
            raise ValueError("target_m (3,) m is required when target_sampling = 'fixed'")
        if curve_resolution is not None and not isinstance(curve_resolution, CurveResolution):
            raise ValueError(f"curve_resolution must be a CurveResolution or None, got "
                             f"{curve_resolution!r}")
        cres = curve_resolution or CurveResolution()

        # --- physics (table and curves from the process-wide cache) ----------------------------
        table = _common.shared_table(d, table_resolution)
        tkey = _common._table_key(d, table_resolution)
        curves = _common.shared_curves("arm", cres, tkey, lambda: arm_curves(table, config, cres))
        self.config = config
        self.arm = Arm(config, curves=curves, valve_tau_s=valve_tau_s)
        self.model, self.data, self.bank = self.arm.model, self.arm.data, self.arm.bank
        self.n = n = config.n_segments
        self.n_muscles = m = config.n_muscles
        self.p_kpa_max = float(curves.p_kpa_max)
        self._h = config.h_max_m
        self._plates = self.arm.plate_body_ids[1:]
        self._settle_steps = max(1, round(self.target_settle_s / config.timestep_s))

        # --- spaces ---------------------------------------------------------------------------
        self.action_space = spaces.Box(-1.0, 1.0, shape=(m,), dtype=np.float32)
        rate, R = self.max_muscle_speed_m_s / self._h, self.reach_m
        low = np.concatenate([np.full(m, -1.0), np.full(m, -rate), np.zeros(m),
                              np.full(3 * n, -R), np.full(4 * n, -1.0), np.full(6, -R),
                              np.full(3, -2 * R)])
        high = np.concatenate([np.full(m, 1.0), np.full(m, rate), np.full(m, self.p_kpa_max),
                               np.full(3 * n, R), np.full(4 * n, 1.0), np.full(6, R),
                               np.full(3, 2 * R)])
        self.observation_space = spaces.Box(low, high, dtype=np.float64)

        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.dt}
        L = config.length_m
        self._renderer = _common.OffscreenRenderer(
            self.model, self.width, self.height, distance=2.2 * L + 0.1, azimuth=60.0,
            elevation=8.0)
        self._steps = 0
        self._target = np.zeros(3) if self.fixed_target is None else self.fixed_target.copy()
        self._command = np.zeros(m)
        self._target_fallback = False

    @property
    def target_m(self) -> NDArray:
        """The current episode's target (m), a copy."""
        return self._target.copy()

    def _check_target(self, t, name: str) -> NDArray:
        a = np.asarray(t, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) > self.reach_m:
            raise ValueError(f"{name} must be 3 finite numbers (m) within {self.reach_m:.4g} m of "
                             f"the base, got {t!r}")
        return a.copy()

    # ---- state -----------------------------------------------------------------------------
    def _obs(self) -> NDArray:
        d = self.data
        ids = self.bank.tendon_ids
        tip = d.site_xpos[self.arm.tip_site_id]
        return np.concatenate([
            1.0 - d.ten_length[ids] / self._h,
            -d.ten_velocity[ids] / self._h,
            self.bank.pressure_kpa,
            d.xpos[self._plates].ravel(),
            d.xquat[self._plates].ravel(),
            tip,
            self._target,
            self._target - tip,
        ])

    def _failure(self) -> str:
        d = self.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            return "nonfinite_state"
        if any(d.warning[i].number for i in range(len(d.warning))):
            return "mujoco_warning"
        ids = self.bank.tendon_ids
        if np.abs(d.ten_velocity[ids]).max() > self.max_muscle_speed_m_s:
            return "muscle_speed"
        eps = 1.0 - d.ten_length[ids] / self._h
        if eps.min() < -0.05 or eps.max() > 0.95:
            return "muscle_length"
        if (np.linalg.norm(d.xpos[self._plates], axis=1).max() > self.reach_m
                or np.linalg.norm(d.site_xpos[self.arm.tip_site_id]) > self.reach_m):
            return "plate_position"
        return ""

    def _distance(self) -> float:
        return float(np.linalg.norm(self.data.site_xpos[self.arm.tip_site_id] - self._target))

    def _info(self, dist: float, r_d: float, r_s: float, r_p: float, reason: str) -> dict:
        return {
            "time_s": float(self.data.time),
            "distance_m": dist,
            "is_success": bool(dist < self.success_radius_m),
            "reward_distance": r_d,
            "reward_success": r_s,
            "reward_pressure": r_p,
            "command_kpa": self._command.copy(),
            "target_m": self._target.copy(),
            "termination_reason": reason,
        }

    def _sample_target(self) -> NDArray:
        rng = self.np_random
        p = self.p_kpa_max * rng.uniform(0.0, 1.0, self.n_muscles)
        p *= rng.random(self.n_muscles) < 0.5
        self.arm.reset()
        self.arm.set_pressures(p)
        self.arm.step(self._settle_steps)
        mujoco.mj_kinematics(self.model, self.data)
        tip = self.data.site_xpos[self.arm.tip_site_id].copy()
        if not (np.all(np.isfinite(tip)) and np.linalg.norm(tip) <= self.reach_m):
            # the settling run was unstable (timestep too large): fall back to the relaxed tip
            self._target_fallback = True
            return np.array([0.0, 0.0, -self.config.length_m])
        return tip

    # ---- Gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._target_fallback = False
        options = options or {}
        unknown = set(options) - {"target_m"}
        if unknown:
            raise ValueError(f"reset options: unknown keys {sorted(unknown)}; allowed: target_m")
        if "target_m" in options:
            self._target = self._check_target(options["target_m"], "options['target_m']")
        elif self.target_sampling == "fixed":
            self._target = self.fixed_target.copy()
        else:
            self._target = self._sample_target()
        self.arm.reset(self.reset_noise, rng=self.np_random)  # ends with mj_forward
        self._steps = 0
        self._command[:] = 0.0
        info = self._info(self._distance(), 0.0, 0.0, 0.0, "")
        info["target_fallback"] = self._target_fallback
        return self._obs(), info

    def step(self, action):
        cmd = _common.action_to_kpa(action, self.n_muscles, self.p_kpa_max)
        self._command[:] = cmd
        self.bank.set_command(cmd)
        self.arm.step(self.frame_skip)  # the compiled loop when available
        mujoco.mj_forward(self.model, self.data)  # kinematics of the state reached (no lag)
        self._steps += 1
        reason = self._failure()
        dist = self._distance()
        if not np.isfinite(dist):
            dist = 2.0 * self.reach_m
        r_d = -self.distance_reward_weight * dist
        r_s = self.success_bonus if dist < self.success_radius_m else 0.0
        r_p = -self.pressure_cost_weight * self.dt * float(np.sum((cmd / self.p_kpa_max) ** 2))
        obs = self._obs()
        if reason:
            obs = np.clip(np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0),
                          self.observation_space.low, self.observation_space.high)
        terminated = bool(reason)
        truncated = not terminated and self._steps >= self.max_episode_steps
        info = self._info(dist, r_d, r_s, r_p, reason)
        return obs, r_d + r_s + r_p, terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        L = self.config.length_m
        return self._renderer.render(self.data, [0.0, 0.0, -0.6 * L],
                                     markers=[(self._target, 0.004, (0.1, 0.9, 0.2, 1.0))])

    def close(self) -> None:
        self._renderer.close()


__all__ = ["DEFAULT_CONTROL_PERIOD_S", "TARGET_SAMPLINGS", "TERMINATION_REASONS", "ArmEnv"]
