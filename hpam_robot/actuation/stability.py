"""The stability guard: the explicit timestep bound of a robot's stiffest elements.

MuJoCo integrates velocity-dependent forces implicitly (joint damping), never position stiffness:
a force-length curve applied as an actuator force, a position servo and a joint spring are all
explicit springs. For semi-implicit (symplectic) Euler, a spring k on a mass m is stable only for
``dt < 2 / omega = 2 sqrt(m / k)``, and is accurate well below that. A first-order pressure ODE
with rate constant lambda integrated by explicit Euler needs ``dt < 2 / lambda``. Past these
bounds a run does not blow up at once: it pumps energy in, and the worm crawls backward without
a warning (``benchmarks/bench_stability.py``). The guard makes that impossible: a robot lists its
elements (:class:`Element`), :func:`assess` takes the smallest bound, and :func:`enforce`
raises (or warns) when the timestep exceeds ``SAFETY`` times it, naming the element and the
largest safe timestep.

The muscle's stiffness and its valve
------------------------------------
The curve's slope |dF/dL| is largest at eps_floor and the highest pressure (k_max; it scales
about linearly with p at fixed eps). A muscle feels k_max only if its pressure can rise while it
is still near eps = 0: with an ideal valve it can (a pressure step on a relaxed muscle). A valve
that raises the pressure at most at rate r_p (kPa/s; p_max / tau for a first-order lag, the
initial fill rate for the gas model) reaches only p = r_p t_m in the time t_m = 1 / omega the
muscle needs to move away, so the muscle feels k = k_max r_p t_m / p_max. With
t_m = sqrt(m / k) this has the solution

    k_eff = min(k_max, (k_max r_p sqrt(m) / p_max)^(2/3))                            (1)

(:func:`valve_limited_stiffness`), an estimate, not a bound: ``SAFETY`` and eq. (1) are checked
together against converged runs over a timestep x valve grid in ``benchmarks/bench_stability.py``
(every configuration the guard accepts is within 5 % of the converged gait speed there).

The mass m is the smallest effective mass the element moves, which the robot supplies (a lid in a
chain of lids between muscles: m_lid / 4, since the chain's fastest mode has omega^2 = 4 k / m).
A robot whose springs couple several joints (the arm: three tendons per segment, each pulling on
a slide and two hinges) takes it from its linearised equations of motion instead: the fastest
mode of M q'' = -K q has omega^2 = the largest eigenvalue of M^-1 K (:func:`fastest_mode_rad_s`,
M the joint-space mass matrix, K = sum k_i J_i^T J_i over the element's springs of Jacobian
J_i), and the element's effective mass is m = k / omega^2 (the mass that spring alone would
need to give that mode).

Units: SI (s, kg, N/m, 1/s); pressures in kPa.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

SAFETY = 0.2
"""Fraction of the explicit stability limit the guard accepts (accuracy margin): omega dt <= 0.4.
Chosen from benchmarks/bench_stability.py: the ideal valve's gait speed is 7 % off its converged
value at dt = 0.42 x its limit (5e-5 s) and within 1 % at 0.21 x (2.5e-5 s); the first-order
valves are within 1 % up to about 0.5 x theirs."""

CONSTRAINT_SAFETY = 0.5
"""Fraction of a soft constraint's time constant the guard accepts as timestep: MuJoCo needs
tc >= 2 dt and otherwise raises tc to 2 dt (its ``refsafe``), silently softening the contact or
stop; the guard refuses instead."""

CALIBRATED_SAFETY = {"muscle curve (rest)": 0.2, "muscle curve (working point)": 1.2,
                     "gas spring": 1.2, "spring": 0.8, "gas (valve flow)": 0.5}
"""The calibrated guard's margins (a robot's ``guard_model="calibrated"``): fractions of each
element's explicit limit 2 / omega (an estimate, hence margins above 1 where the runs stay
accurate beyond it), calibrated on error over the frontier grid of
``benchmarks/bench_frontier_worm.py`` (Worm-v2: dt 1e-4 .. 2e-3 s x 4 valves x 2 gaits x 2 cones
x 2 constraint time constants (1e-3, 2e-3 s) x explicit / implicitfast / discrete muscles, 168
rows, each against its own model at dt 2.5e-5 s; ``benchmarks/results/frontier/worm_v2.txt``):
the margins of a search that accept no row beyond 5 % and the most within 2 %: 120 accepted,
118 of the 127 rows within 2 %, none beyond 5 %. The rest element's 0.2 (it was 0.3) refuses the
5 ms lag's CEM gait at 2.5e-4 s with 2e-3 s constraints (8.1 %) and with it the 50 ms lag at
5e-4 s (-0.8 %, refused within 2 %: the valve-limited estimate, eq. (1), cannot separate the
two). Checked against the v1-mass grid too (10 g lids, the free table: 108 rows, none accepted
beyond 5 %). Pad servo and return spring keep 0.8 (never limiting on either grid). The gas
model's pressure ODE (explicit Euler of a relaxation of rate lambda, limit 2 / lambda): 0.5,
where the step stays monotone (dt lambda <= 1)."""

CALIBRATED_SAFETY_IMPLICIT = {"muscle curve (rest)": 2.5, "muscle curve (working point)": 2.5,
                              "gas spring": 2.5}
"""The calibrated margins of the muscle's elements when its stiffness is integrated implicitly
(a robot's ``implicit_stiffness`` > 0 with the gas model: the plugin's linearly implicit step,
``hpam_muscle.c``): the explicit limit 2 / omega no longer bounds stability, but the step's lag
(alpha dt) and the curve's nonlinearity over a step still bound accuracy. From the same grid
(its implicit rows, alpha 1): the smallest margin of the search (0.1 .. 4) that accepts every
implicit row within 2 %: 2.5 x the trapped gas's limit (2.2e-4 s on Worm-v2) accepts 5e-4 s
(+0.2 .. +0.8 % wave, +0.3 .. -1.6 % CEM over the 4 contact settings) and refuses 1e-3 s (-81 ..
-148 %)."""

CALIBRATED_SAFETY_DISCRETE = {"muscle curve (rest)": 4.5, "muscle curve (working point)": 4.5,
                              "gas spring": 4.5}
"""The same under MuJoCo's discrete integrator (a robot's ``integrator="discrete"``), whose
constraint solve sees the implicit damping (under implicitfast the constraint forces are solved
without it, and a muscle held by a stop or an equality chatters at large dt). From the same
grid's discrete rows: the smallest margin that accepts every one within 2 %: 4.5 x the trapped
gas's limit (2.2e-4 s on Worm-v2) accepts 1e-3 s (+0.64 % wave, +0.14 % CEM; elliptic cone
+0.05 %, -1.55 %), the largest the 2e-3 s constraints allow; with 1e-3 s constraints 5e-4 s
(+0.6 .. +1.5 %, -0.3 .. +1.7 %)."""

MODES = ("raise", "warn", "off")


class StabilityWarning(UserWarning):
    """A timestep beyond the guard's bound, accepted because the guard was told to warn."""


