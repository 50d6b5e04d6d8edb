"""Air as an output: the gas each muscle draws from the supply and returns to the atmosphere.

:class:`AirMeter` reads the chambers' state after every physics step (with the gas model in the
engine, the plugin does, in C, into its plugin state: ``hpam_muscle.c``): the gas mass of chamber k
(muscle + tube) is M_k = P_k V_k / (R_s T) (the ideal gas at the chamber's absolute pressure
P_k and volume V_k(eps_k, p_k), the volume the gas model integrates with,
:meth:`~hpam_robot.actuation.chamber.ChamberModel.volume_m3`). Gas enters or leaves a chamber
only through its valve, so the valve's mass flow over a step is the chamber's mass change; a
step whose mass rises drew that mass from the supply, one whose mass falls vented it. Summed
over steps, ``supply_kg - vented_kg`` equals ``M(end) - M(start)`` exactly (to rounding: the
meter telescopes), and the per-step flows agree with the ISO 6358 law the integrator uses to
O(dt) (``tests/robot/envs/test_worm_v2.py``).

Derived figures:

- normal litres (ANR, ISO 8778: 1.185 kg/m^3, 20 C, 100 kPa): :func:`normal_litres`;
- the supply's energy: the isothermal exergy of the air drawn at the supply's absolute pressure
  P_s, E = m R_s T ln(P_s / P_atm) (the work an ideal isothermal compressor spends on it; e.g.
  Cai & Kagawa, "Energy consumption assessment of pneumatic systems", 2001);
- cost of transport E / (m_robot g distance) (dimensionless).

:class:`AirLedger` turns a meter's flows into the v2 envs' info (per step and per episode).

With the first-order valve (an idealisation with no flow law) the same meter gives the air that
valve would have had to deliver, with the gas model's volumes and a stated ``GasConfig``.

Units: kg, m^3, Pa, s, J.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..actuation.chamber import ChamberModel
from ..actuation.pneumatics import RHO0_KG_M3

__all__ = ["AirLedger", "AirMeter", "cost_of_transport", "normal_litres", "supply_exergy_j"]


def normal_litres(mass_kg) -> NDArray:
    """Air mass (kg) as normal litres (ANR: 1.185 kg/m^3)."""
    return np.asarray(mass_kg, dtype=float) / RHO0_KG_M3 * 1e3


def supply_exergy_j(mass_kg, supply_kpa: float, atmosphere_kpa: float, rt_j_kg: float):
    """Isothermal exergy (J) of ``mass_kg`` of air at gauge ``supply_kpa``: m R T ln(P_s/P_a)."""
    return (np.asarray(mass_kg, dtype=float) * rt_j_kg
            * math.log((supply_kpa + atmosphere_kpa) / atmosphere_kpa))


def cost_of_transport(energy_j: float, mass_kg: float, distance_m: float,
                      g_m_s2: float = 9.81) -> float:
    """E / (m g d); inf when the distance is <= 0."""
    if distance_m <= 0.0:
        return math.inf
    return energy_j / (mass_kg * g_m_s2 * distance_m)


class AirMeter:
    """Per-muscle gas mass drawn from the supply and vented, metered after every physics step
    (see the module docstring), one of two ways with the same arithmetic:

    - in the engine (``in_engine``): the bank is an
      :class:`~hpam_robot.actuation.engine.EngineBank` whose muscles run ``chamber`` in the
      plugin, which meters after every ``mj_step`` into its plugin state (``bank.air_state``):
      nothing to call between physics steps, and a copy of the MjData (``mj_getState``, a
      ``mujoco.batch.Batch`` world) carries the meter;
    - here: call :meth:`update` after every physics step.

    Call :meth:`reset` after the robot's reset; :meth:`take` gives the flows since its last
    call. ``engine=False``: meter here even where the plugin meters.

    The plugin meters the pressures after each step at the tendon lengths that step used (as
    ``mj_step`` leaves the data); a meter here reads what the data holds when called (after an
    ``mj_forward``: the lengths of the new positions)."""

    def __init__(self, chamber: ChamberModel, bank, engine: bool = True) -> None:
        self.chamber, self.bank = chamber, bank
        state = getattr(bank, "air_state", None) if engine else None
        self._state = state if state is not None and \
            getattr(bank, "chamber", None) is chamber else None
        n = bank.n if hasattr(bank, "n") else len(bank.pressure_kpa)
        self._supply = np.zeros(n)
        self._vented = np.zeros(n)
        self.reset()

    @property
    def in_engine(self) -> bool:
        """Whether the plugin meters (no :meth:`update` needed)."""
        return self._state is not None

    @property
    def supply_kg(self) -> NDArray:
        """Mass drawn from the supply by each chamber since :meth:`reset` (kg), a copy."""
        return (self._state[:, 1] if self._state is not None else self._supply).copy()

    @property
    def vented_kg(self) -> NDArray:
        """Mass vented by each chamber since :meth:`reset` (kg), a copy."""
        return (self._state[:, 2] if self._state is not None else self._vented).copy()

    def mass_kg(self) -> NDArray:
        """Gas mass (kg) in each chamber now: P V / (R_s T)."""
        return self.chamber.air_mass_kg(self.bank.eps, self.bank.pressure_kpa)

    def _metered_kg(self) -> NDArray:
        """The mass of each chamber when last metered (kg)."""
        return self._state[:, 0].copy() if self._state is not None else self._m.copy()

    def reset(self) -> None:
        """Start metering from now (zero drawn and vented)."""
        if self._state is not None:
            st = self._state
            m = st[:, 0]
            if np.any(np.isnan(m)):  # not metered since the data's reset: from now
                st[:, 0] = np.where(np.isnan(m), self.mass_kg(), m)
            st[:, 1:] = 0.0
            self._m = st[:, 0].copy()
        else:
            self._supply[:] = 0.0
            self._vented[:] = 0.0
            self._m = self.mass_kg()
        self.start_kg = self._m.copy()
        self._taken = (self._m.copy(), np.zeros_like(self._m))

    def update(self) -> NDArray:
        """After a physics step: the mass change per chamber since the last update (kg, +
        drawn). In the engine the plugin has metered already: this only reads it."""
        m = self._metered_kg() if self._state is not None else self.mass_kg()
        dm = m - self._m
        if self._state is None:
            self._supply += np.maximum(dm, 0.0)
            self._vented += np.maximum(-dm, 0.0)
        self._m = m
        return dm

    def take(self) -> tuple[NDArray, NDArray]:
        """(net mass change, mass drawn) of each chamber (kg) since the last :meth:`take` (or
        :meth:`reset`), as metered after every physics step (here: after an :meth:`update`,
        made now)."""
        if self._state is None:
            self.update()
        m, s = self._metered_kg(), self.supply_kg
        m0, s0 = self._taken
        if np.all(np.isfinite(m)):  # a failed reading (NaN) is not the next step's start
            self._taken = (m, s)
        return m - m0, s - s0


class AirLedger:
    """The air figures of a v2 env's info, shared by Worm-v2 and Arm-v2: per step the flows a
    meter gives, per episode the air drawn and its supply exergy (:func:`supply_exergy_j`) at
    ``gas``'s supply pressure. ``dt_s``: the env step (s)."""

    def __init__(self, gas, dt_s: float) -> None:
        self.dt_s = float(dt_s)
        # supply_exergy_j's arithmetic in Python floats: (m rt) ln(P_s / P_atm)
        self._rt = float(gas.rt_j_kg)
        self._log_ratio = math.log((gas.supply_kpa + gas.atmosphere_kpa) / gas.atmosphere_kpa)
        self.reset()

    def reset(self) -> None:
        self.air_nl_episode = 0.0
        self.energy_j_episode = 0.0

    def step(self, info: dict, dm_kg: NDArray, drawn_kg: NDArray) -> dict:
        """Add the step's air to ``info`` (and return it): ``air_mass_flow_kg_s`` (n,) the net
        mass flow into each muscle over the step, ``air_nl`` (drawn in the step, normal
        litres), ``air_nl_episode``, ``supply_energy_j_episode`` (J). A step whose flows are
        not finite (a failed step) counts no air."""
        if not (np.isfinite(dm_kg).all() and np.isfinite(drawn_kg).all()):
            dm_kg, drawn_kg = np.zeros_like(dm_kg), np.zeros_like(drawn_kg)
        drawn = float(drawn_kg.sum())
        drawn_nl = drawn / RHO0_KG_M3 * 1e3  # normal_litres
        self.air_nl_episode += drawn_nl
        self.energy_j_episode += drawn * self._rt * self._log_ratio  # supply_exergy_j
        info.update(air_mass_flow_kg_s=dm_kg / self.dt_s, air_nl=drawn_nl,
                    air_nl_episode=self.air_nl_episode,
                    supply_energy_j_episode=self.energy_j_episode)
        return info
