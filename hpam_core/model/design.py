"""Muscle designs: the geometry and materials of one h-PAM (frozen, validated, hashable).

Units: lengths in mm, moduli and stresses in MPa (N/mm^2), angles in degrees at the API surface.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

STRETCH_MEASURES = ("meridian", "paper")

# The rubber is modelled as a thin shell: its energy is W times its volume t x (area of the fiber
# surface), all of it at the fiber's stretches. That stops making sense once the wall is as thick
# as the muscle is wide, or many times thicker than its relaxed waist r cos(alpha/2) (alpha -> 180
# deg pinches the waist to the axis; a 10 mm wall around a 0.09 mm waist stiffens the hoop
# stretch r / r_0 without bound and the equilibria stop converging). Refused: t_mm > r_mm or
# t_mm > 10 r_mm cos(alpha/2). In the square alpha in [0, 180), t / r in [0, 1] that is about 3 %
# (alpha above 2 acos(t / 10 r): above 168.5 deg at t = r, above 178.9 deg at t = r / 10);
# benchmarks/bench_robustness.py counts the refused designs of its grid.
T_OVER_R_MAX = 1.0
T_OVER_WAIST_MAX = 10.0


def _check_finite(name: str, value: float) -> float:
    # float("25") and float(True) work, but a string or a flag given as a length is a mistake
    # (as fiber_bending="False" was): refused, not converted
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value + 0.0  # -0.0 -> 0.0: one value, one hash


MAX_N_JOINTS = 1000
"""Most joints per fiber chain: a solve of 1000 joints takes ~20 s (2 loaded cores; the
banded Newton step is O(N) but the iterations grow with N); the paper's muscles have 30."""


def _check_int(name: str, value, lo: int, hi: int | None = None) -> int:
    """An integer >= lo (and <= hi when given; an integral float such as 30.0 is accepted), else
    ValueError naming it (None, strings, booleans, inf and NaN included)."""
    ok = (not isinstance(value, (bool, np.bool_))
          and isinstance(value, (int, float, np.integer, np.floating))
          and math.isfinite(value) and int(value) == value)
    if not ok or int(value) < lo or (hi is not None and int(value) > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name} must be an integer {rng}, got {value!r}")
    return int(value)


def _check_positive(name: str, value: float) -> float:
    value = _check_finite(name, value)
    if value <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value}")
    return value


@dataclass(frozen=True)
class OgdenMaterial:
    """Incompressible Ogden rubber, W = sum_n mu_n/alpha_n (l1^a_n + l2^a_n + l3^a_n - 3) (eq. 8).

    mu_mpa: term moduli in MPa; alpha: exponents (dimensionless). The small-strain shear modulus is
    mu0 = 1/2 sum mu_n alpha_n, which must be positive.
    """

    mu_mpa: tuple[float, ...] = (-0.1658, 0.4020, -0.2390)
    alpha: tuple[float, ...] = (3.275, 3.309, 3.275)

    def __post_init__(self) -> None:
        mu = tuple(_check_finite(f"ogden.mu_mpa[{i}]", m) for i, m in enumerate(self.mu_mpa))
        al = tuple(_check_finite(f"ogden.alpha[{i}]", a) for i, a in enumerate(self.alpha))
        if len(mu) != len(al) or not mu:
            raise ValueError(
                f"ogden.mu_mpa and ogden.alpha must have the same non-zero length, "
                f"got {len(mu)} and {len(al)}"
            )
        if any(a == 0.0 for a in al):
            raise ValueError("ogden.alpha entries must be non-zero")
        object.__setattr__(self, "mu_mpa", mu)
        object.__setattr__(self, "alpha", al)
        if self.mu0_mpa <= 0.0:
            raise ValueError(
                f"ogden: small-strain shear modulus 1/2 sum mu_n alpha_n must be > 0, "
                f"got {self.mu0_mpa}"
            )

    @property
    def mu0_mpa(self) -> float:
        """Small-strain shear modulus in MPa."""
        return 0.5 * sum(m * a for m, a in zip(self.mu_mpa, self.alpha))

    def strain_energy_density(self, l1, l2, l3) -> np.ndarray:
        """W(l1, l2, l3) in MPa (= N mm / mm^3) for arrays of principal stretches."""
        l1, l2, l3 = (np.asarray(v, dtype=float) for v in (l1, l2, l3))
        w = np.zeros(np.broadcast(l1, l2, l3).shape)
        for m, a in zip(self.mu_mpa, self.alpha):
            w = w + m / a * (l1**a + l2**a + l3**a - 3.0)
        return w