@dataclass(frozen=True)
class Element:
    """One stiff element: ``limit_s`` is its explicit stability limit (2 / omega or 2 / lambda,
    s; for a soft constraint its time constant); ``detail`` says what it is (stiffness, mass,
    rate) for the messages; ``safety`` the fraction of ``limit_s`` the guard accepts for this
    element (None: the assessment's own, ``SAFETY`` by default)."""

    name: str
    limit_s: float
    detail: str = ""
    safety: float | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.limit_s, (int, float)) and self.limit_s > 0.0):
            raise ValueError(f"limit_s of {self.name!r} must be > 0 s, got {self.limit_s!r}")
        if self.safety is not None and not 0.0 < self.safety <= 10.0:
            # > 1 where the run is accurate beyond the estimate (a calibrated margin; an
            # implicitly integrated element's explicit limit is no stability bound)
            raise ValueError(f"safety of {self.name!r} must be in (0, 10], got {self.safety!r}")


@dataclass(frozen=True)
class Assessment:
    """The guard's verdict on a timestep: ``dt_max_s`` = SAFETY x the smallest element limit."""

    timestep_s: float
    elements: tuple[Element, ...]
    safety: float = SAFETY

    def margin(self, e: Element) -> float:
        """The fraction of ``e.limit_s`` accepted: the element's own safety, else the
        assessment's."""
        return self.safety if e.safety is None else e.safety

    def bound_s(self, e: Element) -> float:
        """Largest timestep element ``e`` accepts (s)."""
        return self.margin(e) * e.limit_s

    @property
    def limiting(self) -> Element:
        return min(self.elements, key=self.bound_s)

    @property
    def dt_max_s(self) -> float:
        """Largest timestep the guard accepts (s)."""
        return self.bound_s(self.limiting)

    @property
    def ok(self) -> bool:
        return self.timestep_s <= self.dt_max_s

    @property
    def unstable(self) -> bool:
        """Beyond the stability limit itself (not only the accuracy margin) of some element."""
        return any(self.timestep_s > e.limit_s for e in self.elements)

    @property
    def message(self) -> str:
        e = self.limiting
        kind = "beyond the explicit stability limit" if self.unstable else "beyond the accuracy margin"
        head = (f"timestep_s = {self.timestep_s:.3g} s is {kind} of the stiffest element, "
                f"{e.name} ({e.detail}: stable below {e.limit_s:.3g} s)")
        return (f"{head}; the largest safe timestep is {self.dt_max_s:.3g} s "
                f"({self.margin(e):g} x that limit). Use timestep_s <= {self.dt_max_s:.3g}, a slower "
                "valve, or stability='warn' to run anyway (results may be wrong, e.g. a worm "
                "crawling backward)")

    def table(self) -> str:
        """The elements and their limits, one per line."""
        rows = [f"{e.name:16} limit {e.limit_s:9.3g} s  accepts dt <= {self.bound_s(e):9.3g} s "
                f"({self.margin(e):g} x)  {e.detail}" for e in self.elements]
        return "\n".join(rows)


