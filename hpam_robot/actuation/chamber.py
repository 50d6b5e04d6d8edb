"""The muscles' chambers on the bank's grid: the gas model of :mod:`.pneumatics` per step.

:class:`ChamberModel` resamples a muscle's inner volume V(eps, p) (the table's ``volume_mm3``) on
the uniform (eps, p) grid of a :class:`~.bank.MuscleCurves` and evaluates, for every muscle at
once, the chamber pressure rate of eq. (1) of :mod:`.pneumatics`:

    x = clip(a1 L + a0, 0, x_hi), y = clip(p inv_dp, 0, y_hi)   (the curves' grid coordinates)
    V, dV/dx, dV/dy from the bilinear cell: V = ((c0 + fx c1) + fy c2) + (fx fy) c3,
                                             dV/dx = c1 + fy c3, dV/dy = c2 + fx c3
    dV/dt (motion) = dV/dx a1 dL/dt   (0 where x is clamped)
    P = (p + p_atm) 1e3, the reservoir S and gain k of the command (:func:`.pneumatics.source_and_gain`)
    q = +k S phi(P / S) if S >= P, else -k P phi(S / P)
    dp/dt (kPa/s) = (n (R_s T q - P dV/dt) / ((V + V_tube) + n P dV/dy inv_dp 1e-3)) 1e-3

and the bank advances p by explicit Euler, p += dt dp/dt (MuJoCo's Euler step of an activation,
which the in-engine actuator uses, so both agree bit for bit).

Regularisation near eps = 0, consistent with the force curves: below eps_floor the force is held
at F(eps_floor), so the volume continues linearly with the slope dV/deps at eps_floor (the true
V has an infinite slope at eps = 0, as F does). Work and p dV then agree there too.

At p = 0 the tables hold the relaxed volume at every eps (a convention: an unpressurised
contracted muscle is slack, its shape undefined), and below ~1 kPa the table's shapes move fast
with p (V(eps = 0.1) rises from 82 cm^3 at 0 to 108 at 0.13 kPa and 120 at 1 kPa: the
convention, interpolated, and the rubber holding the shape against a vanishing pressure). The
gas model takes instead, at every p below ``P_SLACK_KPA`` = 1 kPa, the volume at 1 kPa: a slack
muscle holds the volume of its shape at vanishing pressure, so the lowest pressures carry no
compliance. The floor is in kPa, not in grid cells, so the model does not change with the
curves' pressure resolution (it did: with the first cell only flattened, the default gait's
speed was 19.29 mm/s at n_p = 50 and 200, 19.21 at 300, 13.2 at 400 and 0.01 at 800,
``benchmarks/bench_frontier_worm.py``); on the default grid (1 kPa steps) both rules give the
same nodes. How a real slack bladder folds (and how much gas it takes before the pressure
rises) is not modelled.

Units: L in m, p in kPa (gauge), V in m^3, time in s.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .bank import MuscleCurves
from .layout import GAS
from .pneumatics import R_LINEAR, GasConfig, gas_rate_bound_per_s, mass_flow_kg_s

P_SLACK_KPA = 1.0
"""Below this pressure (kPa) the chamber keeps the volume it has at it (module docstring)."""
_FD_EPS = 1e-4  # central-difference step of dV/deps at eps_floor (table interpolation is C^1)


def _bilinear_cells(V: NDArray) -> NDArray:
    """Per-cell coefficients (c0, c1, c2, c3) of nodes V (n_p+1, n_e+1), with one padding row and
    column (c1, c2, c3 = 0 past the last node), flattened to ((n_p+1)(n_e+1), 4): the layout of
    :class:`MuscleCurves` cells for one field."""
    v00, v01, v10, v11 = V[:-1, :-1], V[:-1, 1:], V[1:, :-1], V[1:, 1:]
    c = np.stack([v00, v01 - v00, v10 - v00, ((v11 - v10) - v01) + v00], axis=2)
    nq, ne = c.shape[:2]
    cells = np.zeros((nq + 1, ne + 1, 4))
    cells[:nq, :ne] = c
    cells[nq, :ne, 0] = V[-1, :-1]
    cells[nq, :ne, 1] = V[-1, 1:] - V[-1, :-1]
    cells[:nq, ne, 0] = V[:-1, -1]
    cells[:nq, ne, 2] = V[1:, -1] - V[:-1, -1]
    cells[nq, ne, 0] = V[-1, -1]
    return np.ascontiguousarray(cells.reshape((nq + 1) * (ne + 1), 4))


def volume_nodes_m3(table, curves: MuscleCurves) -> NDArray:
    """V (m^3) on the curves' grid (n_p+1, n_e+1), linear below eps_floor (module docstring)."""
    fn = getattr(table, "volume_mm3", None)
    if not callable(fn):
        raise ValueError(
            "the gas model needs the muscle's volume: the table must have "
            "volume_mm3(eps, p_kpa) (hpam_core.table.ForceTable has)")
    e, p = curves.eps_nodes, np.maximum(curves.p_nodes_kpa, min(P_SLACK_KPA, curves.p_kpa_max))
    fl = curves.resolution.eps_floor
    E, P = np.meshgrid(np.maximum(e, fl), p)
    V = np.asarray(fn(E, P), dtype=float) * 1e-9
    slope = (np.asarray(fn(fl + _FD_EPS, p), float) - np.asarray(fn(fl - _FD_EPS, p), float)) \
        * (1e-9 / (2 * _FD_EPS))
    below = e < fl
    V[:, below] += (e[below] - fl)[None, :] * slope[:, None]
    # p < P_SLACK_KPA (p = 0 included) hold the volume at P_SLACK_KPA (module docstring): the
    # table's relaxed volume at p = 0 would be a fake compliance (a muscle held at eps = 0.05
    # gains ~29 cm^3 from p = 0 to 0.1 kPa)
    if not (np.all(np.isfinite(V)) and np.all(V > 0.0)):
        raise ValueError("the table's volume must be finite and > 0 on the grid")
    return V


