"""Chamber gas and valve flow of a pneumatic muscle: pure functions (numpy) and their parameters.

The chamber
-----------
Ideal gas in the muscle's inner volume V(eps, p) (from its force table) plus a tube volume
V_tube, polytropic with exponent n (n = 1: isothermal, the default; n = 1.4: adiabatic air). With
the absolute pressure P = p + p_atm and the net mass inflow q_m (kg/s),

    d(P V^n) / dt = n R_s T q_m V^(n-1)   <=>   dP/dt = n (R_s T q_m - P dV/dt) / V,

and since V depends on p as well as on eps (the membrane bulges more at a higher pressure),
dV/dt = V_eps eps_dot + V_p dP/dt, which gives the rate this module integrates,

    dP/dt = n (R_s T q_m - P V_eps eps_dot) / (V + n P V_p).                          (1)

T is the gas temperature (constant: the chamber's walls hold it for n = 1; for n > 1 T is the
supply temperature of the inflow, the usual simplification of the polytropic model).

The valve: ISO 6358
-------------------
Mass flow from an upstream absolute pressure P1 to a downstream P2 <= P1 through a component of
sonic conductance C (m^3/(s Pa)) and critical pressure ratio b, at upstream temperature T1
(ISO 6358-1; the catalogue form in e.g. SMC's "Solenoid Valves Flow Characteristics" front
matter):

    q_m = C rho0 sqrt(T0 / T1) P1 phi(P2 / P1),
    phi(r) = 1                                  for r <= b       (choked),
    phi(r) = sqrt(1 - ((r - b) / (1 - b))^2)    for b < r < 1    (subsonic, the elliptic law),

with rho0 = 1.185 kg/m^3 and T0 = 293.15 K (ISO 8778 reference atmosphere, "ANR"). The elliptic
law has an infinite slope at r = 1, so the pressure of a chamber approaching its source would be
an infinitely stiff ODE. This module replaces it above r_lin = ``R_LINEAR`` (0.999) by the
straight line to phi(1) = 0 (a laminar-like end: flow proportional to the pressure difference),
which changes phi by less than phi(r_lin) = 0.05 and only within 0.1 % of equilibrium, and gives
the finite slope that bounds the explicit step (:func:`gas_rate_bound_per_s`).

Commands
--------
- ``"regulator"`` (default): the command is the setpoint p_set (gauge kPa) of a relieving
  pressure regulator whose flow path has the valve's (C, b): the chamber exchanges gas with a
  reservoir at p_set in either direction (fills while p < p_set, relieves while p > p_set).
- ``"valve"``: the command u in [-1, 1] opens a proportional 3/3 valve: u > 0 connects the
  chamber to the supply (conductance u C), u < 0 to the atmosphere (conductance |u| C).

Arithmetic: every function is elementwise IEEE arithmetic and ``sqrt`` (correctly rounded in
numpy and in C), written in the order the in-engine actuator repeats.

Units: SI inside (Pa, m^3, kg, s, K); the parameters carry theirs in their names; gauge
pressures in kPa at the surface, as everywhere in hpam.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

R_AIR_J_KG_K = 287.05
"""Specific gas constant of dry air, J/(kg K) (R / M = 8.314462 / 0.0289647)."""
RHO0_KG_M3 = 1.185
"""ISO 6358 / ISO 8778 reference density of air (20 C, 100 kPa, 65 % RH), kg/m^3."""
T0_K = 293.15
"""ISO 6358 reference temperature, K."""
R_LINEAR = 0.999
"""Pressure ratio above which the elliptic flow law is replaced by a line to zero flow at r = 1
(finite slope at equilibrium; see the module docstring)."""
DM3_S_BAR = 1e-8
"""1 dm^3/(s bar), the catalogue unit of C, in m^3/(s Pa)."""

COMMANDS = ("regulator", "valve")


@dataclass(frozen=True)
class GasConfig:
    """Pneumatic supply, valve and chamber parameters (documented defaults, not measurements).

    command                   "regulator" (command = setpoint, gauge kPa) or "valve" (command =
                              opening u in [-1, 1]); see the module docstring
    sonic_conductance_dm3_s_bar  valve C, in (0, 100] dm^3/(s bar). Default 0.5: a typical
                              catalogue figure of a small (1/8", ~2 mm orifice) solenoid valve or
                              electronic regulator, not a measured one
    critical_ratio            valve b, in [0, 0.95]. Default 0.3: typical catalogue value (small
                              valves give 0.2-0.5; SMC's worked example uses C = 2, b = 0.3)
    supply_kpa                gauge supply pressure of the "valve" command, in (0, 1000] kPa.
                              Default 50: the muscles' working pressure, held by a regulator
                              upstream of the valve (the paper runs its prototype at 50 kPa)
    atmosphere_kpa            absolute ambient pressure, in [50, 200] kPa (default 101.325, the
                              standard atmosphere)
    temperature_k             gas (and supply) temperature, in [200, 400] K (default 293.15:
                              20 C, the ISO 6358 reference)
    tube_volume_cm3           dead volume of the tube and fittings per muscle, in [0, 1000] cm^3.
                              Default 0; 1 m of 4 mm bore tube holds 12.6 cm^3
    polytropic_n              exponent n of the chamber process, in [1, 1.4] (1: isothermal,
                              default; 1.4: adiabatic)
    """

    command: str = "regulator"
    sonic_conductance_dm3_s_bar: float = 0.5
    critical_ratio: float = 0.3
    supply_kpa: float = 50.0
    atmosphere_kpa: float = 101.325
    temperature_k: float = 293.15
    tube_volume_cm3: float = 0.0
    polytropic_n: float = 1.0

    def __post_init__(self) -> None:
        if self.command not in COMMANDS:
            raise ValueError(f"command must be one of {COMMANDS}, got {self.command!r}")
        for name, lo, hi, lo_open in (
            ("sonic_conductance_dm3_s_bar", 0.0, 100.0, True),
            ("critical_ratio", 0.0, 0.95, False),
            ("supply_kpa", 0.0, 1000.0, True),
            ("atmosphere_kpa", 50.0, 200.0, False),
            ("temperature_k", 200.0, 400.0, False),
            ("tube_volume_cm3", 0.0, 1000.0, False),
            ("polytropic_n", 1.0, 1.4, False),
        ):
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            if not ok or not ((v > lo) if lo_open else (v >= lo)) or v > hi:
                br = "(" if lo_open else "["
                raise ValueError(f"{name} must be in {br}{lo}, {hi}], got {v!r}")

    def with_(self, **changes) -> GasConfig:
        """A copy with some fields changed (validated again)."""
        from dataclasses import replace

        return replace(self, **changes)

    # ---- derived (SI) -------------------------------------------------------------------
    @property
    def conductance_m3_s_pa(self) -> float:
        return self.sonic_conductance_dm3_s_bar * DM3_S_BAR

    @property
    def flow_gain_kg_s_pa(self) -> float:
        """C rho0 sqrt(T0 / T): choked mass flow per Pa of upstream pressure, kg/(s Pa)."""
        return self.conductance_m3_s_pa * RHO0_KG_M3 * math.sqrt(T0_K / self.temperature_k)

    @property
    def rt_j_kg(self) -> float:
        """R_s T, J/kg."""
        return R_AIR_J_KG_K * self.temperature_k

    @property
    def tube_volume_m3(self) -> float:
        return self.tube_volume_cm3 * 1e-6

    @property
    def linear_slope(self) -> float:
        """phi(r_lin) / (1 - r_lin): the slope of the flow function's linear end."""
        return linear_slope(self.critical_ratio)


def linear_slope(b: float) -> float:
    """phi(R_LINEAR) / (1 - R_LINEAR) for critical ratio b (the linear end of :func:`flow_function`)."""
    s = (R_LINEAR - b) / (1.0 - b)
    return math.sqrt(1.0 - s * s) / (1.0 - R_LINEAR)


def flow_function(r, b: float, slope: float | None = None) -> NDArray:
    """ISO 6358 flow function phi(r) in [0, 1] of the pressure ratio r = P2 / P1 in [0, 1]
    (choked for r <= b, elliptic above, linear to 0 above ``R_LINEAR``). ``slope``: the
    precomputed :func:`linear_slope` (b)."""
    r = np.asarray(r, dtype=float)
    g = linear_slope(b) if slope is None else slope
    s = (r - b) / (1.0 - b)
    sub = np.sqrt(np.maximum(1.0 - s * s, 0.0))
    lin = (1.0 - r) * g
    return np.where(r <= b, 1.0, np.where(r < R_LINEAR, sub, np.maximum(lin, 0.0)))


def mass_flow_kg_s(p_up_pa, p_down_pa, gain_kg_s_pa: float, b: float,
                   slope: float | None = None) -> NDArray:
    """ISO 6358 mass flow (kg/s, >= 0) from absolute P1 = ``p_up_pa`` to P2 = ``p_down_pa``
    (0 where P2 >= P1); ``gain_kg_s_pa`` = C rho0 sqrt(T0 / T1)."""
    p1 = np.asarray(p_up_pa, dtype=float)
    p2 = np.asarray(p_down_pa, dtype=float)
    pos = p1 > p2
    r = np.where(pos, p2 / np.where(pos, p1, 1.0), 1.0)
    return np.where(pos, (gain_kg_s_pa * p1) * flow_function(r, b, slope), 0.0)


def net_inflow_kg_s(p_pa, source_pa, gain_kg_s_pa, b: float,
                    slope: float | None = None) -> NDArray:
    """Mass flow (kg/s) into a chamber at absolute ``p_pa`` from a reservoir at ``source_pa``
    through (gain, b): positive when filling, negative when venting into the reservoir."""
    p = np.asarray(p_pa, dtype=float)
    s = np.asarray(source_pa, dtype=float)
    return np.where(s >= p, mass_flow_kg_s(s, p, gain_kg_s_pa, b, slope),
                    -mass_flow_kg_s(p, s, gain_kg_s_pa, b, slope))


def pressure_rate_pa_s(p_pa, v_m3, dv_deps, eps_rate, dv_dp_m3_pa, q_kg_s, rt_j_kg: float,
                       n: float = 1.0) -> NDArray:
    """dP/dt (Pa/s) of eq. (1): absolute pressure ``p_pa``, volume ``v_m3`` (muscle + tube),
    dV/deps (m^3), eps_dot (1/s), dV/dP (m^3/Pa), net inflow ``q_kg_s``, R_s T (J/kg)."""
    p = np.asarray(p_pa, dtype=float)
    num = n * (rt_j_kg * np.asarray(q_kg_s) - p * (np.asarray(dv_deps) * eps_rate))
    return num / (np.asarray(v_m3) + n * p * np.asarray(dv_dp_m3_pa))


def source_and_gain(config: GasConfig, command) -> tuple[NDArray, NDArray]:
    """The reservoir absolute pressure (Pa) and flow gain (kg/(s Pa)) a command connects the
    chamber to: the setpoint for a regulator; the supply (u > 0) or the atmosphere (u < 0) with
    conductance |u| C for a valve. Broadcasts over ``command``."""
    u = np.asarray(command, dtype=float)
    atm = config.atmosphere_kpa * 1e3
    k = config.flow_gain_kg_s_pa
    if config.command == "regulator":
        return (u + config.atmosphere_kpa) * 1e3, np.full_like(u, k)
    src = np.where(u > 0.0, (config.supply_kpa + config.atmosphere_kpa) * 1e3, atm)
    return src, np.abs(u) * k


def gas_rate_bound_per_s(config: GasConfig, v_min_m3: float) -> float:
    """The largest |d(dP/dt)/dP| (1/s) of a chamber of volume >= ``v_min_m3`` (m^3, muscle +
    tube) fed by the valve: n R_s T C rho0 sqrt(T0/T) slope / V, the linear end of the flow law
    (the steepest part of phi). Explicit Euler on the pressure is stable for dt < 2 / bound."""
    if not v_min_m3 > 0.0:
        raise ValueError(f"v_min_m3 must be > 0 m^3, got {v_min_m3!r}")
    return (config.polytropic_n * config.rt_j_kg * config.flow_gain_kg_s_pa
            * config.linear_slope / v_min_m3)


__all__ = [
    "COMMANDS",
    "DM3_S_BAR",
    "RHO0_KG_M3",
    "R_AIR_J_KG_K",
    "R_LINEAR",
    "T0_K",
    "GasConfig",
    "flow_function",
    "gas_rate_bound_per_s",
    "linear_slope",
    "mass_flow_kg_s",
    "net_inflow_kg_s",
    "pressure_rate_pa_s",
    "source_and_gain",
]
