"""Fiber shapes over (contraction, pressure), for drawing only.

Physics needs forces, not shapes, so shapes live apart from the force tables and are built only
when something is drawn (a recording, a figure). A :class:`ShapeTable` holds the fiber joints of
a few sweeps on a grid of u = sqrt(eps / eps_max(p)) and p, and interpolates them bilinearly.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..continuation.sweep import sweep_pressures
from ..model.design import MuscleDesign


@dataclass(frozen=True, eq=False)
class ShapeTable:
    """Joints (n_p + 1, n_u + 1, N, 3) in mm at pressures ``p_nodes_kpa`` (first node 0: the
    relaxed fiber) and u nodes 0..1 (u = 0: relaxed); ``eps_max_nodes`` (n_p + 1,)."""

    design: MuscleDesign
    p_nodes_kpa: np.ndarray
    eps_max_nodes: np.ndarray
    joints: np.ndarray

    @classmethod
    def build(cls, design: MuscleDesign, p_kpa_max: float = 50.0, n_p: int = 4,
              n_u: int = 8) -> ShapeTable:
        """Sweeps at n_p pressures up to p_kpa_max (kPa) on n_u contraction fractions."""
        if n_p < 1 or n_u < 2:
            raise ValueError(f"n_p must be >= 1 and n_u >= 2, got {n_p}, {n_u}")
        p = p_kpa_max * (np.arange(1, n_p + 1) / n_p) ** 2
        u = np.arange(1, n_u + 1) / n_u
        res = sweep_pressures(design, p, u**2, keep_joints=True)
        relaxed = design.relaxed_joints()
        J = np.empty((n_p + 1, n_u + 1, design.n_joints, 3))
        J[0] = relaxed
        J[1:, 0] = relaxed
        for k, r in enumerate(res, start=1):
            J[k, 1:] = r.joints
        em = np.array([res[0].eps_max] + [r.eps_max for r in res])  # p = 0: as the lowest node
        return cls(design, np.concatenate([[0.0], p]), em, J)

    @classmethod
    def from_force_table(cls, table) -> ShapeTable:
        """The fiber shapes a :class:`hpam_core.table.ForceTable` stored (built with
        ``keep_joints=True``), on its own (u, p) nodes."""
        if getattr(table, "joints", None) is None:
            raise ValueError("the force table stores no fiber shapes: build it with "
                             "keep_joints=True")
        u = np.asarray(table.u_nodes)
        if not np.allclose(u, np.arange(1, u.size + 1) / u.size):
            raise ValueError("the force table's contraction nodes must be i / n_eps")
        J = np.asarray(table.joints)
        relaxed = np.broadcast_to(table.design.relaxed_joints(), (J.shape[0], 1) + J.shape[2:])
        return cls(table.design, np.asarray(table.p_nodes_kpa), np.asarray(table.eps_max_nodes),
                   np.concatenate([relaxed, J], axis=1))

    def joints_at(self, eps: np.ndarray, p_kpa: np.ndarray) -> np.ndarray:
        """Interpolated joints (n, N, 3) in mm for contractions eps (n,) and pressures p (n,);
        eps is clipped to [0, eps_max(p)] and p to the grid (drawing, not physics)."""
        eps = np.atleast_1d(np.asarray(eps, dtype=float))
        p = np.clip(np.atleast_1d(np.asarray(p_kpa, dtype=float)), 0.0, self.p_nodes_kpa[-1])
        if eps.shape != p.shape or not np.all(np.isfinite(eps)) or not np.all(np.isfinite(p)):
            raise ValueError(f"eps and p_kpa must be finite arrays of one shape, got "
                             f"{eps.shape} and {p.shape}")
        pn = self.p_nodes_kpa
        j = np.clip(np.searchsorted(pn, p, side="right") - 1, 0, pn.size - 2)
        t = (p - pn[j]) / (pn[j + 1] - pn[j])
        em = (1 - t) * self.eps_max_nodes[j] + t * self.eps_max_nodes[j + 1]
        n_u = self.joints.shape[1] - 1
        s = np.sqrt(np.clip(eps / em, 0.0, 1.0)) * n_u
        i = np.minimum(s.astype(int), n_u - 1)
        s = (s - i)[:, None, None]
        t = t[:, None, None]
        J = self.joints
        return ((1 - t) * ((1 - s) * J[j, i] + s * J[j, i + 1])
                + t * ((1 - s) * J[j + 1, i] + s * J[j + 1, i + 1]))


@functools.lru_cache(maxsize=8)
def shape_table(design: MuscleDesign, p_kpa_max: float = 50.0) -> ShapeTable:
    """A ShapeTable built once per design and pressure range in this process."""
    return ShapeTable.build(design, p_kpa_max)
