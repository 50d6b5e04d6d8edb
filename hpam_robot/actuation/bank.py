"""Table-driven h-PAM actuators on MuJoCo tendons.

One :class:`MuscleBank` drives any number of muscles, each a MuJoCo tendon (between the sites of
its two lids or plates) with a force actuator on it. Every physics step, not once per control
step, the bank

1. reads the tendon lengths L (m) after ``mj_step1`` (positions of this step, so there is no lag)
   and turns them into contractions ``eps = 1 - L / h_max`` (:func:`hpam_robot.units.contraction`);
2. advances the chamber pressures by first-order valve dynamics,
   ``dp/dt = (p_cmd - p) / tau`` (``valve_tau_s``), integrated exactly over the step, in the
   arithmetic of MuJoCo's ``filterexact`` activation (so the in-engine actuator of
   :mod:`.plugin` matches bit for bit): ``p += ((p_cmd - p) / tau) tau (1 - exp(-dt / tau))``;
   ``tau = 0`` makes the valve ideal (p = p_cmd);
3. looks up the muscle force F(eps, p) (N) and writes ``-F`` to the ``ctrl`` of the tendon's
   actuator (a positive tendon force lengthens a tendon, a muscle pulls), plus optional auxiliary
   outputs computed from the same lookup (the worm's wall pads, for instance);
4. lets ``mj_step2`` apply the forces and integrate.

The force of a step uses the pressure at the end of that step (step 2 before step 3): MuJoCo's
order for an actuator with ``actearly``, which the in-engine actuator sets.

The forces enter as actuator controls computed outside MuJoCo's integrator (no ``mjcb_*``
callback, so no global state and nothing that breaks ``MjData`` copies). Their stiffness is
therefore explicit: the timestep must resolve it (see ``benchmarks/bench_worm.py``).

The table lookup
----------------
A :class:`hpam_core.table.ForceTable` lookup is accurate but costs ~30 us a call (bicubic cells,
input checks), about a whole physics step of the worm. :class:`MuscleCurves` samples any object
with the :class:`ForceLookup` ``lookup`` method once, on a uniform (eps, p) grid, and the bank interpolates that grid bilinearly: a fixed dozen
numpy operations over all muscles (no per-muscle Python loop), a few microseconds in total. With
the default grid the bilinear values agree with the table to ~1e-4 relative away from eps -> 0
(``tests/robot/test_actuator.py``).

Regularisation near eps = 0: the table force grows without bound as eps -> 0 (~eps^-1/2). The
curves clamp eps from below at ``eps_floor`` (default 0.01): for eps < eps_floor, F = F(eps_floor),
so the stiffest part of the curve is |dF/deps| at eps_floor (at 50 kPa for the Table 1 muscle:
~3.6e4 N per unit contraction, 7e5 N/m). Stretch beyond h_max (eps < 0) is prevented by a tendon
limit, a MuJoCo constraint, not by this force.

Units: lengths in m, forces in N, pressures in kPa, time in s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from hpam_core.muscles import ForceLookup, MuscleModel

from .. import units

FieldFn = Callable[[NDArray, NDArray, NDArray, NDArray], NDArray]
"""An auxiliary curve: ``fn(eps, p_kpa, force_n, r_max_m) -> value`` on broadcast grids."""


@dataclass(frozen=True)
class CurveResolution:
    """Grid on which :class:`MuscleCurves` samples the table.

    n_eps       about this many intervals in eps over [0, eps_hi] (eps_hi: 1.02 x the largest
                eps_max; the spacing is adjusted to put eps_floor on a node), >= 16
    n_p         intervals in p over [0, p_kpa_max], >= 2
    eps_floor   contractions below it are clamped to it (regularises F ~ eps^-1/2), in (0, 0.1]
    """

    n_eps: int = 512
    n_p: int = 50
    eps_floor: float = 0.01

    def __post_init__(self) -> None:
        for name, lo in (("n_eps", 16), ("n_p", 2)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= 100_000:
                raise ValueError(f"{name} must be an integer in [{lo}, 100000], got {v!r}")
        if not (isinstance(self.eps_floor, (int, float)) and 0.0 < self.eps_floor <= 0.1):
            raise ValueError(f"eps_floor must be in (0, 0.1], got {self.eps_floor!r}")


def _eps_max_of(table: ForceLookup, p: NDArray, e_probe: NDArray) -> NDArray:
    """eps_max(p) from the table if it offers it, else the first probe eps where F reaches 0."""
    fn = getattr(table, "eps_max", None)
    if callable(fn):
        return np.asarray(fn(p), dtype=float)
    F = np.asarray(table.lookup(e_probe[None, :], p[:, None])[0])
    idx = np.argmax(F <= 0.0, axis=1)
    idx[~(F <= 0.0).any(axis=1)] = e_probe.size - 1
    return e_probe[idx]


class MuscleCurves:
    """A force table resampled on a uniform (eps, p) grid for the per-step lookup.

    Parameters
    ----------
    table : ForceLookup
        The muscle's table (F in N, r_max in mm, p in kPa); ``table.design`` gives h_max and r.
    resolution : CurveResolution
        The sampling grid and the eps regularisation.
    extra : mapping of name -> FieldFn
        Auxiliary curves evaluated on the same grid, e.g. the worm's pad target position.

    Fields: ``names`` = ("tendon_force_n", "r_max_m", *extra); ``tendon_force_n`` is -F (N, the
    actuator control of a pulling muscle), ``r_max_m`` the bulge radius in m.
    """

    def __init__(
        self,
        table: ForceLookup,
        *,
        resolution: CurveResolution = CurveResolution(),
        extra: Mapping[str, FieldFn] | None = None,
        h_max_mm: float | None = None,
    ) -> None:
        if not callable(getattr(table, "lookup", None)):
            raise ValueError(
                f"table must have a lookup(eps, p_kpa) method, got {type(table)}"
            )
        design = getattr(table, "design", None)
        if h_max_mm is None:
            if design is None:
                raise ValueError("h_max_mm is required when the table has no design")
            h_max_mm = design.h_max_mm
        if not (isinstance(h_max_mm, (int, float)) and math.isfinite(h_max_mm) and h_max_mm > 0):
            raise ValueError(f"h_max_mm must be > 0 mm, got {h_max_mm!r}")
        p_max = float(table.p_kpa_max)
        if not (math.isfinite(p_max) and p_max > 0.0):
            raise ValueError(f"table.p_kpa_max must be > 0 kPa, got {p_max!r}")
        extra = dict(extra or {})
        self.table = table
        self.design = design
        self.resolution = resolution
        self.h_max_m = units.mm_to_m(h_max_mm)
        self.p_kpa_max = p_max
        res = resolution
        p_nodes = np.linspace(0.0, p_max, res.n_p + 1)
        em = _eps_max_of(table, p_nodes, np.linspace(0.0, 0.6, 601))
        self.eps_max_nodes = em
        eps_top = 1.02 * float(np.max(em))
        if not eps_top > res.eps_floor:
            raise ValueError(
                f"eps_floor = {res.eps_floor} must be below the largest eps_max {eps_top / 1.02:.4f}"
            )
        # uniform spacing with eps_floor on a node, so the clamp is exact
        k_floor = max(1, round(res.eps_floor / (eps_top / res.n_eps)))
        de = res.eps_floor / k_floor
        n_e = math.ceil(eps_top / de)
        eps_hi = n_e * de
        self.eps_hi = eps_hi
        e_nodes = np.arange(n_e + 1) * de
        self.eps_nodes = e_nodes
        self.p_nodes_kpa = p_nodes
        E, P = np.meshgrid(np.maximum(e_nodes, res.eps_floor), p_nodes)
        F, dF, r_mm = (np.asarray(a, dtype=float) for a in table.lookup(E, P))
        r_m = units.mm_to_m(r_mm)
        fields = {"tendon_force_n": -F, "r_max_m": r_m}
        for name, fn in extra.items():
            if name in fields:
                raise ValueError(f"extra curve name {name!r} is reserved")
            v = np.broadcast_to(np.asarray(fn(E, P, F, r_m), dtype=float), E.shape)
            fields[name] = v
        for name, v in fields.items():
            if not np.all(np.isfinite(v)):
                raise ValueError(f"curve {name!r} holds non-finite values")
        self.names: tuple[str, ...] = tuple(fields)
        self.nodes = np.stack([fields[k] for k in self.names], axis=-1)  # (n_p+1, n_e+1, nf)
        self.stiffness_nodes = np.asarray(dF)  # dF/deps (N), for diagnostics
        self.force_nodes = F
        # Per-cell bilinear coefficients: value = c0 + c1 fx + c2 fy + c3 fx fy.
        V = self.nodes
        v00, v01 = V[:-1, :-1], V[:-1, 1:]  # (p, e) corners: [p][e]
        v10, v11 = V[1:, :-1], V[1:, 1:]
        c = np.stack([v00, v01 - v00, v10 - v00, v11 - v10 - v01 + v00], axis=2)
        # one extra cell row/column so p = p_max and eps = eps_hi index a valid cell
        nq, ne = c.shape[:2]
        cells = np.zeros((nq + 1, ne + 1, 4, V.shape[-1]))
        cells[:nq, :ne] = c
        cells[nq, :ne, 0] = V[-1, :-1]
        cells[nq, :ne, 1] = V[-1, 1:] - V[-1, :-1]
        cells[:nq, ne, 0] = V[:-1, -1]
        cells[:nq, ne, 2] = V[1:, -1] - V[:-1, -1]
        cells[nq, ne, 0] = V[-1, -1]
        self.cells = np.ascontiguousarray(cells.reshape((nq + 1) * (ne + 1), 4, V.shape[-1]))
        self.stride = ne + 1
        self._cells_cache: dict[tuple[int, ...], NDArray] = {}
        self.inv_de = 1.0 / de
        self.inv_dp = res.n_p / p_max
        self.x_lo = float(k_floor)  # eps_floor
        self.x_hi = float(n_e)  # eps >= eps_hi: the last node (F = 0)
        self.y_hi = float(res.n_p)  # p >= p_max: the last node

    def cells_for(self, columns: tuple[int, ...]) -> NDArray:
        """The cell coefficients with the given field columns (cached; read-only)."""
        got = self._cells_cache.get(columns)
        if got is None:
            got = np.ascontiguousarray(self.cells[:, :, list(columns)])
            got.setflags(write=False)
            self._cells_cache[columns] = got
        return got

    def field(self, name: str) -> int:
        """Column index of a curve in the lookup output."""
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(f"unknown curve {name!r}; curves: {list(self.names)}") from None

    def evaluate(self, eps, p_kpa) -> NDArray:
        """All curves at (eps, p_kpa), shape broadcast + (n_fields,): the bank's exact arithmetic."""
        e, p = np.broadcast_arrays(np.asarray(eps, float), np.asarray(p_kpa, float))
        shape = e.shape
        x = np.clip(e.ravel() * self.inv_de, self.x_lo, self.x_hi)
        y = np.clip(p.ravel() * self.inv_dp, 0.0, self.y_hi)
        out = bilinear(self.cells, self.stride, x, y)
        return out.reshape(shape + (len(self.names),))

    def evaluate_field(self, eps, p_kpa, name: str) -> NDArray:
        """Curve ``name`` at (eps, p_kpa): ``evaluate(eps, p_kpa)[..., field(name)]``, the same
        values, with that column's cells only."""
        col = self.field(name)
        e, p = np.asarray(eps, float), np.asarray(p_kpa, float)
        if e.shape != p.shape:
            e, p = np.broadcast_arrays(e, p)
        x = np.minimum(np.maximum(e.ravel() * self.inv_de, self.x_lo), self.x_hi)  # np.clip
        y = np.minimum(np.maximum(p.ravel() * self.inv_dp, 0.0), self.y_hi)
        return bilinear(self.cells_for((col,)), self.stride, x, y)[:, 0].reshape(e.shape)

    def force_n(self, eps, p_kpa) -> NDArray:
        """Muscle force F >= 0 (N) of the curves (as applied by the bank)."""
        return -self.evaluate(eps, p_kpa)[..., 0]

    def eps_max(self, p_kpa) -> NDArray:
        """eps_max(p) interpolated from the table's values at the grid pressures."""
        return np.interp(p_kpa, self.p_nodes_kpa, self.eps_max_nodes)

    def max_stiffness_n_per_m(self, p_kpa: float | None = None) -> float:
        """Largest |dF/dL| (N/m) the bank can apply at pressure p (default p_kpa_max): the slope
        at eps_floor or the steepest secant of the sampled curve, whichever is larger."""
        p = self.p_kpa_max if p_kpa is None else float(p_kpa)
        j = round(p * self.inv_dp)
        F = self.force_nodes[j]
        sec = np.abs(np.diff(F)) * self.inv_de
        i0 = int(np.ceil(self.x_lo))
        return float(np.max(sec[i0:])) / self.h_max_m