def spring_limit_s(stiffness_n_per_m: float, mass_kg: float) -> float:
    """2 sqrt(m / k): the symplectic Euler limit of a spring k (N/m) on a mass m (kg)."""
    if not (stiffness_n_per_m >= 0.0 and mass_kg > 0.0):
        raise ValueError(f"need stiffness >= 0 N/m and mass > 0 kg, got {stiffness_n_per_m!r}, "
                         f"{mass_kg!r}")
    return math.inf if stiffness_n_per_m == 0.0 else 2.0 * math.sqrt(mass_kg / stiffness_n_per_m)


def fastest_mode_rad_s(stiffness: NDArray, mass: NDArray) -> float:
    """omega_max (rad/s) of M q'' = -K q: the square root of the largest eigenvalue of M^-1 K
    (K (n, n) symmetric positive semidefinite, in N/m or N m/rad per joint coordinate; M (n, n)
    the joint-space mass matrix, positive definite). 0 for K = 0."""
    K = np.asarray(stiffness, dtype=float)
    M = np.asarray(mass, dtype=float)
    if K.ndim != 2 or K.shape[0] != K.shape[1] or M.shape != K.shape:
        raise ValueError(f"stiffness and mass must be square matrices of one shape, got "
                         f"{K.shape} and {M.shape}")
    if not np.any(K):
        return 0.0
    lam = sla.eigh(0.5 * (K + K.T), 0.5 * (M + M.T), eigvals_only=True)
    return math.sqrt(max(float(lam[-1]), 0.0))