@dataclass(frozen=True)
class MuscleDesign:
    """One h-PAM: a hyperboloidal rubber tube in a shell of braided straight fibers.

    Fields (mm, MPa, degrees):
      r_mm              radius of both end lids, > 0
      h_max_mm          relaxed height, > 0
      alpha_deg         fiber offset angle between the two ends, in [0, 180)
      t_mm              rubber wall thickness, >= 0 (0: no rubber energy); a thin shell, so at
                        most r_mm and 10 r_mm cos(alpha/2) (T_OVER_R_MAX, T_OVER_WAIST_MAX)
      n_joints          joints per fiber chain N (N - 1 links), in [3, MAX_N_JOINTS = 1000]
      n_fibers          number of fibers in the shell, >= 0
      fiber_diameter_mm fiber wire diameter, >= 0
      fiber_modulus_mpa fiber Young's modulus, >= 0 (default 60 GPa: the paper's Table 1 for its
                        NiTi wire; NiTi datasheets give 28-41 GPa martensite, ~83 GPa
                        austenite, see hpam_core.model.fiber)
      fiber_bending     include the fiber bending energy of eq. (14)
      stretch           meridional stretch of the rubber: "meridian" (arc-length ratio, default)
                        or "paper" (eq. 12, ratio of z differences)
      ogden             rubber material
    """

    r_mm: float = 25.0
    h_max_mm: float = 50.0
    alpha_deg: float = 60.0
    t_mm: float = 1.0
    n_joints: int = 30
    n_fibers: int = 60
    fiber_diameter_mm: float = 0.075
    fiber_modulus_mpa: float = 60e3
    fiber_bending: bool = True
    stretch: str = "meridian"
    ogden: OgdenMaterial = field(default_factory=OgdenMaterial)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "r_mm", _check_positive("r_mm", self.r_mm))
        set_(self, "h_max_mm", _check_positive("h_max_mm", self.h_max_mm))
        a = _check_finite("alpha_deg", self.alpha_deg)
        if not 0.0 <= a < 180.0:
            raise ValueError(f"alpha_deg must be in [0, 180) deg, got {a}")
        set_(self, "alpha_deg", a)
        t = _check_finite("t_mm", self.t_mm)
        if t < 0.0:
            raise ValueError(f"t_mm must be >= 0, got {t}")
        t_max = min(T_OVER_R_MAX * self.r_mm, T_OVER_WAIST_MAX * self.waist_mm)
        if t > t_max:
            raise ValueError(
                f"t_mm must be in [0, min({T_OVER_R_MAX:g} r_mm, {T_OVER_WAIST_MAX:g} r_mm "
                f"cos(alpha/2))] = [0, {t_max:.6g}] mm (the rubber is a thin shell on the fiber "
                f"surface), got {t}"
            )
        set_(self, "t_mm", t)
        set_(self, "n_joints", _check_int("n_joints", self.n_joints, 3, MAX_N_JOINTS))
        set_(self, "n_fibers", _check_int("n_fibers", self.n_fibers, 0))
        for name in ("fiber_diameter_mm", "fiber_modulus_mpa"):
            v = _check_finite(name, getattr(self, name))
            if v < 0.0:
                raise ValueError(f"{name} must be >= 0, got {v}")
            set_(self, name, v)
        ring = 2.0 * math.pi * self.r_mm  # the fibers lie side by side at least at the lid ring
        if self.n_fibers * self.fiber_diameter_mm > ring:
            raise ValueError(
                f"n_fibers * fiber_diameter_mm = {self.n_fibers} x {self.fiber_diameter_mm:g} mm "
                f"must be <= 2 pi r_mm = {ring:.6g} mm (the fibers must fit side by side around "
                "the lid)")
        if not isinstance(self.fiber_bending, (bool, np.bool_)):  # bool("False") is True
            raise ValueError(f"fiber_bending must be True or False, got {self.fiber_bending!r}")
        set_(self, "fiber_bending", bool(self.fiber_bending))
        if self.stretch not in STRETCH_MEASURES:
            raise ValueError(f"stretch must be one of {STRETCH_MEASURES}, got {self.stretch!r}")
        if not isinstance(self.ogden, OgdenMaterial):
            raise ValueError(f"ogden must be an OgdenMaterial, got {type(self.ogden).__name__}")

    # ---- derived geometry -------------------------------------------------------------------
    @property
    def alpha_rad(self) -> float:
        return math.radians(self.alpha_deg)

    @property
    def chord_mm(self) -> float:
        """Horizontal chord between the fiber's two end points, 2 r sin(alpha/2)."""
        return 2.0 * self.r_mm * math.sin(0.5 * self.alpha_rad)

    @property
    def fiber_length_mm(self) -> float:
        """Length of one straight relaxed fiber (eq. 5 times N - 1)."""
        return math.hypot(self.h_max_mm, self.chord_mm)

    @property
    def link_mm(self) -> float:
        """Link length L of eq. (5)."""
        return self.fiber_length_mm / (self.n_joints - 1)

    @property
    def waist_mm(self) -> float:
        """Relaxed waist radius r cos(alpha/2)."""
        return self.r_mm * math.cos(0.5 * self.alpha_rad)

    @property
    def elevation_rad(self) -> float:
        """Elevation of the straight relaxed fiber (eq. 2 written with atan2): the clamped end angle."""
        return math.atan2(self.h_max_mm, self.chord_mm)

    @property
    def bending_stiffness_nmm2(self) -> float:
        """Fiber flexural rigidity E I in N mm^2 (I = pi d^4 / 64), 0 when bending is off."""
        if not self.fiber_bending:
            return 0.0
        return self.fiber_modulus_mpa * math.pi * self.fiber_diameter_mm**4 / 64.0

    @property
    def has_rubber(self) -> bool:
        return self.t_mm > 0.0

    @property
    def has_bending(self) -> bool:
        return self.bending_stiffness_nmm2 > 0.0 and self.n_fibers > 0

    def relaxed_joints(self) -> np.ndarray:
        """Joint positions (N, 3) in mm of the straight relaxed fiber from (r,0,0) to
        (r cos a, r sin a, h_max)."""
        s = np.linspace(0.0, 1.0, self.n_joints)[:, None]
        a = self.alpha_rad
        p0 = np.array([self.r_mm, 0.0, 0.0])
        p1 = np.array([self.r_mm * math.cos(a), self.r_mm * math.sin(a), self.h_max_mm])
        return (1.0 - s) * p0 + s * p1

    # ---- identity ---------------------------------------------------------------------------
    def to_dict(self) -> dict:
        d = asdict(self)
        d["ogden"] = {"mu_mpa": list(self.ogden.mu_mpa), "alpha": list(self.ogden.alpha)}
        return d

    @classmethod
    def from_dict(cls, d: dict) -> MuscleDesign:
        d = dict(d)
        unknown = set(d) - {f for f in cls.__dataclass_fields__}
        if unknown:
            raise ValueError(f"unknown MuscleDesign fields: {sorted(unknown)}")
        og = d.pop("ogden", None)
        if og is not None:
            d["ogden"] = OgdenMaterial(tuple(og["mu_mpa"]), tuple(og["alpha"]))
        return cls(**d)

    def design_hash(self) -> str:
        """Stable content hash (hex, 16 chars) of every field, for caches and table metadata."""
        blob = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def with_(self, **changes) -> MuscleDesign:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)


def paper_design(h_over_r: float, alpha_deg: float, r_mm: float = 10.0, **kw) -> MuscleDesign:
    """The r = 10 mm, t = 0 designs of the paper's Figs. 10-12 (h_max = h_over_r * r)."""
    h_over_r = _check_positive("h_over_r", h_over_r)
    kw.setdefault("t_mm", 0.0)
    return MuscleDesign(r_mm=r_mm, h_max_mm=h_over_r * r_mm, alpha_deg=alpha_deg, **kw)


PRESETS: dict[str, MuscleDesign] = {
    "table1-a60": MuscleDesign(alpha_deg=60.0),
    "table1-a90": MuscleDesign(alpha_deg=90.0),
    "table1-a120": MuscleDesign(alpha_deg=120.0),
}


def preset(name: str) -> MuscleDesign:
    """A named design: the paper's Table 1 muscles (r = 25, h_max = 50, t = 1 mm, N = 30)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown preset {name!r}; valid: {sorted(PRESETS)}") from None