def bilinear(cells: NDArray, stride: int, x: NDArray, y: NDArray) -> NDArray:
    """The bilinear cell values at grid coordinates x, y (n,) (already clipped to the grid):
    ``((c0 + fx c1) + fy c2) + (fx fy) c3`` per field, (n, n_fields). Elementwise IEEE operations
    in this order, the arithmetic the in-engine actuator (``hpam_muscle.c``) repeats."""
    ix = x.astype(np.intp)
    iy = y.astype(np.intp)
    fx = (x - ix)[:, None]
    fy = (y - iy)[:, None]
    C = cells[iy * stride + ix]  # (n, 4, n_fields)
    out = C[:, 0] + fx * C[:, 1]
    out += fy * C[:, 2]
    out += (fx * fy) * C[:, 3]
    return out


@dataclass(frozen=True)
class AuxOutput:
    """An extra per-muscle output of the bank: curve ``field`` written to the ``ctrl`` of
    ``actuators`` (shape (n_muscles, k): k actuators per muscle get the same value)."""

    field: str
    actuators: NDArray


def _resolve_ids(model: mujoco.MjModel, objtype, items: Sequence, what: str) -> NDArray:
    ids = []
    for it in items:
        if isinstance(it, (int, np.integer)):
            i = int(it)
        else:
            i = mujoco.mj_name2id(model, objtype, str(it))
        n = {mujoco.mjtObj.mjOBJ_TENDON: model.ntendon, mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu}[
            objtype
        ]
        if not 0 <= i < n:
            raise ValueError(f"{what}: no {what[:-1]} {it!r} in the model")
        ids.append(i)
    return np.asarray(ids, dtype=np.intp)


