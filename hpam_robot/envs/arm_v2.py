"""``hpam/Arm-v2``: the reaching arm of ``hpam/Arm-v0`` with the faithful physics as defaults.

Spaces, termination, target sampling and most arguments are those of
:class:`hpam_robot.envs.arm_v0.ArmEnv`; what differs:

## Physics (defaults)

- The arm: :data:`hpam_robot.robots.arm.ARM_V2_CHANGES`. No assumed axial spring: each
  segment's return and bending spring is a modelled backbone, a music-wire helical spring
  (:data:`hpam_robot.robots.arm_parts.CENTRAL_SPRING`: 5.5 kN/m axially, 0.097 N m/rad in
  bending, Shigley / Wahl); the plates' masses from their material and size (Onyx, 1.2 g/cm^3,
  65 mm x 5 mm: 80 g) plus the muscles' rubber and fibers and the spring (half of each
  adjoining segment); neighbouring muscles are held where their bulges meet
  (``neighbour_contact="pairs"``: L_i + L_j >= 2 h_max (1 - contact_eps), contact_eps = 0.2007
  for Table 1 at 40 mm offset, bulge radius sqrt(3)/2 x 40 mm; the limit's constraint force is
  the pair's contact force along the muscles), beyond which the free-membrane model does not
  hold: the bulges at most touch.
- Pneumatics: the gas model (:mod:`hpam_robot.actuation.pneumatics`, ISO 6358) by default,
  ``pneumatics="gas"``: each muscle's chamber filled and relieved through a regulator whose flow
  path is the named valve of its line :data:`~hpam_robot.robots.arm_parts.ARM_V2_LINE` (CKD
  M3GA1, C 0.99 dm^3/(s bar), b 0.20) into the muscle plus its tube (1 m of 2.5 mm bore, whose
  volume is added to the chamber), a 50 kPa supply. ``pneumatics="lag"``: the first-order valve of
  ``valve_tau_s`` instead, an idealisation (it fills any volume in the same time, for free).

## Rewards

Per step, with d = |tip - target| (m) at the end of the step:

    reward          = reward_distance + reward_success + reward_air (+ reward_pressure)
    reward_distance = -distance_reward_weight * d                 (default 100 per m)
    reward_success  = success_bonus if d < success_radius_m else 0     (default 1, 3 mm)
    reward_air      = -air_cost_weight * air_nl                   (default 1 per normal litre)
    reward_pressure = -pressure_cost_weight * dt * sum (p_cmd / p_max)^2  (default weight 0)

``air_nl``: the supply air drawn in the step, normal litres (ANR, ISO 8778: 20 C, 100 kPa,
1.185 kg/m^3): the sum over muscles of the increase of air mass in chamber + tube (P V / R T,
:meth:`hpam_robot.robots.arm.Arm.air_mass_kg`); air vented is not charged again (it was charged
when drawn). Net per step: a fill and a vent of one muscle within one control period cancel.

## Observation space

As v0's, except the chamber pressures: in [-p_atm, 2 p_max] kPa (v0: [0, p_max]): with the gas
model a venting muscle that is stretched sucks its chamber below the atmosphere, and a
compressed one rises above its setpoint.

## Info (beyond v0's)

``air_mass_flow_kg_s`` (3 n,) net mass flow into each muscle over the step (kg/s), ``air_nl``
(this step), ``air_nl_episode``, ``supply_energy_j_episode`` (the isothermal exergy of the air
drawn at the supply pressure, :func:`hpam_robot.analysis.air.supply_exergy_j`), ``reward_air``; ``fiber_stress_mpa`` (3 n,) each muscle's
largest fiber stress at the end of the step (MPa: the table's own where it records fiber
stresses, the solver's; else the lid's force-balance estimate,
:meth:`hpam_robot.robots.arm.Arm.fiber_stress_mpa`), ``fiber_over_strength`` (a fiber above its
strength: the table's fiber law's, ``hpam_core.model.fiber.FIBER_STRENGTH_MPA`` = 1068 MPa for NiTi,
SMC-017; the first such step of an episode also warns, once); ``neighbour_gap_min_m`` (the
smallest gap between neighbouring bulges, m) and ``at_contact`` (how many muscles are held by
the neighbour contact).

## Arguments (beyond v0's)

| Argument        | Default | Meaning |
|-----------------|---------|---------|
| pneumatics      | None    | None: the config's (v2: the gas model of :func:`~hpam_robot.robots.arm_parts.v2_gas`); "gas" (``gas``, the config's, or v2's) or "lag" (first-order valve, ``valve_tau_s``) |
| air_cost_weight | 1.0     | per normal litre, in [0, 1e6] |

The config owns the pneumatics (``ArmConfig.gas``, ``valve_tau_s``); ``gas`` with
``pneumatics="lag"`` is refused (ValueError). ``arm_config`` replaces the v2 arm as a whole: its
fields are never overridden, except by the arguments given explicitly (``n_segments``,
``timestep_s``, ``valve_tau_s``, ``gas``, ``pneumatics``).

## Version History

- v2: faithful physics (above): a modelled backbone instead of the assumed 20 kN/m spring,
  plate masses from material and size, the neighbour contact, the gas model through a named
  valve and tube by default, air use in info and reward, fiber stress in info.
- v1, v0: :mod:`hpam_robot.envs.arm_v1`, :mod:`hpam_robot.envs.arm_v0`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..actuation.chamber import ChamberModel
from ..actuation.fibers import StrengthWatch
from ..actuation.pneumatics import GasConfig
from ..analysis.air import AirLedger, AirMeter
from ..robots.arm import ARM_V2_CHANGES, ArmConfig
from ..robots.arm_parts import ARM_V2_LINE, v2_gas
from . import _common, arm_v0

PNEUMATICS = ("gas", "lag")

_V2_GAS = v2_gas()  # once: the lag's meter reads it twice an env step (~10 us each to make)


class ArmEnv(arm_v0.ArmEnv):
    __doc__ = arm_v0.ArmEnv.__doc__ + "\n" + __doc__

    default_config_changes: ClassVar[dict] = ARM_V2_CHANGES

    def __init__(self, *, pneumatics: str | None = None, air_cost_weight: float = 1.0,
                 **kwargs: Any) -> None:
        if pneumatics is not None and pneumatics not in PNEUMATICS:
            raise ValueError(f"pneumatics must be None or one of {PNEUMATICS}, got "
                             f"{pneumatics!r}")
        gas, cfg = kwargs.get("gas"), kwargs.get("arm_config")
        base = cfg if cfg is not None else ArmConfig().with_(**self.default_config_changes)
        if pneumatics == "lag":
            if gas is not None:
                raise ValueError("gas is the gas model's: with pneumatics='lag' give valve_tau_s "
                                 "instead")
            kwargs["arm_config"] = base.with_(gas=None)  # the explicit argument's override
        elif pneumatics == "gas" and gas is None and base.gas is None:
            kwargs["gas"] = v2_gas()
        self.air_cost_weight = _common.check_number("air_cost_weight", air_cost_weight, 0.0,
                                                    1e6)
        super().__init__(**kwargs)
        self.pneumatics = "lag" if self.config.gas is None else "gas"
        # the gas model's chambers go below the atmosphere when a venting muscle is stretched
        # (suction) and above the setpoint when a closed one is compressed: the pressure
        # observations span [-p_atm, 2 p_max] kPa (absolute 0 to twice the table's range)
        m = self.n_muscles
        low, high = self.observation_space.low.copy(), self.observation_space.high.copy()
        low[2 * m:3 * m] = -self._meter_gas.atmosphere_kpa
        high[2 * m:3 * m] = 2.0 * self.p_kpa_max
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self._strength = StrengthWatch("Arm-v2")
        self._new_meter()

    def _new_meter(self) -> None:
        chamber = self.robot.chamber
        if chamber is None:  # the lag: meter with v2's tube and gas constants
            chamber = ChamberModel(self._meter_gas, self.bank.curves)
        # metered here, after the step's observation (arm_v0's mj_forward: the new lengths),
        # net per step (the module docstring)
        self.meter = AirMeter(chamber, self.bank, engine=False)
        self._air = AirLedger(self._meter_gas, self.dt)
        self._fiber_strength_mpa = self.robot.fiber_strength_mpa

    def _robot_built(self) -> None:
        super()._robot_built()
        self._new_meter()

    # ---- air, fibers, contact ------------------------------------------------------------------
    @property
    def _meter_gas(self) -> GasConfig:
        """The volumes that meter the air: the gas model's, or v2's tube with the lag."""
        return self.config.gas if self.config.gas is not None else _V2_GAS

    def _v2_info(self, info: dict, air_step_kg: NDArray) -> dict:
        """The step's air (``air_step_kg``: each muscle's net gain over the step, kg; what it
        gained is what it drew) and the fibers and contact in info."""
        info = self._air.step(info, air_step_kg, np.maximum(air_step_kg, 0.0))
        sigma = self.robot.fiber_stress_mpa()
        over = self._strength.check(sigma, self._fiber_strength_mpa, self.data.time)
        info.update(fiber_stress_mpa=sigma, fiber_over_strength=over,
                    neighbour_gap_min_m=float(self.robot.neighbour_gap_m().min()),
                    at_contact=int(self.robot.at_contact_stop().sum()))
        return info

    def _reset_robot(self, options: dict):
        obs, info = super()._reset_robot(options)
        self.meter.reset()
        self._air.reset()
        self._strength.reset()
        info = self._v2_info(info, np.zeros(self.n_muscles))
        info["reward_air"] = 0.0
        return obs, info

    def _outcome(self, cmd: NDArray, reason: str):
        obs, reward, info = super()._outcome(cmd, reason)
        info = self._v2_info(info, self.meter.take()[0])  # net per step (module docstring)
        r_air = -self.air_cost_weight * info["air_nl"]
        info["reward_air"] = r_air
        return obs, reward + r_air, info


__all__ = ["ARM_V2_LINE", "PNEUMATICS", "ArmEnv", "v2_gas"]
