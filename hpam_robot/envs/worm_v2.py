r"""``hpam/Worm-v2``: the crawling worm of ``hpam/Worm-v0`` with the faithful physics as defaults.

Spaces, termination and most arguments are those of :class:`hpam_robot.envs.worm_v0.WormEnv`;
what differs:

## Physics (defaults: :func:`v2_config`)

- The muscle solved in its pipe: the force table is built confined in the 30 mm pipe with
  elastic fibers (``muscle_table="confined+elastic"``); the pads press the wall with that
  solution's own wall force (no p x area pad force on top of a free muscle's pull: the wall is
  counted once) and the pad-wall friction acts on it.
- Pneumatics: the gas model (ISO 6358) through a named valve, the CKD M3GA1 (C 0.99
  dm^3/(s bar), b 0.20, its catalogue in :data:`hpam_robot.actuation.valves.VALVES`), 1 m of
  4 mm bore tube per muscle (12.6 cm^3 added to each chamber), a 50 kPa supply
  (:data:`hpam_robot.robots.worm_parts.V2_LINE`). ``pneumatics="lag"``: the first-order valve of
  ``valve_tau_s`` (default 0.05 s) instead, an idealisation: it fills any chamber volume in the
  same time, whatever flow that needs.
- Parts from material and size (:mod:`hpam_robot.robots.worm_parts`): Onyx lids (9.4 g), the
  muscles' rubber and fibers plus a music-wire return spring in each muscle (3.4 kN/m, no
  preload, 12.4 g), the supply tubes dragged behind (6 x SMC TU0604, friction 0.5 assumed:
  0.52 N per metre travelled).

## Rewards

Per step (dt = ``frame_skip * timestep_s``):

    reward         = reward_forward + reward_air (+ reward_pressure, weight 0 by default)
    reward_forward = forward_reward_weight * 1000 * (x_c(t + dt) - x_c(t))     [mm]
    reward_air     = -air_cost_weight * air_nl                                  [mm per NL]

``air_nl``: the normal litres (ANR) the muscles drew from the supply during the step (the
gas a chamber gains over each physics step, metered in the plugin after every ``mj_step``,
:class:`hpam_robot.analysis.air.AirMeter`; vented gas is not credited back). The same in a
native vector env (the meter is part of each world's state). Default ``air_cost_weight`` 5 mm
per NL (a task choice: a fill of one muscle, ~0.1 NL, costs 0.5 mm).

## Info (besides v0's)

``air_mass_flow_kg_s`` (n,) mean net mass flow into each muscle over the step; ``air_nl`` and
``air_nl_episode`` (drawn from the supply); ``supply_energy_j_episode`` (isothermal exergy of
the air drawn); ``fiber_stress_mpa`` (n,) each muscle's fiber stress (:func:`hpam_robot.actuation.fibers.
fiber_stress_mpa`: the table's own where it records it, else the lid's force balance) and
``fiber_over_strength`` (a fiber beyond its strength, 1068 MPa for NiTi,
:func:`~hpam_robot.actuation.fibers.fiber_strength_mpa`; one RuntimeWarning per episode).

The chamber pressures in the observation span [-p_atm, 2 p_max] kPa (v0: [0, p_max]): the gas
model lets a stretched vented chamber go below the atmosphere and a compressed one above the
setpoint.

## Arguments (besides v0's)

| Argument         | Default | Meaning |
|------------------|---------|---------|
| pneumatics       | "gas"   | "gas" (the config's line or ``gas``) or "lag" (first-order valve) |
| air_cost_weight  | 5.0     | mm of reward per normal litre drawn, in [0, 1e6] |
| pressure_cost_weight | 0.0 | v0's pressure cost (off: v2 charges air) |

``worm_config`` replaces the v2 worm as a whole (an explicit config is never overridden).

## Version History

- v2: the faithful physics above (issue 21); reward charges air. Issue 22: the air metered
  after every physics step in the plugin (it was every 1 ms of physics, in Python, and once per
  env step in the native vector env, which undercounted a fill and vent within one step).
- v1, v0: see :class:`hpam_robot.envs.worm_v0.WormEnv`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from hpam_core import MuscleDesign, preset

from ..actuation.chamber import ChamberModel
from ..actuation.fibers import FiberStress, StrengthWatch, fiber_strength_mpa
from ..analysis.air import AirLedger, AirMeter
from ..robots.worm import WormConfig
from ..robots.worm_parts import V2_LAG_NUMERICS, V2_LINE, worm_v2_changes
from . import _common
from .worm_v0 import WormEnv as WormEnvV0

PNEUMATICS = ("gas", "lag")
METER_PERIOD_S = 1e-3
"""Without the in-engine meter (``actuation="numpy"``), the air meter reads the chambers every
this many seconds of physics (at least every physics step): a chamber that fills and vents
within it counts only the net change (the regulator's fill or relief lasts tens of ms). The
engine's plugin meters after every physics step, in C."""


def v2_config(design=None, n_muscles: int = 6, **changes) -> WormConfig:
    """The v2 worm's config (module docstring) of ``design`` (default the preset "table1-a60")
    and ``n_muscles`` (the parts derived from them: masses, one supply tube per muscle), with
    ``changes``."""
    design = preset("table1-a60") if design is None else design
    base, sources = worm_v2_changes(design, n_muscles=n_muscles)
    if "line" in changes and changes["line"] is None and changes.get("gas") is None:
        base = {**base, **V2_LAG_NUMERICS}  # the first-order valve's numerics
    return WormConfig(design=design).with_(**{"sources": sources, **base, **changes})


class WormEnv(WormEnvV0):
    __doc__ = __doc__

    default_config_changes: ClassVar[dict] = {
        **worm_v2_changes(preset("table1-a60"))[0],
        "sources": worm_v2_changes(preset("table1-a60"))[1]}

    def __init__(self, *args: Any, pneumatics: str = "gas", air_cost_weight: float = 5.0,
                 pressure_cost_weight: float = 0.0, **kwargs: Any) -> None:
        if pneumatics not in PNEUMATICS:
            raise ValueError(f"pneumatics must be one of {PNEUMATICS}, got {pneumatics!r}")
        self.pneumatics = pneumatics
        self.air_cost_weight = _common.check_number("air_cost_weight", air_cost_weight, 0.0,
                                                    1e6)
        if pneumatics == "lag" and kwargs.get("gas") is not None:
            raise ValueError("gas is the gas model's: with pneumatics='lag' give valve_tau_s "
                             "instead")
        if kwargs.get("worm_config") is None:
            # the v2 worm of this design and muscle count (its parts derive from them)
            design = kwargs.get("design")
            design = None if design is None else _common.resolve_design(design)
            if design is not None and not isinstance(design, MuscleDesign):
                raise ValueError("design: Worm-v2 derives its parts from a MuscleDesign; give a "
                                 "force lookup through worm_config instead")
            n = kwargs.get("n_segments")
            n = 6 if n is None else _common.check_int("n_segments", n, 1, 32)
            lag = {"line": None, "gas": None} if pneumatics == "lag" else {}
            kwargs["worm_config"] = v2_config(design, n, **lag)
        super().__init__(*args, pressure_cost_weight=pressure_cost_weight, **kwargs)
        if pneumatics == "lag" and self.config.gas is not None:
            raise ValueError("pneumatics='lag' with a worm_config that has a gas model")
        n = self.n
        low, high = self.observation_space.low.copy(), self.observation_space.high.copy()
        atm = (self.config.gas or V2_LINE.gas_config()).atmosphere_kpa
        low[2 * n:3 * n] = -atm
        high[2 * n:3 * n] = 2.0 * self.p_kpa_max
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self._new_meter()

    def _new_meter(self) -> None:
        chamber = self.robot.chamber
        if chamber is None:  # the lag: meter with the v2 line's volumes and gas constants
            chamber = ChamberModel(V2_LINE.gas_config(), self.bank.curves)
        self.meter = AirMeter(chamber, self.bank)
        self._meter_steps = max(1, round(METER_PERIOD_S / self.config.timestep_s))
        self._air = AirLedger(chamber.gas, self.dt)
        self._strength = StrengthWatch("Worm-v2")
        self._fiber_strength_mpa = fiber_strength_mpa(self.bank.curves.table)
        self._fiber_stress = FiberStress(self.bank.curves.table, self.config.muscle_design)

    def _robot_built(self) -> None:
        super()._robot_built()
        self._new_meter()

    # ---- the step: the air metered after every physics step ------------------------------------
    def step(self, action):
        if self.meter.in_engine:  # the plugin meters, in C: the base's step
            return super().step(action)
        cmd = self._command_from(action)
        left = self.frame_skip
        while left > 0:  # the Python meter every METER_PERIOD_S of physics
            k = min(self._meter_steps, left)
            self.robot.step(k)
            self.meter.update()
            left -= k
        out = self._after_physics(cmd)
        if self.render_mode == "human":
            self.render()
        return out

    def _v2_info(self, info: dict, dm_kg: NDArray, drawn_kg: NDArray) -> dict:
        """The step's air (``dm_kg`` net, ``drawn_kg`` drawn, per muscle) and fibers in info."""
        info = self._air.step(info, dm_kg, drawn_kg)
        b = self.bank
        sigma = self._fiber_stress(b.eps, b.force_n, b.pressure_kpa)
        over = self._strength.check(sigma, self._fiber_strength_mpa, self.data.time)
        info.update(fiber_stress_mpa=np.asarray(sigma, dtype=float), fiber_over_strength=over)
        return info

    def _reset_robot(self, options: dict):
        obs, info = super()._reset_robot(options)
        self.meter.reset()
        self._air.reset()
        self._strength.reset()
        z = np.zeros(self.n)
        info = self._v2_info(info, z, z)
        info["reward_air"] = 0.0
        return obs, info

    def _outcome(self, cmd: NDArray, reason: str):
        obs, reward, info = super()._outcome(cmd, reason)
        # the air since the last step, however the physics was stepped (this env's step, or a
        # native vector env's batch: the plugin's meter travels with the world's state)
        info = self._v2_info(info, *self.meter.take())
        r_air = -self.air_cost_weight * info["air_nl"]
        info["reward_air"] = r_air
        return obs, reward + r_air, info


__all__ = ["PNEUMATICS", "WormEnv", "v2_config"]
