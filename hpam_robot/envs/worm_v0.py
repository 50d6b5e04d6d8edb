"""``hpam/Worm-v0`` and ``hpam/Worm-v1``: a peristaltic h-PAM worm crawling along a pipe (one
env class; v1 is registered with other defaults, see the version history)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..actuation.bank import CurveResolution
from ..actuation.pneumatics import GasConfig
from ..robots.worm import MUSCLE_TABLES, Worm, WormConfig
from . import _common
from .base import MuscleEnv

DEFAULT_CONTROL_PERIOD_S = 0.02
TERMINATION_REASONS = ("nonfinite_state", "mujoco_warning", "lid_speed", "muscle_length",
                       "left_pipe")


def _mean(x: NDArray):
    """x.mean() of a 1-D float array, its arithmetic (add.reduce, then / n) without the wrapper."""
    return x.sum() / x.size


class WormEnv(MuscleEnv):
    r"""A worm of ``n`` h-PAMs in series inside a straight pipe; the goal is to crawl forward.

    ## Description

    The worm of :mod:`hpam_robot.robots.worm`: ``n`` hyperboloidal pneumatic artificial muscles between
    ``n + 1`` rigid lids, lying along the axis (world x) of a pipe, head (lid ``n``) towards +x.
    Each muscle pulls its two lids together with the force of its force table F(eps, p) (a
    :class:`hpam_core.table.ForceTable` resampled by :class:`hpam_robot.actuation.bank.MuscleCurves`), a
    passive spring re-extends it, and its bulge r_max(eps, p) presses wall pads against the pipe
    with the force p * A of the inflated membrane, so a pressurised muscle anchors itself. A
    travelling wave of contraction from head to tail makes the worm crawl forward (see
    ``examples/worm_baseline.py``). Chamber pressures follow the commands through first-order
    valves of time constant ``valve_tau_s``.

    The worm's weight rests on the pipe floor with Coulomb friction ``floor_friction`` (default
    0.6; ``WormConfig.floor_friction``). Without it (``floor_friction=0``) nothing resists the
    worm's axial motion while its pads are clear of the wall, and a gait that kicks the body
    forward and then vents every muscle makes it glide ballistically: a black-box search finds
    that at once (~8x the baseline's return in 4 s, mostly gliding). With the floor friction
    a glide stops within ~0.1 s and crawling is what pays.

    ## Action Space

    ``Box(-1, 1, (n,), float32)``: one normalised pressure command per muscle, tail (index 0) to
    head (index n - 1). The commanded chamber pressure is

        p_cmd_k = p_max * (a_k + 1) / 2   kPa,   p_max = the table's p_kpa_max (50 kPa by default)

    so -1 vents a muscle and +1 inflates it fully. Actions outside [-1, 1] are clipped; a NaN
    action raises ValueError. The command is held for one control period (``frame_skip`` physics
    steps).

    | Index      | Action                               | Min | Max | Unit                    |
    |------------|--------------------------------------|-----|-----|-------------------------|
    | k in 0..n-1| pressure command of muscle k         | -1  | 1   | normalised (-> 0..p_max kPa) |

    ## Observation Space

    ``Box(low, high, (5 n + 2,), float64)``, computed from ``qpos``/``qvel`` of the current state
    (no one-step lag). For the default ``n = 6``: shape (32,).

    | Index            | Observation                                     | Min       | Max      | Unit |
    |------------------|-------------------------------------------------|-----------|----------|------|
    | 0 .. n-1         | contraction eps_k = 1 - L_k / h_max of muscle k | -1        | 1        | 1    |
    | n .. 2n-1        | contraction rate d eps_k / dt                   | -2 v_max/h_max | 2 v_max/h_max | 1/s |
    | 2n .. 3n-1       | chamber pressure p_k                            | 0         | p_max    | kPa  |
    | 3n .. 4n         | x of lid j = 0..n (tail to head), see below     | -l_pipe   | l_pipe   | m    |
    | 4n+1 .. 5n+1     | velocity dx/dt of lid j = 0..n along the pipe   | -v_max    | v_max    | m/s  |

    Lid positions are world x (pipe frame, the tail lid starts at 0) when
    ``exclude_current_positions_from_observation=False``, and x minus the lids' centroid (the
    default, as in Gymnasium's locomotion envs: a policy then does not depend on how far the
    worm has gone; the centroid is in ``info["x_centroid_m"]``). v_max = ``max_lid_speed_m_s``;
    l_pipe = the pipe's length. The episode terminates before an observation can leave these
    bounds; the last observation of a terminated episode is clipped into them (non-finite values
    become 0).

    ## Rewards

    Per step (control period dt = ``frame_skip * timestep_s`` seconds):

        reward          = reward_forward + reward_pressure
        reward_forward  = forward_reward_weight * 1000 * (x_c(t + dt) - x_c(t))       [mm]
        reward_pressure = -pressure_cost_weight * dt * sum_k (p_cmd_k / p_max)^2

    x_c is the mean x of the lid centres (m); with the default weight 1 the forward term is the
    advance in mm, so the return of an episode is the distance crawled in mm minus the pressure
    cost. The pressure cost charges ``pressure_cost_weight`` (mm) per second of one muscle held at
    full pressure (default 0.5: small next to the ~20 mm/s of the baseline gait). Both terms are in
    ``info``.

    ## Starting State

    Relaxed and at rest, pressures 0, then each muscle compressed by a uniform random amount in
    [0, ``reset_noise_m``] m (the lid extensions; from the env's seeded ``np_random``). The same
    seed and the same actions give bit-identical observations. ``reset(options={"physics":
    {...}})`` sets physical parameters for one episode (domain randomisation, see ``randomize``);
    any other key raises ValueError.

    ## Episode End

    - ``terminated`` on a physical failure, with ``info["termination_reason"]`` one of
      ``"nonfinite_state"`` (NaN/inf in qpos/qvel), ``"mujoco_warning"`` (MuJoCo flagged bad
      accelerations, a full constraint buffer, ...), ``"lid_speed"`` (a lid faster than
      ``max_lid_speed_m_s``), ``"muscle_length"`` (a muscle stretched 5 % past h_max or contracted
      past 95 %), ``"left_pipe"`` (a lid face beyond an end of the pipe). Otherwise the reason is
      ``""``.
    - ``truncated`` by Gymnasium's ``TimeLimit`` after ``max_episode_steps`` env steps: 500 as
      registered (10 s at the default control period of 0.02 s; ``spec.max_episode_steps``);
      ``gymnasium.make("hpam/Worm-v0", max_episode_steps=n)`` (or ``make_vec``) sets another
      count. The env itself never truncates (``WormEnv()`` built directly has no time limit).

    ## Info

    ``time_s``, ``x_centroid_m``, ``x_velocity_m_s`` (centroid, over the last step),
    ``reward_forward``, ``reward_pressure``, ``command_kpa`` (n,), ``wall_force_n`` (n,) (wall
    normal force on each muscle's pads), ``termination_reason``.

    ## Arguments

    ``gymnasium.make("hpam/Worm-v0", **kwargs)`` (after ``import hpam_robot``), or
    ``WormEnv(**kwargs)``:

    | Argument                 | Default        | Meaning |
    |--------------------------|----------------|---------|
    | design                   | "table1-a60"   | muscle: preset name, ``hpam_core.MuscleDesign`` or a force lookup with its geometry (:mod:`hpam_robot.robots.base`) |
    | n_segments               | 6              | number of muscles n, in [1, 32] |
    | pipe_radius_m            | 0.030          | inner radius of the pipe (m), in (r, r + h_max / 2] |
    | friction                 | 0.6            | pad-wall friction coefficient, in [0, 3] |
    | floor_friction           | 0.6            | Coulomb coefficient of the worm's weight on the pipe floor, in [0, 3]; None: worm_config's (WormConfig's default is 0.6 too) |
    | pipe_ahead_m             | 2.0            | pipe beyond the head at the start (m), in [0, 100] (a fast gait covers < 1 m in 10 s); None: worm_config's |
    | n_pads                   | None (4)       | wall pads per muscle, in [1, 12] (a divisor of ``n_wall_sides``, 12); None: worm_config's (v1: 2) |
    | worm_config              | None           | a :class:`WormConfig` for every other model parameter; the arguments above override its fields unless passed as None |
    | timestep_s               | 1e-4           | physics timestep (s) (WormConfig's range) |
    | control_period_s         | None (0.02)    | seconds per env step, a multiple of timestep_s, in (0, 10] |
    | frame_skip               | None           | physics steps per env step, in [1, 1e5] (instead of control_period_s) |
    | valve_tau_s              | 0.05           | valve time constant (s), in [0, 10] |
    | stability                | "raise"        | the stability guard: "raise", "warn" or "off" (hpam_robot.actuation.stability) |
    | gas                      | None           | GasConfig (regulator command): the gas model (ISO 6358 valve into the muscle volume) instead of the first-order valve |
    | randomize                | None           | domain randomisation: {name: (lo, hi)} of friction, floor_friction, pipe_radius_m, valve_tau_s, drawn at every reset (:mod:`hpam_robot.envs.randomization`) |
    | table_resolution         | None           | dict of ``get_table`` keys (p_kpa_max, n_p, n_eps, p_scale_kpa); None: the shipped default |
    | muscle_table             | "free"         | the muscle model of the table: "free" (inextensible fibers, no pipe: the shipped table), "confined" (solved in this pipe: the stroke shrinks and the pads press with the solution's wall force), "elastic" (elastic fibers), "confined+elastic"; a non-free table is built once (a few minutes), then cached (``get_table(design, options=...)``) |
    | curve_resolution         | None           | :class:`CurveResolution` of the per-step lookup |
    | forward_reward_weight    | 1.0            | in [0, 1e6] |
    | pressure_cost_weight     | 0.5            | mm per muscle-second at full pressure, in [0, 1e6] |
    | reset_noise_m            | 5e-4           | max initial compression of each muscle (m), in [0, 0.2 h_max] |
    | max_lid_speed_m_s        | 10.0           | lid speed that counts as instability (m/s), in (0, 1e3] |
    | exclude_current_positions_from_observation | True | lid x relative to the centroid |
    | render_mode              | None           | None, "human" (MuJoCo's viewer), "rgb_array" or "depth_array" |
    | camera_id, camera_name   | None           | a camera of the model (by index, -1: the free camera; or by name), not both |
    | default_camera_config    | None           | changes of the free camera: distance (m), azimuth, elevation (deg), lookat (3,) m |
    | width, height            | 640, 480       | rendered image size (pixels) |

    Bad values raise ValueError naming the argument and its range.

    ## Rendering

    As Gymnasium's MuJoCo envs (:mod:`hpam_robot.envs.rendering`): ``"rgb_array"`` returns an
    (height, width, 3) uint8 image, ``"depth_array"`` a (height, width) float32 depth image,
    ``"human"`` opens MuJoCo's viewer. The default camera is a free camera beside the pipe that
    follows the worm's centroid. Nothing is allocated until the first ``render()``; headless
    machines need ``MUJOCO_GL=egl`` set before ``mujoco`` is first imported.

    ## Force table

    The muscle's force table is loaded (shipped with the package, or from the on-disk cache
    ``$HPAM_CACHE_DIR``) or built once per process and shared, read-only, with the resampled
    curves, by every env of the process (:mod:`hpam_robot.envs._common`); other processes share it
    through the on-disk cache.

    ## Version History

    - v1: the defaults chosen on the worm's run time against error frontier
      (``benchmarks/bench_frontier_worm.py``; registered as keyword arguments,
      :data:`hpam_robot.envs.ENV_KWARGS`): ``n_pads`` 2 wall pads per muscle (v0: 4), on
      opposite sides, pressing the wall with the same total force p * A (N / 2 each);
      everything else is v0's. Contacts are the step's largest cost: 1.5-1.8 x v0's simulated
      seconds per CPU second (one run each, same process). On the default gait (4 s) the speed
      is within 0.2 % of the converged reference (dt = 1.25e-5 s, 4 x finer curves) with the
      default valve and with the gas model (v0: 0.05 %), muscle-force traces within 1.7 % RMS
      (v0: 0.3-0.7 %). The timestep stays 1e-4 s: 2e-4 s (with 2 pads: 3.4 x v0's rate, 2.1-2.3
      x v1's) is within 2 % for the default valve only (+0.8 %; the gas model -2.3 %): MuJoCo's
      floor of 2 timestep on the constraints' time constant softens fiber limits and contacts
      (4e-4 s, v0 2e-4 s), which alone moves the speed 1-2 % and the force traces 10 %, and
      2e-4 s sits at 0.9 x the stability guard's bound (faster valves are refused).
      ``timestep_s=2e-4`` is there for runs where that is acceptable.
      ``muscle_table`` (v0 and v1; default "free", the dynamics of both unchanged) selects a
      confined and/or elastic table; the speed change each makes is measured in
      ``benchmarks/bench_extended.py --section worm`` (a new default would be a new version).
    - v0: initial version.
    """

    robot_class = Worm
    config_arg = "worm_config"
    default_control_period_s = DEFAULT_CONTROL_PERIOD_S
    default_config_changes: ClassVar[dict] = {"pipe_ahead_m": 2.0, "floor_friction": 0.6}
    """Worm-v0's config: WormConfig's defaults with 2 m of pipe ahead (a fast gait covers < 1 m
    in 10 s); used only when no ``worm_config`` is given."""
    physics_params: ClassVar[dict[str, tuple[float, float]]] = {
        "friction": (0.0, 3.0), "floor_friction": (0.0, 3.0), "pipe_radius_m": (0.0, 1.0),
        "valve_tau_s": (0.0, 10.0)}

    def __init__(
        self,
        design: Any = None,
        n_segments: int | None = None,
        pipe_radius_m: float | None = None,
        friction: float | None = None,
        floor_friction: float | None = None,
        pipe_ahead_m: float | None = None,
        n_pads: int | None = None,
        worm_config: WormConfig | None = None,
        timestep_s: float | None = None,
        control_period_s: float | None = None,
        frame_skip: int | None = None,
        valve_tau_s: float | None = None,
        stability: str = "raise",
        gas: GasConfig | None = None,
        randomize: dict | None = None,
        table_resolution: dict | None = None,
        muscle_table: str | None = None,
        curve_resolution: CurveResolution | None = None,
        forward_reward_weight: float = 1.0,
        pressure_cost_weight: float = 0.5,
        reset_noise_m: float = 5e-4,
        max_lid_speed_m_s: float = 10.0,
        exclude_current_positions_from_observation: bool = True,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_id: int | None = None,
        camera_name: str | None = None,
        default_camera_config: dict | None = None,
    ) -> None:
        changes = {}
        if n_segments is not None:
            changes["n_muscles"] = _common.check_int("n_segments", n_segments, 1, 32)
        for name, value in (("pipe_radius_m", pipe_radius_m), ("friction", friction),
                            ("floor_friction", floor_friction), ("pipe_ahead_m", pipe_ahead_m),
                            ("n_pads", n_pads), ("timestep_s", timestep_s),
                            ("muscle_table", muscle_table)):
            if value is not None:
                changes[name] = value
        super().__init__(
            design=design, config=worm_config, changes=changes,
            control_period_s=control_period_s, frame_skip=frame_skip, valve_tau_s=valve_tau_s,
            stability=stability, gas=gas, randomize=randomize,
            table_resolution=table_resolution, curve_resolution=curve_resolution,
            pressure_cost_weight=pressure_cost_weight,
            render_mode=render_mode, width=width, height=height,
            camera_id=camera_id, camera_name=camera_name,
            default_camera_config=default_camera_config)
        config = self.config
        self.forward_reward_weight = _common.check_number(
            "forward_reward_weight", forward_reward_weight, 0.0, 1e6)
        self.reset_noise_m = _common.check_number("reset_noise_m", reset_noise_m, 0.0,
                                                  0.2 * config.h_max_m)
        self.max_lid_speed_m_s = _common.check_number("max_lid_speed_m_s", max_lid_speed_m_s,
                                                      0.0, 1e3, lo_open=True)
        if not isinstance(exclude_current_positions_from_observation, bool):
            raise ValueError(
                "exclude_current_positions_from_observation must be a bool, got "
                f"{exclude_current_positions_from_observation!r}")
        self.exclude_positions = exclude_current_positions_from_observation
        if "confined" in config.muscle_table and "pipe_radius_m" in self.randomize:
            raise ValueError("randomize: pipe_radius_m cannot vary with muscle_table="
                             f"{config.muscle_table!r} (the table is solved in one pipe)")
        self._build_robot()
        self._check_randomize_stable()
        self.n = n = config.n_muscles
        self._lid_qadr, self._lid_dadr = self.robot.lid_qpos_adr, self.robot.lid_dof_adr
        self._pitch = np.arange(n + 1) * config.pitch_m
        self._h = config.h_max_m
        self._half_t = 0.5 * config.lid_thickness_m
        self.pipe_x_m = (-config.pipe_behind_m, config.body_length_m + config.pipe_ahead_m)

        # --- spaces ---------------------------------------------------------------------------
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        vmax, lp = self.max_lid_speed_m_s, self.pipe_x_m[1] - self.pipe_x_m[0]
        rate = 2.0 * vmax / self._h
        xlo, xhi = (-lp, lp) if self.exclude_positions else self.pipe_x_m
        low = np.concatenate([np.full(n, -1.0), np.full(n, -rate), np.zeros(n),
                              np.full(n + 1, xlo), np.full(n + 1, -vmax)])
        high = np.concatenate([np.full(n, 1.0), np.full(n, rate), np.full(n, self.p_kpa_max),
                               np.full(n + 1, xhi), np.full(n + 1, vmax)])
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self._x_c = 0.0
        self._x, self._vx = self._lids()

    @property
    def muscle_table(self) -> str:
        """The muscle model of the force table: ``config.muscle_table``."""
        return self.config.muscle_table

    def _robot_built(self) -> None:
        self._lid_qadr, self._lid_dadr = self.robot.lid_qpos_adr, self.robot.lid_dof_adr

    def _camera(self) -> tuple[float, float, float]:
        return 0.9 * self.config.body_length_m + 0.15, 90.0, -25.0

    def _lookat(self) -> NDArray:
        return np.array([self._x_c, 0.0, 0.0])

    # ---- state -----------------------------------------------------------------------------
    def _lids(self) -> tuple[NDArray, NDArray]:
        """World x (m) and x velocity (m/s) of the lid centres, from qpos/qvel."""
        q = self.data.qpos[self._lid_qadr]
        v = self.data.qvel[self._lid_dadr]
        return np.cumsum(q) + self._pitch, np.cumsum(v)

    def _obs(self) -> NDArray:
        x, vx = self._x, self._vx
        q = self.data.qpos[self._lid_qadr[1:]]
        qd = self.data.qvel[self._lid_dadr[1:]]
        pos = x - _mean(x) if self.exclude_positions else x
        return np.concatenate([-q / self._h, -qd / self._h, self.bank.pressure_kpa, pos, vx])

    def _observe(self) -> None:
        self._x, self._vx = self._lids()

    def _robot_failure(self) -> str:
        x, vx = self._x, self._vx
        if np.abs(vx).max() > self.max_lid_speed_m_s:
            return "lid_speed"
        if self._muscle_length_failed(-self.data.qpos[self._lid_qadr[1:]] / self._h):
            return "muscle_length"
        if x[0] - self._half_t < self.pipe_x_m[0] or x[-1] + self._half_t > self.pipe_x_m[1]:
            return "left_pipe"
        return ""

    def _worm_info(self, x_c: float, vel: float, r_fwd: float, r_p: float, reason: str) -> dict:
        return self._info(reason, x_centroid_m=x_c, x_velocity_m_s=vel, reward_forward=r_fwd,
                          reward_pressure=r_p, wall_force_n=self.robot.wall_force_n())

    def _reset_robot(self, options: dict):
        self.robot.reset(self.reset_noise_m, rng=self.np_random)
        self._observe()
        self._x_c = float(_mean(self._x))
        return self._obs(), self._worm_info(self._x_c, 0.0, 0.0, 0.0, "")

    def _outcome(self, cmd: NDArray, reason: str):
        x_c = self._x_c if reason == "nonfinite_state" else float(_mean(self._x))
        dx = x_c - self._x_c
        self._x_c = x_c
        r_fwd = self.forward_reward_weight * 1000.0 * dx
        r_p = self._pressure_reward(cmd)
        return (self._obs(), r_fwd + r_p,
                self._worm_info(x_c, dx / self.dt, r_fwd, r_p, reason))


__all__ = ["DEFAULT_CONTROL_PERIOD_S", "MUSCLE_TABLES", "TERMINATION_REASONS", "WormEnv"]
