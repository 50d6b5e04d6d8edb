"""A muscle type tabulated on (p, eps) from any equilibrium model: :class:`TabulatedMuscle`.

Nodes: pressures p_j (kPa, p_0 > 0) and, at each, contractions eps = s_i eps_max(p_j) on uniform
s_i in [0, 1] (the free contraction at the last node, so F = 0 there). Between nodes the values
are bilinear in (p, s) with eps_max(p) linear in p; below p_0 they scale linearly to F = 0,
r_max = r at p = 0 (the volume and eps_max keep p_0's); eps >= eps_max(p) gives F = 0, dF = 0 and the
eps_max shape; eps < 0 is taken at 0. dF/deps = (dF/ds) / eps_max at fixed p.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ._checks import eps_p, positive


@dataclass(frozen=True)
class TabulatedMuscle:
    """Geometry ``r_mm``, ``h_max_mm`` (mm); ``p_nodes_kpa`` (n_p,) increasing > 0 (the last is
    ``p_kpa_max``); ``eps_max_nodes`` (n_p,); ``force_nodes`` (N), ``r_max_nodes`` (mm), ``volume_nodes``
    (mm^3), each (n_p, n_s)
    on s = linspace(0, 1, n_s); ``metadata``: how it was made (model, inputs)."""

    r_mm: float
    h_max_mm: float
    p_nodes_kpa: NDArray
    eps_max_nodes: NDArray
    force_nodes: NDArray
    r_max_nodes: NDArray
    volume_nodes: NDArray
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("r_mm", "h_max_mm"):
            set_(self, name, positive(name, getattr(self, name)))
        p = np.asarray(self.p_nodes_kpa, float)
        em = np.asarray(self.eps_max_nodes, float)
        if p.ndim != 1 or p.size < 1 or not np.all(p > 0) or not np.all(np.diff(p) > 0):
            raise ValueError("p_nodes_kpa must be increasing and > 0")
        if em.shape != p.shape or not np.all((em > 0) & (em < 1)):
            raise ValueError("eps_max_nodes must have p_nodes_kpa's shape, values in (0, 1)")
        arrs = {}
        for name in ("force_nodes", "r_max_nodes", "volume_nodes"):
            a = np.asarray(getattr(self, name), float)
            if a.ndim != 2 or a.shape[0] != p.size or a.shape[1] < 2 or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be finite, shape (n_p, n_s >= 2)")
            arrs[name] = a
        shapes = {a.shape for a in arrs.values()}
        if len(shapes) != 1:
            raise ValueError("force_nodes, r_max_nodes and volume_nodes must have the same shape")
        for name, a in arrs.items():
            a.setflags(write=False)
            set_(self, name, a)
        p.setflags(write=False)
        em.setflags(write=False)
        set_(self, "p_nodes_kpa", p)
        set_(self, "eps_max_nodes", em)

    @property
    def p_kpa_max(self) -> float:
        return float(self.p_nodes_kpa[-1])

    def _interp(self, eps, p_kpa, table):
        e, p = eps_p(eps, p_kpa, self.p_kpa_max)
        P = self.p_nodes_kpa
        em = np.interp(p, P, self.eps_max_nodes)
        n_s = table.shape[1]
        s = np.clip(np.maximum(e, 0.0) / em, 0.0, 1.0)
        x = s * (n_s - 1)
        i = np.minimum(np.floor(x).astype(int), n_s - 2)
        fx = x - i
        if P.size == 1:
            j = np.zeros(p.shape, int)
            fy = np.zeros(p.shape)
            jj = j
        else:
            j = np.clip(np.searchsorted(P, p) - 1, 0, P.size - 2)
            fy = np.clip((p - P[j]) / (P[j + 1] - P[j]), 0.0, 1.0)
            jj = j + 1
        t00, t01 = table[j, i], table[j, i + 1]
        t10, t11 = table[jj, i], table[jj, i + 1]
        v = (1 - fy) * ((1 - fx) * t00 + fx * t01) + fy * ((1 - fx) * t10 + fx * t11)
        dv_ds = ((1 - fy) * (t01 - t00) + fy * (t11 - t10)) * (n_s - 1)
        below = p < P[0]
        return e, p, em, v, dv_ds, below

    def lookup(self, eps, p_kpa) -> tuple[NDArray, NDArray, NDArray]:
        """(F in N, dF/deps in N, r_max in mm), broadcast shape (module docstring)."""
        e, p, em, F, dF_ds, below = self._interp(eps, p_kpa, self.force_nodes)
        _, _, _, R, _, _ = self._interp(eps, p_kpa, self.r_max_nodes)
        w = np.where(below, p / self.p_nodes_kpa[0], 1.0)
        top = e >= em
        F = np.where(top, 0.0, np.maximum(F, 0.0) * w)
        dF = np.where(top | (e < 0), 0.0, dF_ds / em * w)
        R = self.r_mm + (R - self.r_mm) * w
        return F, dF, R

    def volume_mm3(self, eps, p_kpa) -> NDArray:
        """Inner volume (mm^3), broadcast shape; p below p_0 keeps p_0's shape."""
        return self._interp(eps, p_kpa, self.volume_nodes)[3]

    def eps_max(self, p_kpa) -> NDArray:
        p = np.asarray(p_kpa, float)
        eps_p(0.0, p, self.p_kpa_max)
        return np.interp(p, self.p_nodes_kpa, self.eps_max_nodes)


__all__ = ["TabulatedMuscle"]