def _view(arr: NDArray, ids: NDArray):
    """A writable view of arr[ids] when ids are contiguous and increasing, else None."""
    flat = ids.ravel()
    if flat.size and np.all(np.diff(flat) == 1):
        return arr[flat[0] : flat[-1] + 1].reshape(ids.shape)
    return None


class TendonReadouts:
    """Readouts of muscles on tendons, shared by :class:`MuscleBank` and the in-engine
    :class:`~hpam_robot.actuation.engine.EngineBank` (needs ``data``, ``tendon_ids``, ``curves``,
    ``n`` and ``force_n``)."""

    def checked_command(self, p_kpa) -> NDArray:
        """``p_kpa`` as a float array after the checks of ``set_command`` (shape (n,) or (),
        each in [0, p_kpa_max] kPa)."""
        p = np.asarray(p_kpa, dtype=float)
        if p.shape not in ((), (self.n,)):
            raise ValueError(f"p_kpa must have shape ({self.n},) or be a scalar, got {p.shape}")
        pmax = self.curves.p_kpa_max
        if not np.all(np.isfinite(p)) or np.any(p < 0.0) or np.any(p > pmax):
            raise ValueError(f"p_kpa must be in [0, {pmax:g}] kPa, got {p}")
        return p

    @property
    def lengths_m(self) -> NDArray:
        """Tendon lengths (m), a copy."""
        return self.data.ten_length[self.tendon_ids].copy()

    @property
    def eps(self) -> NDArray:
        """Contractions 1 - L / h_max (dimensionless), a copy."""
        return 1.0 - self.data.ten_length[self.tendon_ids] / self.curves.h_max_m

    @property
    def eps_rate(self) -> NDArray:
        """d eps / dt (1/s), a copy."""
        return -self.data.ten_velocity[self.tendon_ids] / self.curves.h_max_m

    def stretch_max(self) -> float:
        """Largest L / h_max - 1 over the muscles (> 0: a muscle stretched past h_max)."""
        return float(self.data.ten_length[self.tendon_ids].max()) / self.curves.h_max_m - 1.0

    def work_bound_j(self) -> float:
        """Work of one full contraction of every muscle at the largest pressure (J): an upper
        bound for the kinetic energy the muscles can pump in from rest in one stroke."""
        c = self.curves
        e = np.linspace(0.0, c.eps_hi, 2001)
        return self.n * float(np.trapezoid(c.force_n(e, c.p_kpa_max), e)) * c.h_max_m


