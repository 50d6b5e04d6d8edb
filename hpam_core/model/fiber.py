"""Fiber laws: how the shell's fibers answer tension (part of the model, :class:`hpam_core.model.spec.
ModelSpec`; the solver's methods and tolerances are apart from it).

Three laws, each a frozen, hashable record:

- :class:`Inextensible` (the default, the paper's model): the fibers keep their length; at the
  relaxed height the force is unbounded.
- :class:`LinearElastic`: St Venant-Kirchhoff rods of the design's ``fiber_modulus_mpa`` (one
  modulus: it sets the bending stiffness E I too), sigma = E e with the Green strain
  e = (l^2 - L^2) / (2 L^2) (:mod:`hpam_core.solver.extended`).
- :class:`Superelastic`: NiTi above its austenite finish temperature. Below the loading plateau
  it is the linear fiber (modulus: the design's); on the plateau the wire transforms to
  martensite and strains by ``transformation_strain`` at nearly constant stress; beyond it the
  martensite is elastic again (same modulus, a simplification). On unloading the reverse
  transformation runs on the lower plateau, so a pressure cycle up and down has hysteresis.

Superelastic as an energy (what the energy method can state)
    The law is written as strain against stress, e(sigma) = sigma / E + eps_T xi(sigma), where
    xi in [0, 1] is the martensite fraction. For the loading branch xi = g_L(sigma), a ramp from
    0 at the loading plateau sigma_L to 1 at sigma_L + rise (the plateau's slight hardening,
    ``plateau_rise_mpa``), its corners rounded over ``corner_mpa`` (C1, exactly the linear law
    below sigma_L - corner). Increasing in sigma, so the link energy psi(e) (the Legendre
    transform of the complementary energy int e dsigma) is convex, and the equilibrium is a
    stationary point of f - E_s as for the linear fiber: the KKT link rows
    c_k - L e(sigma_k) = 0 with sigma_k = lam_k / (N_f A) keep their symmetric form, the
    compliance L e'(sigma) / (N_f A) now depends on the stress.
    Unloading is path dependent, not an energy of the current state alone: the history enters as
    the fraction each link reached before, ``transformed`` (xi_max per link). With it the law is
    xi(sigma) = max(g_L(sigma), min(xi_max, g_U(sigma))), g_U the same ramp at the unloading
    plateau sigma_U: a link unloads elastically at fixed xi_max until sigma_U, then reverts
    along the lower plateau; loading again, it follows g_L once past xi_max. For a given history
    this is again increasing in sigma, hence again an energy: an up/down pressure sweep solves
    each pressure with the history of the previous ones (:func:`hpam_core.continuation.cycle.pressure_cycle`).
    A flat plateau (rise 0) would make e(sigma) a jump (the wire localises into bands); the
    small rise keeps one strain per stress and is an assumption, measured for its effect in
    benchmarks/bench_fiber_laws.py.

Stresses here are the law's (sigma = lam / (N_f A), conjugate to the Green strain); the results
report the fiber's tension over its area, T / A = sigma l / L, which differs by the stretch
l / L (at most a few %).

Sources
    FIBER_STRENGTH_MPA: superelastic NiTi wire (Ni 55.8 wt%), cold drawn and tempered, typical
    UTS 155 ksi = 1068 MPa (Special Metals Corp., "Shape Memory Alloys", publication SMC-017,
    1999; elongation to failure 17.5 %); Johnson Matthey Medical, "Nitinol Technical
    Properties", gives 895 MPa fully annealed and 1900 MPa work hardened.
    NITI_LOADING_PLATEAU_MPA: the upper (loading) plateau of SMC-017's superelastic wire,
    55 ksi = 379 MPa; other binary NiTi wires are higher (Fort Wayne Metals, straight-annealed:
    ~480-650 MPa), so it is a field.
    NITI_UNLOADING_PLATEAU_MPA: the lower (unloading) plateau, typically 20 ksi = 138 MPa for
    the same class of wire (SMC-017's table; lower plateaus of 100-250 MPa are usual).
    NITI_TRANSFORMATION_STRAIN: the plateau's length, 6 % (recoverable strains of superelastic
    NiTi are 6-8 %; ASTM F2516 measures the plateaus at 3 % and 2.5 % strain, inside it).
    The elastic modulus is the design's ``fiber_modulus_mpa`` (60 GPa, the paper's Table 1,
    between the datasheets' martensite 28-41 GPa and austenite ~83 GPa).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

FIBER_STRENGTH_MPA = 1068.0
NITI_LOADING_PLATEAU_MPA = 379.0
NITI_UNLOADING_PLATEAU_MPA = 138.0
NITI_TRANSFORMATION_STRAIN = 0.06
# assumptions (numerical regularisation of the plateau, see the module head)
PLATEAU_RISE_MPA = 10.0
PLATEAU_CORNER_MPA = 2.5

FIBER_LAWS = ("inextensible", "linear", "superelastic")


def _positive(name: str, v, allow_zero: bool = False) -> float:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)):
        raise ValueError(f"fiber {name} must be a real number, got {v!r}")
    v = float(v)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise ValueError(f"fiber {name} must be finite and {'>=' if allow_zero else '>'} 0, "
                         f"got {v}")
    return v + 0.0


@dataclass(frozen=True)
class Inextensible:
    """Fibers of fixed length (the limit E -> inf). ``strength_mpa``: the stress above which a
    result is flagged (``SolveResult.fiber_overstressed``)."""

    strength_mpa: float = FIBER_STRENGTH_MPA
    name = "inextensible"
    extensible = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "strength_mpa", _positive("strength_mpa", self.strength_mpa))

    def to_dict(self) -> dict:
        return {"law": self.name, "strength_mpa": self.strength_mpa}


@dataclass(frozen=True)
class LinearElastic:
    """Hookean fibers of the design's ``fiber_modulus_mpa`` (the solver's former option
    ``fiber_compliance``)."""

    strength_mpa: float = FIBER_STRENGTH_MPA
    name = "linear"
    extensible = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "strength_mpa", _positive("strength_mpa", self.strength_mpa))

    def to_dict(self) -> dict:
        return {"law": self.name, "strength_mpa": self.strength_mpa}

    def strain(self, sigma, modulus_mpa: float) -> np.ndarray:
        return np.asarray(sigma, dtype=float) / modulus_mpa


def _q(x, w):
    """The rounded ramp: 0 below -w, x above w, (x + w)^2 / 4w between (C1)."""
    return np.where(x <= -w, 0.0, np.where(x >= w, x, (x + w) ** 2 / (4.0 * w)))


def _dq(x, w):
    return np.where(x <= -w, 0.0, np.where(x >= w, 1.0, (x + w) / (2.0 * w)))


def _iq(x, w):
    """int_{-inf}^x q."""
    return np.where(x <= -w, 0.0, np.where(x >= w, 0.5 * x * x + w * w / 6.0,
                                           (x + w) ** 3 / (12.0 * w)))


@dataclass(frozen=True)
class Superelastic:
    """Superelastic NiTi fibers (module docstring): loading and unloading plateaus (MPa), the
    transformation strain, the plateau's rise and corner rounding (MPa, regularisation), the
    strength (MPa) and the history ``transformed`` (martensite fraction reached by each of the
    N - 1 links, () for a virgin wire)."""

    loading_plateau_mpa: float = NITI_LOADING_PLATEAU_MPA
    unloading_plateau_mpa: float = NITI_UNLOADING_PLATEAU_MPA
    transformation_strain: float = NITI_TRANSFORMATION_STRAIN
    plateau_rise_mpa: float = PLATEAU_RISE_MPA
    corner_mpa: float = PLATEAU_CORNER_MPA
    strength_mpa: float = FIBER_STRENGTH_MPA
    transformed: tuple[float, ...] = ()
    name = "superelastic"
    extensible = True

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for n in ("loading_plateau_mpa", "unloading_plateau_mpa", "transformation_strain",
                  "plateau_rise_mpa", "corner_mpa", "strength_mpa"):
            set_(self, n, _positive(n, getattr(self, n)))
        if not self.unloading_plateau_mpa < self.loading_plateau_mpa:
            raise ValueError(f"fiber unloading_plateau_mpa must be < loading_plateau_mpa = "
                             f"{self.loading_plateau_mpa}, got {self.unloading_plateau_mpa}")
        if not 2.0 * self.corner_mpa <= self.plateau_rise_mpa:
            raise ValueError(f"fiber corner_mpa must be <= plateau_rise_mpa / 2 = "
                             f"{self.plateau_rise_mpa / 2}, got {self.corner_mpa}")
        if not self.corner_mpa < self.unloading_plateau_mpa:
            raise ValueError(f"fiber corner_mpa must be < unloading_plateau_mpa, "
                             f"got {self.corner_mpa}")
        try:
            xi = tuple(float(x) + 0.0 for x in self.transformed)
        except (TypeError, ValueError):
            raise ValueError(f"fiber transformed must be a sequence of fractions in [0, 1], "
                             f"got {self.transformed!r}") from None
        if not all(0.0 <= x <= 1.0 for x in xi):
            raise ValueError("fiber transformed must hold fractions in [0, 1]")
        set_(self, "transformed", xi)

    def to_dict(self) -> dict:
        d = {"law": self.name}
        for n in ("loading_plateau_mpa", "unloading_plateau_mpa", "transformation_strain",
                  "plateau_rise_mpa", "corner_mpa", "strength_mpa"):
            d[n] = getattr(self, n)
        if any(self.transformed):
            d["transformed"] = list(self.transformed)
        return d

    # ---- the ramps g_L, g_U and their inverses ------------------------------------------
    def _g(self, s, s0):
        w, D = self.corner_mpa, self.plateau_rise_mpa
        return (_q(s - s0, w) - _q(s - s0 - D, w)) / D

    def _dg(self, s, s0):
        w, D = self.corner_mpa, self.plateau_rise_mpa
        return (_dq(s - s0, w) - _dq(s - s0 - D, w)) / D

    def _ig(self, s, s0):
        """int_0^s g(., s0)."""
        w, D = self.corner_mpa, self.plateau_rise_mpa
        return (_iq(s - s0, w) - _iq(-s0, w) - _iq(s - s0 - D, w) + _iq(-s0 - D, w)) / D

    def _ginv(self, xi, s0):
        """The smallest stress with g(s, s0) = xi (bisection; g rises on [s0 - w, s0 + D + w])."""
        lo = np.full(np.shape(xi), s0 - self.corner_mpa)
        hi = np.full(np.shape(xi), s0 + self.plateau_rise_mpa + self.corner_mpa)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            up = self._g(mid, s0) >= xi
            hi = np.where(up, mid, hi)
            lo = np.where(up, lo, mid)
        return hi

    def _history(self, n: int) -> np.ndarray:
        if not self.transformed:
            return np.zeros(n)
        if len(self.transformed) != n:
            raise ValueError(f"fiber transformed has {len(self.transformed)} entries, the chain "
                             f"has {n} links (n_joints - 1)")
        return np.array(self.transformed)

    def _pieces(self, sigma):
        s = np.asarray(sigma, dtype=float)
        xm = self._history(s.shape[-1] if s.ndim else 1)
        sL, sU = self.loading_plateau_mpa, self.unloading_plateau_mpa
        if not np.any(xm):
            return s, xm, None, None
        sa = np.where(xm > 0, self._ginv(xm, sU), sU - self.corner_mpa)
        sb = np.where(xm > 0, self._ginv(xm, sL), sL - self.corner_mpa)
        return s, xm, sa, sb

    def fraction(self, sigma) -> np.ndarray:
        """Martensite fraction xi(sigma) of each link (the history applied)."""
        s, xm, sa, _ = self._pieces(sigma)
        gl = self._g(s, self.loading_plateau_mpa)
        if sa is None:
            return gl
        return np.maximum(gl, np.minimum(xm, self._g(s, self.unloading_plateau_mpa)))

    def strain(self, sigma, modulus_mpa: float) -> np.ndarray:
        """Green strain e(sigma) (sigma in MPa, per link)."""
        s = np.asarray(sigma, dtype=float)
        return s / modulus_mpa + self.transformation_strain * self.fraction(s)

    def dstrain(self, sigma, modulus_mpa: float) -> np.ndarray:
        """de / dsigma (1/MPa), >= 1 / E."""
        s, _, sa, sb = self._pieces(sigma)
        dl = self._dg(s, self.loading_plateau_mpa)
        if sa is not None:
            du = self._dg(s, self.unloading_plateau_mpa)
            dl = np.where(s < sa, du, np.where(s <= sb, 0.0, dl))
        return 1.0 / modulus_mpa + self.transformation_strain * dl

    def complementary(self, sigma, modulus_mpa: float) -> np.ndarray:
        """int_0^sigma e (MPa): the complementary energy density; psi(e) = sigma e - this."""
        s, xm, sa, sb = self._pieces(sigma)
        sL = self.loading_plateau_mpa
        if sa is None:
            ixi = self._ig(s, sL)
        else:
            sU = self.unloading_plateau_mpa
            ixi = (self._ig(np.minimum(s, sa), sU)
                   + xm * np.clip(s - sa, 0.0, np.maximum(sb - sa, 0.0))
                   + np.where(s > sb, self._ig(s, sL) - self._ig(sb, sL), 0.0))
        return s * s / (2.0 * modulus_mpa) + self.transformation_strain * ixi

    def after(self, sigma) -> Superelastic:
        """This law with its history advanced by a state of link stresses ``sigma`` (MPa)."""
        xi = self.fraction(sigma)
        xm = self._history(np.size(xi))
        return replace(self, transformed=tuple(float(x) for x in np.maximum(xm, xi)))

    def virgin(self) -> Superelastic:
        return replace(self, transformed=())


FiberLaw = Inextensible | LinearElastic | Superelastic


def fiber_law_from_dict(d: dict) -> FiberLaw:
    """The law of :meth:`to_dict` (ValueError names an unknown law)."""
    d = dict(d)
    law = d.pop("law", None)
    cls = {"inextensible": Inextensible, "linear": LinearElastic,
           "superelastic": Superelastic}.get(law)
    if cls is None:
        raise ValueError(f"fiber law must be one of {list(FIBER_LAWS)}, got {law!r}")
    if "transformed" in d:
        d["transformed"] = tuple(d["transformed"])
    return cls(**d)


__all__ = ["FIBER_LAWS", "FIBER_STRENGTH_MPA", "NITI_LOADING_PLATEAU_MPA",
           "NITI_TRANSFORMATION_STRAIN", "NITI_UNLOADING_PLATEAU_MPA", "FiberLaw",
           "Inextensible", "LinearElastic", "Superelastic", "fiber_law_from_dict"]