class ChamberModel:
    """The gas model of the muscles of one bank (all muscles share the table and the gas).

    Parameters
    ----------
    gas : GasConfig
    curves : MuscleCurves
        The bank's curves (their grid is the volume's grid).
    table : the force table with ``volume_mm3`` (default ``curves.table``).

    The arrays of :meth:`pressure_rate_kpa_s` are (n,) float arrays; ``command`` is the
    regulator setpoint (kPa) or the valve opening in [-1, 1] (``gas.command``).
    """

    def __init__(self, gas: GasConfig, curves: MuscleCurves, table=None) -> None:
        if not isinstance(gas, GasConfig):
            raise ValueError(f"gas must be a GasConfig, got {type(gas).__name__}")
        if gas.command == "valve" and gas.supply_kpa > curves.p_kpa_max:
            raise ValueError(f"supply_kpa = {gas.supply_kpa:g} kPa must be <= the table's "
                             f"p_kpa_max = {curves.p_kpa_max:g} kPa (the force is not known "
                             "above it)")
        self.gas, self.curves = gas, curves
        self.volume_nodes = volume_nodes_m3(curves.table if table is None else table, curves)
        self.cells = _bilinear_cells(self.volume_nodes)
        self.stride = curves.stride
        # constants, computed once here and copied as they are into the in-engine actuator
        self.a0 = curves.inv_de
        self.a1 = -curves.inv_de / curves.h_max_m
        self.x_hi = curves.x_hi
        self.inv_dp = curves.inv_dp
        self.y_hi = curves.y_hi if hasattr(curves, "y_hi") else float(curves.resolution.n_p)
        self.n = gas.polytropic_n
        self.rt = gas.rt_j_kg
        self.k_flow = gas.flow_gain_kg_s_pa
        self.b = gas.critical_ratio
        self.inv_1mb = 1.0 / (1.0 - gas.critical_ratio)
        self.g_lin = gas.linear_slope
        self.p_atm_kpa = gas.atmosphere_kpa
        self.p_supply_pa = (gas.supply_kpa + gas.atmosphere_kpa) * 1e3
        self.v_tube = gas.tube_volume_m3
        self.dvdp_scale = curves.inv_dp * 1e-3  # dV/dy -> dV/dP (m^3/Pa)
        self.regulator = gas.command == "regulator"

    # ---- readouts for the guard and the tests ---------------------------------------------------
    @property
    def v_min_m3(self) -> float:
        """Smallest chamber volume (muscle + tube) on the grid (m^3)."""
        return float(self.volume_nodes.min()) + self.v_tube

    def rise_kpa_s(self) -> float:
        """Largest pressure rise rate (kPa/s): a relaxed, still chamber at p = 0 at the smallest
        volume filling from the highest setpoint (regulator) or the supply (valve, u = 1)."""
        g = self.gas
        src = (self.curves.p_kpa_max if self.regulator else g.supply_kpa) + g.atmosphere_kpa
        q = float(mass_flow_kg_s(src * 1e3, g.atmosphere_kpa * 1e3, self.k_flow, self.b,
                                 self.g_lin))
        return self.n * self.rt * q / self.v_min_m3 * 1e-3

    def rate_bound_per_s(self) -> float:
        """Largest |d(dp/dt)/dp| (1/s): see :func:`.pneumatics.gas_rate_bound_per_s`."""
        return gas_rate_bound_per_s(self.gas, self.v_min_m3)

    def gas_spring_n_per_m(self) -> float:
        """Stiffness (N/m) of the trapped gas at the highest pressure: n P (dF/dp)^2 / V, the
        force change of a closed chamber compressed by the motion (dF/dp at fixed eps from the
        force curves, eps >= eps_floor, V the smallest volume)."""
        c = self.curves
        dfdp = np.abs(np.diff(c.force_nodes, axis=0)) * c.inv_dp * 1e-3  # N/Pa
        i0 = math.ceil(c.x_lo)
        p_abs = (c.p_kpa_max + self.p_atm_kpa) * 1e3
        return self.n * p_abs * float(np.max(dfdp[:, i0:])) ** 2 / self.v_min_m3

    def volume_m3(self, eps, p_kpa) -> NDArray:
        """Chamber volume (muscle + tube, m^3) at (eps, p_kpa), the bilinear values the step uses."""
        e, p = np.asarray(eps, float), np.asarray(p_kpa, float)
        if e.shape != p.shape or e.ndim != 1:
            e, p = np.broadcast_arrays(e, p)
        # np.clip's values by np.minimum/np.maximum (the same, NaN included; no wrapper cost)
        x = np.minimum(np.maximum(e.ravel() * self.a0, 0.0), self.x_hi)
        y = np.minimum(np.maximum(p.ravel() * self.inv_dp, 0.0), self.y_hi)
        v, _, _ = self._cell(x, y)
        return (v + self.v_tube).reshape(e.shape)

    def air_mass_kg(self, eps, p_kpa) -> NDArray:
        """Gas mass (kg) in each chamber (muscle + tube) at (eps, p_kpa): the ideal gas
        P V / (R_s T) at the absolute pressure P and the volume :meth:`volume_m3`."""
        p = np.asarray(p_kpa, dtype=float)
        return (p + self.p_atm_kpa) * 1e3 * self.volume_m3(eps, p) / self.rt

    # ---- the per-step arithmetic ----------------------------------------------------------------
    def _cell(self, x: NDArray, y: NDArray):
        ix = x.astype(np.intp)
        iy = y.astype(np.intp)
        fx = x - ix
        fy = y - iy
        c = self.cells[iy * self.stride + ix]
        v = ((c[:, 0] + fx * c[:, 1]) + fy * c[:, 2]) + (fx * fy) * c[:, 3]
        return v, c[:, 1] + fy * c[:, 3], c[:, 2] + fx * c[:, 3]

    def pressure_rate_kpa_s(self, p_kpa: NDArray, command: NDArray, length_m: NDArray,
                            velocity_m_s: NDArray) -> NDArray:
        """dp/dt (kPa/s) of every chamber (module docstring), (n,) arrays in, (n,) out."""
        xr = length_m * self.a1 + self.a0
        moving = (xr >= 0.0) & (xr <= self.x_hi)
        x = np.minimum(np.maximum(xr, 0.0), self.x_hi)
        y = np.minimum(np.maximum(p_kpa * self.inv_dp, 0.0), self.y_hi)
        v, dvdx, dvdy = self._cell(x, y)
        dvdt = np.where(moving, dvdx * (self.a1 * velocity_m_s), 0.0)
        P = (p_kpa + self.p_atm_kpa) * 1e3
        if self.regulator:
            S = (command + self.p_atm_kpa) * 1e3
            k = np.full_like(P, self.k_flow)
        else:
            S = np.where(command > 0.0, self.p_supply_pa, self.p_atm_kpa * 1e3)
            k = np.abs(command) * self.k_flow
        fill = S >= P
        up = np.where(fill, S, P)
        dn = np.where(fill, P, S)
        r = dn / up
        s = (r - self.b) * self.inv_1mb
        phi = np.where(r <= self.b, 1.0,
                       np.where(r < R_LINEAR, np.sqrt(np.maximum(1.0 - s * s, 0.0)),
                                (1.0 - r) * self.g_lin))
        q = (k * up) * phi
        q = np.where(fill, q, -q)
        num = self.n * (self.rt * q - P * dvdt)
        den = (v + self.v_tube) + self.n * P * (dvdy * self.dvdp_scale)
        return (num / den) * 1e-3


GAS_FIELD_VERSION = GAS.version


def gas_field(chamber: ChamberModel) -> NDArray:
    """The in-engine actuator's gas data of ``chamber``: header (:data:`.layout.GAS`) then the
    volume cells (``hpam_muscle.c``); the constants are the ones :class:`ChamberModel` computes
    with."""
    c = chamber
    n_p = c.volume_nodes.shape[0] - 1
    n_e = c.volume_nodes.shape[1] - 1
    header = GAS.pack(mode=0.0 if c.regulator else 1.0, n_p=n_p, n_e=n_e, a0=c.a0, a1=c.a1,
                      x_hi=c.x_hi, inv_dp=c.inv_dp, y_hi=c.y_hi, n=c.n, rt=c.rt,
                      k_flow=c.k_flow, b=c.b, inv_1mb=c.inv_1mb, g_lin=c.g_lin,
                      p_atm=c.p_atm_kpa, supply=c.p_supply_pa, v_tube=c.v_tube,
                      dvdp_scale=c.dvdp_scale, r_lin=R_LINEAR)
    return np.concatenate([header, c.cells.ravel()])


__all__ = ["GAS_FIELD_VERSION", "ChamberModel", "gas_field", "volume_nodes_m3"]