class MuscleBank(TendonReadouts):
    """A bank of table-driven muscles on the tendons of one (model, data) pair.

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The integrator must not be RK4 (the bank splits each step into mj_step1/mj_step2).
    curves : MuscleCurves
        Resampled table (shared freely between banks and threads: read-only).
    tendons, actuators : sequences of names or ids, one per muscle
        The muscle's tendon and the force actuator on it (gain 1, bias 0, no ctrl limits).
    valve_tau_s : float
        Valve time constant tau (s) of dp/dt = (p_cmd - p) / tau, >= 0 (0: ideal valve).
    aux : sequence of AuxOutput
        Further outputs computed from the same lookup.
    chamber : hpam_robot.actuation.chamber.ChamberModel, optional
        The gas model (ISO 6358 valve into the muscle's volume): replaces the first-order valve
        (``valve_tau_s`` is then unused); the command is then the regulator setpoint (kPa) or
        the valve opening in [-1, 1], as ``chamber.gas.command`` says.

    Arrays owned by the bank (views are valid for its life; units in the names):
    ``command_kpa`` (n,), ``pressure_kpa`` (n,), ``output`` (n, n_fields) of the last lookup.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        curves: MuscleCurves,
        tendons: Sequence,
        actuators: Sequence,
        *,
        valve_tau_s: float = 0.05,
        aux: Sequence[AuxOutput] = (),
        chamber=None,
    ) -> None:
        if model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            raise ValueError(
                "model.opt.integrator must be Euler, implicit or implicitfast (RK4 cannot be "
                "split into mj_step1/mj_step2)"
            )
        tau = float(valve_tau_s)
        if not (math.isfinite(tau) and 0.0 <= tau <= 10.0):
            raise ValueError(f"valve_tau_s must be in [0, 10] s, got {valve_tau_s!r}")
        self.model, self.data, self.curves = model, data, curves
        self.tendon_ids = _resolve_ids(model, mujoco.mjtObj.mjOBJ_TENDON, tendons, "tendons")
        self.actuator_ids = _resolve_ids(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuators,
                                         "actuators")
        n = self.tendon_ids.size
        if n == 0 or self.actuator_ids.size != n:
            raise ValueError(
                f"tendons and actuators must be non-empty and of equal length, got {n} and "
                f"{self.actuator_ids.size}"
            )
        for a in self.actuator_ids:
            if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_TENDON:
                raise ValueError(f"actuator {a} does not act on a tendon")
        if not np.array_equal(model.actuator_trnid[self.actuator_ids, 0], self.tendon_ids):
            raise ValueError("actuators[i] must act on tendons[i]")
        self.n = n
        self.valve_tau_s = tau
        # MuJoCo's filterexact step: tau clamped below at mjMINVAL, then
        # p + ((cmd - p) / tau) * tau * (1 - exp(-dt / tau)) (mj_nextActivation)
        self._tau = max(mujoco.mjMINVAL, tau)
        self._keep = 1.0 - math.exp(-model.opt.timestep / self._tau)
        if chamber is not None and chamber.curves is not curves:
            raise ValueError("chamber must be built on the bank's curves")
        self.chamber = chamber
        self._dt = model.opt.timestep
        self.command_kpa = np.zeros(n)
        self.pressure_kpa = np.zeros(n)
        self._dp = np.zeros(n)
        # Output columns: the force, then each aux field once per actuator it drives. The bank's
        # cells hold exactly these columns, so one lookup produces every control; when the
        # actuators are laid out muscle by muscle (as the worm builder does) it writes straight
        # into data.ctrl.
        cols, ids = [0], [self.actuator_ids[:, None]]
        self.aux_columns: dict[str, int] = {}
        for ao in aux:
            a = np.asarray(ao.actuators, dtype=np.intp)
            if a.ndim == 1:
                a = a[:, None]
            if a.ndim != 2 or a.shape[0] != n:
                raise ValueError(f"aux {ao.field!r}: actuators must have {n} rows, got {a.shape}")
            if a.min() < 0 or a.max() >= model.nu:
                raise ValueError(f"aux {ao.field!r}: actuator ids must be in [0, {model.nu})")
            self.aux_columns[ao.field] = len(cols)
            cols += [curves.field(ao.field)] * a.shape[1]
            ids.append(a)
        self.ctrl_ids = np.hstack(ids)
        if np.unique(self.ctrl_ids).size != self.ctrl_ids.size:
            raise ValueError("an actuator is driven by more than one output")
        self._cells = curves.cells_for(tuple(cols))
        view = _view(data.ctrl, self.ctrl_ids)
        self._direct = view is not None
        self.output = view if view is not None else np.zeros(self.ctrl_ids.shape)
        self._len = _view(data.ten_length, self.tendon_ids)
        # scratch (preallocated: the step allocates as little as possible)
        self._x = np.empty(n)
        self._y = np.empty(n)
        self._a1 = -curves.inv_de / curves.h_max_m  # x = (1 - L / h) / de = a0 + a1 L
        self._a0 = curves.inv_de

    # ---- commands and state ------------------------------------------------------------------
    def set_command(self, p_kpa) -> None:
        """Commanded pressures (kPa), shape (n,) or scalar, each in [0, p_kpa_max]."""
        if self.chamber is not None and self.chamber.gas.command == "valve":
            p = np.asarray(p_kpa, dtype=float)
            if p.shape not in ((), (self.n,)):
                raise ValueError(f"openings must have shape ({self.n},) or be a scalar, got "
                                 f"{p.shape}")
            if not np.all(np.isfinite(p)) or np.any(np.abs(p) > 1.0):
                raise ValueError(f"valve openings must be in [-1, 1], got {p}")
            self.command_kpa[:] = p
            return
        self.command_kpa[:] = self.checked_command(p_kpa)

    def reset(self, pressure_kpa=0.0) -> None:
        """Set chamber and commanded pressures (kPa) and recompute the controls from ``data``."""
        if self.chamber is not None and self.chamber.gas.command == "valve":
            self.set_command(0.0)  # valves closed
            self.pressure_kpa[:] = pressure_kpa
        else:
            self.set_command(pressure_kpa)
            self.pressure_kpa[:] = self.command_kpa
        mujoco.mj_forward(self.model, self.data)
        self.apply()

    @property
    def force_n(self) -> NDArray:
        """Muscle forces F >= 0 (N) applied in the last step, a copy."""
        return -self.output[:, 0]

    def aux_value(self, field: str) -> NDArray:
        """The last value (n,) of an auxiliary output, a copy."""
        try:
            return self.output[:, self.aux_columns[field]].copy()
        except KeyError:
            raise ValueError(f"no aux output {field!r}; outputs: {list(self.aux_columns)}") from None

    # ---- the per-step work -------------------------------------------------------------------
    def _lookup(self) -> None:
        c = self.curves
        x, y = self._x, self._y
        L = self._len if self._len is not None else self.data.ten_length[self.tendon_ids]
        np.multiply(L, self._a1, out=x)
        np.add(x, self._a0, out=x)
        np.maximum(x, c.x_lo, out=x)
        np.minimum(x, c.x_hi, out=x)
        np.multiply(self.pressure_kpa, c.inv_dp, out=y)
        np.maximum(y, 0.0, out=y)
        np.minimum(y, c.y_hi, out=y)
        self.output[...] = bilinear(self._cells, c.stride, x, y)
        if not self._direct:
            self.data.ctrl[self.ctrl_ids] = self.output

    def apply(self) -> None:
        """Compute the controls from the current ``data`` state (after mj_step1 or mj_forward)
        and the current chamber pressures, without advancing the valves."""
        self._lookup()

    def advance_valves(self) -> None:
        """One timestep of the valves: the first-order lag (exact for a held command), or the
        gas model's explicit Euler step p += dp/dt dt (MuJoCo's Euler step of an activation)."""
        if self.chamber is not None:
            ids = self.actuator_ids  # gear 1 on the tendon: the tendon's length and velocity
            rate = self.chamber.pressure_rate_kpa_s(self.pressure_kpa, self.command_kpa,
                                                    self.data.actuator_length[ids],
                                                    self.data.actuator_velocity[ids])
            self.pressure_kpa[:] = self.pressure_kpa + rate * self._dt
            return
        p, dp = self.pressure_kpa, self._dp
        if self.valve_tau_s == 0.0:
            p[:] = self.command_kpa
            return
        np.subtract(self.command_kpa, p, out=dp)  # MuJoCo's act_dot = (ctrl - act) / tau
        np.divide(dp, self._tau, out=dp)
        np.multiply(dp, self._tau, out=dp)  # then act + act_dot * tau * (1 - exp(-dt / tau))
        np.multiply(dp, self._keep, out=dp)
        np.add(p, dp, out=p)

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps: mj_step1, valves, lookup, controls, mj_step2."""
        m, d = self.model, self.data
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        for _ in range(nstep):
            step1(m, d)
            self.advance_valves()
            self._lookup()
            step2(m, d)


__all__ = [
    "AuxOutput",
    "CurveResolution",
    "FieldFn",
    "ForceLookup",
    "MuscleBank",
    "MuscleCurves",
    "MuscleModel",
    "TendonReadouts",
    "bilinear",
]