def valve_limited_stiffness(k_max_n_per_m: float, mass_kg: float, rise_kpa_s: float,
                            p_max_kpa: float) -> float:
    """Eq. (1) of the module docstring: the muscle stiffness (N/m) a valve that raises the
    pressure at most at ``rise_kpa_s`` (inf: an ideal valve) lets a relaxed muscle feel."""
    if math.isinf(rise_kpa_s):
        return k_max_n_per_m
    k = (k_max_n_per_m * rise_kpa_s * math.sqrt(mass_kg) / p_max_kpa) ** (2.0 / 3.0)
    return min(k_max_n_per_m, k)


def muscle_element(k_max_n_per_m: float, mass_kg: float, rise_kpa_s: float, p_max_kpa: float,
                   name: str = "muscle curve") -> Element:
    """The muscle curve as an :class:`Element` (stiffness from :func:`valve_limited_stiffness`)."""
    k = valve_limited_stiffness(k_max_n_per_m, mass_kg, rise_kpa_s, p_max_kpa)
    valve = "ideal valve" if math.isinf(rise_kpa_s) else f"pressure rise <= {rise_kpa_s:.3g} kPa/s"
    return Element(name, spring_limit_s(k, mass_kg),
                   f"|dF/dL| felt {k:.3g} N/m of {k_max_n_per_m:.3g} ({valve}) on {mass_kg:.3g} kg")


def constraint_element(name: str, timeconst_s: float, detail: str = "") -> Element:
    """A soft constraint (contact, limit, equality) of time constant ``timeconst_s``: the guard
    accepts dt <= CONSTRAINT_SAFETY x tc = tc / 2, MuJoCo's own floor."""
    return Element(name, timeconst_s, detail or f"solref time constant {timeconst_s:.3g} s",
                   safety=CONSTRAINT_SAFETY)


def rate_element(name: str, rate_per_s: float, detail: str = "") -> Element:
    """A first-order ODE of rate constant lambda (1/s) under explicit Euler: limit 2 / lambda."""
    if not rate_per_s >= 0.0:
        raise ValueError(f"rate_per_s must be >= 0 1/s, got {rate_per_s!r}")
    return Element(name, math.inf if rate_per_s == 0 else 2.0 / rate_per_s,
                   detail or f"rate {rate_per_s:.3g} 1/s")


def assess(timestep_s: float, elements: Sequence[Element], safety: float = SAFETY) -> Assessment:
    """The guard's verdict for ``timestep_s`` over ``elements`` (at least one)."""
    if not elements:
        raise ValueError("elements must not be empty")
    if not 0.0 < safety <= 1.0:
        raise ValueError(f"safety must be in (0, 1], got {safety!r}")
    return Assessment(float(timestep_s), tuple(elements), float(safety))


def enforce(assessment: Assessment, mode: str = "raise") -> Assessment:
    """Raise ValueError (``mode="raise"``), warn (:class:`StabilityWarning`, ``"warn"``) or do
    nothing (``"off"``) when the timestep is beyond the guard's bound; returns the assessment."""
    if mode not in MODES:
        raise ValueError(f"stability must be one of {MODES}, got {mode!r}")
    if mode == "off" or assessment.ok:
        return assessment
    if mode == "raise":
        raise ValueError(assessment.message)
    warnings.warn(assessment.message, StabilityWarning, stacklevel=3)
    return assessment


__all__ = [
    "CALIBRATED_SAFETY",
    "CALIBRATED_SAFETY_DISCRETE",
    "CALIBRATED_SAFETY_IMPLICIT",
    "CONSTRAINT_SAFETY",
    "MODES",
    "SAFETY",
    "Assessment",
    "Element",
    "StabilityWarning",
    "assess",
    "constraint_element",
    "enforce",
    "fastest_mode_rad_s",
    "muscle_element",
    "rate_element",
    "spring_limit_s",
    "valve_limited_stiffness",
]
