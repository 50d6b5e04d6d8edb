"""The force table container: a frozen record of the tabulated nodes, its precomputed cells, the
batched lookups (force, stiffness, bulge, volume, eps_max), and the record's conveniences
build / save / load (also as the functions :func:`build_table`, :func:`load_table`). Those sit on
:mod:`.build` (solving the grid) and :mod:`.storage` (the file format), which work on plain
arrays and never import this module; the cache is :mod:`.cache`, the conventions are in
:mod:`hpam_core.table`."""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.design import MuscleDesign
from .build import solve_grid
from .interpolation import (
    _POW,
    _SK,
    _SP,
    DEFAULT_N_EPS,
    DEFAULT_N_P,
    DEFAULT_P_KPA_MAX,
    DEFAULT_P_SCALE_KPA,
    bicubic_coefficients,
    cubic_coefficients,
)
from .storage import content_hash, design_summary, read_table, save_table


def _as_float_array(name: str, x) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number or array of them, got {x!r}") from None
    return a



@dataclass(frozen=True, eq=False)
class ForceTable:
    """Tabulated equilibria of one design over contraction and pressure (see the module docstring).

    Fields (all arrays read-only):
      design       the MuscleDesign tabulated
      p_kpa_max    the largest pressure (kPa); the table covers [0, p_kpa_max]
      p_scale_kpa  the pressure-axis scale: nodes are uniform in log(1 + p / p_scale_kpa)
      p_nodes_kpa  (n_p + 1,) pressure nodes, p_nodes_kpa[0] = 0
      u_nodes      (n_eps,) contraction nodes u = sqrt(eps / eps_max(p)), i / n_eps
      eps_max_nodes (n_p + 1,) eps_max at the pressure nodes
      g_nodes      (n_p + 1, n_eps) F sqrt(eps) / p in N/kPa at the nodes
      r_max_nodes  (n_p + 1, n_eps) r_max in mm
      volume_nodes (n_p + 1, n_eps) V in mm^3
      joints       (n_p + 1, n_eps, N, 3) fiber joints in mm, or None (build(keep_joints=True))
      meta         JSON-able build metadata (solver settings, versions, build time, content hash)
      wall_force_nodes (n_p + 1, n_eps) the pipe wall's normal force on the muscle in N, or None
                   (a table built in a pipe: a spec's pipe_radius_mm, see :attr:`pipe_radius_mm`)
      fiber_stress_nodes (n_p + 1, n_eps) the largest fiber stress T / A in MPa, or None (tables
                   written before it was recorded); p = 0: 0
    """

    design: MuscleDesign
    p_kpa_max: float
    p_scale_kpa: float
    p_nodes_kpa: np.ndarray
    u_nodes: np.ndarray
    eps_max_nodes: np.ndarray
    g_nodes: np.ndarray
    r_max_nodes: np.ndarray
    volume_nodes: np.ndarray
    joints: np.ndarray | None = field(default=None, repr=False)
    meta: dict = field(default_factory=dict, repr=False)
    wall_force_nodes: np.ndarray | None = field(default=None, repr=False)
    fiber_stress_nodes: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        n_p1, n_u = self.g_nodes.shape
        if n_p1 < 3 or n_u < 4:
            raise ValueError(f"table grid too small: {self.g_nodes.shape}")
        for name in ("r_max_nodes", "volume_nodes", "wall_force_nodes", "fiber_stress_nodes"):
            if getattr(self, name) is None:
                continue
            if np.shape(getattr(self, name)) != (n_p1, n_u):
                raise ValueError(f"{name} must have shape {(n_p1, n_u)}")
        if self.p_nodes_kpa.shape != (n_p1,) or self.eps_max_nodes.shape != (n_p1,):
            raise ValueError("p_nodes_kpa and eps_max_nodes must have shape (n_p + 1,)")
        if self.u_nodes.shape != (n_u,):
            raise ValueError("u_nodes must have shape (n_eps,)")
        for name in ("p_nodes_kpa", "u_nodes", "eps_max_nodes", "g_nodes", "r_max_nodes",
                     "volume_nodes", "joints", "wall_force_nodes", "fiber_stress_nodes"):
            a = getattr(self, name)
            if a is None:
                continue
            a = np.array(a, dtype=float)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"table {name} holds non-finite values")
            a.setflags(write=False)
            set_(self, name, a)
        # precomputed per-cell coefficients of the hot path
        set_(self, "_n_u", n_u)
        set_(self, "_n_q", n_p1 - 1)  # number of pressure cells
        set_(self, "_inv_p0", 1.0 / self.p_scale_kpa)
        set_(self, "_inv_dq", (n_p1 - 1) / math.log1p(self.p_kpa_max / self.p_scale_kpa))
        set_(self, "_nu2", float(n_u**2))
        em_c = cubic_coefficients(self.eps_max_nodes)
        em_c = np.concatenate([em_c, [[em_c[-1].sum(), 0.0, 0.0, 0.0]]])  # row for p = p_kpa_max
        set_(self, "_emn_c", em_c[:, None, :] / n_u**2)  # (nq + 1, 1, 4), eps_max / n_eps^2

        def flat(c, zero_edge=False):
            """(nq, nu - 1, 4, 4) cells -> ((nq + 1) * (nu + 1), 4, 4) flat cells: cell i of row j
            at j * (nu + 1) + i, i = 1..nu - 1; i = 0 is never used, i = nu (u = 1, i.e.
            eps >= eps_max) and row j = nq (p = p_kpa_max exactly) hold the edge values as
            constants in s (resp. t), so that the lookup needs no clamping of cell indices.
            ``zero_edge``: the edge u = 1 is exactly 0 (G: F = 0 at and beyond eps_max)."""
            nq, ncell = c.shape[:2]
            out = np.zeros((nq + 1, ncell + 2, 4, 4))
            out[:nq, 1:-1] = c
            if not zero_edge:
                out[:nq, -1, 0, :] = c[:, -1].sum(axis=1)  # value at s = 1, as a function of t
            out[nq, :, :, 0] = out[nq - 1].sum(axis=-1)  # value at t = 1, as a function of s
            return out.reshape(-1, 4, 4)

        cg = flat(bicubic_coefficients(self.g_nodes), zero_edge=True)
        cr = flat(bicubic_coefficients(self.r_max_nodes, monotone=True))
        set_(self, "_gr_c", np.ascontiguousarray(np.stack([cg, cr], axis=1)))  # (cells, 2, 4, 4)
        set_(self, "_v_c", np.ascontiguousarray(flat(bicubic_coefficients(self.volume_nodes))))
        if self.wall_force_nodes is not None:
            set_(self, "_w_c", np.ascontiguousarray(
                flat(bicubic_coefficients(self.wall_force_nodes, monotone=True))))
        if self.fiber_stress_nodes is not None:
            set_(self, "_s_c", np.ascontiguousarray(
                flat(bicubic_coefficients(self.fiber_stress_nodes, monotone=True))))

    # ---- resolution ----------------------------------------------------------------------------
    @property
    def n_p(self) -> int:
        """Number of solved pressures (the p = 0 node not counted)."""
        return self.p_nodes_kpa.size - 1

    @property
    def n_eps(self) -> int:
        return self.u_nodes.size

    @property
    def resolution(self) -> dict:
        return {"p_kpa_max": self.p_kpa_max, "n_p": self.n_p, "n_eps": self.n_eps,
                "p_scale_kpa": self.p_scale_kpa}

    # ---- lookup ------------------------------------------------------------------------------
    def _locate(self, eps, p_kpa):
        """Validate, broadcast and locate: the shared first half of every lookup (1-D arrays)."""
        e = eps if type(eps) is np.ndarray and eps.dtype == np.float64 else _as_float_array(
            "eps", eps)
        p = p_kpa if type(p_kpa) is np.ndarray and p_kpa.dtype == np.float64 else (
            _as_float_array("p_kpa", p_kpa))
        if not (e.size and p.size):
            name, arr = ("eps", e) if not e.size else ("p_kpa", p)
            raise ValueError(f"{name} is empty (shape {arr.shape}): a lookup needs at least one "
                             f"point")
        if e.shape != p.shape:
            try:
                e, p = np.broadcast_arrays(e, p)
            except ValueError:
                raise ValueError(
                    f"eps shape {e.shape} and p_kpa shape {p.shape} do not broadcast"
                ) from None
        shape = e.shape
        if e.ndim != 1:
            e = e.ravel()
            p = p.ravel()
        es = np.add.reduce(e)
        if not -np.inf < es < np.inf:
            raise ValueError("eps must be finite (got NaN or inf)")
        if not (np.minimum.reduce(p) >= 0.0 and np.maximum.reduce(p) <= self.p_kpa_max):
            bad = p[~((p >= 0.0) & (p <= self.p_kpa_max))][0]
            raise ValueError(
                f"p_kpa must be in [0, p_kpa_max = {self.p_kpa_max:g}] kPa, got {bad}"
            )
        qn = np.log1p(p * self._inv_p0)
        qn *= self._inv_dq
        j = qn.astype(np.intp)  # j = n_q only at p_kpa_max (or just below): a padding row
        t = qn - j
        T = np.empty((t.size, 4))
        T[:, 0] = 1.0
        T[:, 1] = t
        np.multiply(t, t, out=T[:, 2])
        np.multiply(T[:, 2], t, out=T[:, 3])
        emn = (self._emn_c[j] @ T[:, :, None]).reshape(t.shape)  # eps_max / n_eps^2
        ems = np.maximum(emn, 1e-16)
        u2 = e / ems  # (n_eps u)^2 = n_eps^2 eps / eps_max, clamped to [1, n_eps^2]
        np.maximum(u2, 1.0, out=u2)
        np.minimum(u2, self._nu2, out=u2)
        un = np.sqrt(u2)  # n_eps u
        i = un.astype(np.intp)  # cell [u_i, u_i+1] (i = n_eps: u = 1, a padding cell)
        s = un - i
        j *= self._n_u + 1
        j += i
        return shape, p, j, s, T, emn, ems, u2, un

    def lookup(self, eps, p_kpa) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Force, stiffness and bulge at contraction ``eps`` and pressure ``p_kpa`` (kPa).

        ``eps`` and ``p_kpa``: arrays (or scalars) of any shapes that broadcast together.
        Returns ``(force_n, dforce_deps, r_max_mm)``, each of the broadcast shape: F in N (>= 0),
        dF/deps in N per unit contraction at fixed pressure (<= 0 where F > 0), r_max in mm.
        Clamping rules (eps >= eps_max, eps below the smallest tabulated contraction, eps <= 0,
        p = 0) are in the module docstring. Raises ValueError for NaN/inf eps, p_kpa outside
        [0, p_kpa_max] or shapes that do not broadcast.
        """
        shape, p, k, s, T, _em, ems, u2, un = self._locate(eps, p_kpa)
        S = s[:, None, None] ** _SP
        S *= _SK
        # (B, 2, 4, 4) @ (B, 1, 4, 1) contracts t; then @ (B, 4, 2) gives value and d/ds in s
        v = (self._gr_c[k] @ T[:, None, :, None])[..., 0] @ S
        g = v[:, 0, 0]
        ec = u2 * ems  # the clamped contraction
        inv = np.sqrt(ec)
        np.divide(p, inv, out=inv)  # p / sqrt(eps): F = p H / sqrt(eps)
        F = g * inv
        dF = v[:, 0, 1] * un
        dF -= g
        dF *= inv
        dF *= 0.5 / ec
        # eps >= eps_max lands in the padding cell u = 1, where H and dH/du are exactly 0;
        # p = 0 multiplies by 0: no masks needed
        np.maximum(F, 0.0, out=F)
        if shape != F.shape:
            return F.reshape(shape), dF.reshape(shape), v[:, 1, 0].reshape(shape)
        return F, dF, v[:, 1, 0]

    @property
    def r_mm(self) -> float:
        """End (lid) radius of the design, mm (the :class:`hpam_core.muscles.MuscleModel` geometry)."""
        return self.design.r_mm

    @property
    def h_max_mm(self) -> float:
        """Relaxed height of the design, mm."""
        return self.design.h_max_mm

    def force_n(self, eps, p_kpa) -> np.ndarray:
        """F in N only (see :meth:`lookup`)."""
        return self.lookup(eps, p_kpa)[0]

    def volume_mm3(self, eps, p_kpa) -> np.ndarray:
        """Inner volume V in mm^3 at (eps, p_kpa), broadcast shape; same clamping as lookup."""
        shape, _e, k, s, T, _em, _ems, _u2, _un = self._locate(eps, p_kpa)
        S = s[:, None] ** _POW
        return np.einsum("kab,ka,kb->k", self._v_c[k], S, T).reshape(shape)

    def wall_force_n(self, eps, p_kpa) -> np.ndarray:
        """The pipe wall's normal force on the muscle (N) at (eps, p_kpa), broadcast shape; same
        clamping as lookup; interpolated by monotone cubics (as r_max), >= 0. ValueError for a table built without a pipe."""
        if self.wall_force_nodes is None:
            raise ValueError("this table was built without a pipe (no wall force): build it "
                             "for ModelSpec(design, pipe_radius_mm=R)")
        shape, _e, k, s, T, _em, _ems, _u2, _un = self._locate(eps, p_kpa)
        S = s[:, None] ** _POW
        # monotone cubics (the contact starts with a kink in eps), and never a pull
        w = np.einsum("kab,ka,kb->k", self._w_c[k], S, T).reshape(shape)
        return np.maximum(w, 0.0)

    def fiber_stress_mpa(self, eps, p_kpa) -> np.ndarray:
        """The largest fiber stress T / A (MPa) at (eps, p_kpa), broadcast shape; same clamping
        as lookup; monotone cubics. Inextensible fibers: it grows without bound towards eps = 0
        (the table holds it from its first node, u = 1 / n_eps). ValueError for a table written
        before fiber stresses were recorded (rebuild it)."""
        if self.fiber_stress_nodes is None:
            raise ValueError("this table holds no fiber stresses (written before they were "
                             "recorded): rebuild it")
        shape, _e, k, s, T, _em, _ems, _u2, _un = self._locate(eps, p_kpa)
        S = s[:, None] ** _POW
        return np.einsum("kab,ka,kb->k", self._s_c[k], S, T).reshape(shape)

    @property
    def model(self):
        """The :class:`hpam_core.model.spec.ModelSpec` the table was built for (metadata ``model``;
        the solver options of tables written before specs existed)."""
        from ..model.fiber import LinearElastic, fiber_law_from_dict
        from ..model.spec import ModelSpec

        m = self.meta.get("model")
        if m is not None:
            return ModelSpec(self.design, fiber_law_from_dict(m["fiber"]), m["pipe_radius_mm"])
        o = self.meta.get("solver", {}).get("options", {})
        fiber = LinearElastic() if o.get("fiber_compliance") else None
        return ModelSpec(self.design, **({"fiber": fiber} if fiber else {}),
                         pipe_radius_mm=o.get("pipe_radius_mm"))

    @property
    def pipe_radius_mm(self) -> float | None:
        """The radius (mm) of the pipe the table was built in (metadata), or None."""
        return self.model.pipe_radius_mm

    @property
    def fiber_compliance(self) -> bool:
        """Whether the table was built with linear elastic fibers (metadata)."""
        return self.model.fiber.name == "linear"

    @property
    def fiber_law(self) -> str:
        """The fiber law's name (``inextensible``, ``linear``, ``superelastic``)."""
        return self.model.fiber.name

    def eps_max(self, p_kpa) -> np.ndarray:
        """Maximum contraction eps_max(p) (dimensionless) for p_kpa in [0, p_kpa_max], same shape."""
        p = _as_float_array("p_kpa", p_kpa)
        shape, _e, _k, _s, _T, emn, _ems, _u2, _un = self._locate(
            np.zeros(p.shape) if p.size else 0.0, p)
        return emn.reshape(shape) * self._nu2

    def eps_floor(self, p_kpa) -> np.ndarray:
        """The smallest tabulated contraction eps_max(p) / n_eps^2: lookups below it are clamped."""
        return self.eps_max(p_kpa) / self.n_eps**2

    # ---- build -------------------------------------------------------------------------------
    @classmethod
    def build(
        cls,
        design: MuscleDesign,
        *,
        p_kpa_max: float = DEFAULT_P_KPA_MAX,
        n_p: int = DEFAULT_N_P,
        n_eps: int = DEFAULT_N_EPS,
        p_scale_kpa: float = DEFAULT_P_SCALE_KPA,
        executor: Executor | None = None,
        progress: Callable[[int, int], None] | None = None,
        keep_joints: bool = False,
        chunks: int | None = None,
        options: dict | None = None,
    ) -> ForceTable:
        """Solve ``design`` on the table grid and build the table (the solves:
        :func:`.build.solve_grid`, which documents the arguments)."""
        table = cls(**solve_grid(design, p_kpa_max=p_kpa_max, n_p=n_p, n_eps=n_eps,
                                 p_scale_kpa=p_scale_kpa, executor=executor, progress=progress,
                                 keep_joints=keep_joints, chunks=chunks, options=options))
        table.meta["content_hash"] = content_hash(table.meta, table._arrays())
        return table

    # ---- persistence (:mod:`.storage`) ---------------------------------------------------------
    def _arrays(self) -> dict[str, np.ndarray]:
        a = {
            "p_nodes_kpa": self.p_nodes_kpa,
            "u_nodes": self.u_nodes,
            "eps_max_nodes": self.eps_max_nodes,
            "g_nodes": self.g_nodes,
            "r_max_nodes": self.r_max_nodes,
            "volume_nodes": self.volume_nodes,
        }
        if self.joints is not None:
            a["joints"] = self.joints
        if self.wall_force_nodes is not None:
            a["wall_force_nodes"] = self.wall_force_nodes
        if self.fiber_stress_nodes is not None:
            a["fiber_stress_nodes"] = self.fiber_stress_nodes
        return a

    @property
    def content_hash(self) -> str:
        return content_hash(self.meta, self._arrays())

    def save(self, path) -> Path:
        """Write the table to ``path`` (.npz; no pickled objects) atomically
        (:func:`.storage.save_table`). Returns the path."""
        return save_table(self, path)

    @classmethod
    def load(cls, path, design: MuscleDesign | None = None) -> ForceTable:
        """Read a table written by :meth:`save` (:func:`.storage.load_table`). Never unpickles.

        Raises ValueError if the file is not a table, was written by another format version, its
        content hash does not match (corrupt or edited), or ``design`` is given and differs from
        the design the table was built for.
        """
        return load_table(path, design, cls)

    def info(self) -> str:
        """A short human-readable summary."""
        d = self.design
        m = self.meta
        pm = self.p_kpa_max
        lines = [
            f"design {d.design_hash()}: {design_summary(d)}",
            (f"grid: {self.n_p} pressures in (0, {pm:g}] kPa (uniform in log(1 + p/"
             f"{self.p_scale_kpa:g} kPa), first {self.p_nodes_kpa[1]:.3g} kPa) x {self.n_eps} "
             f"contractions (u = sqrt(eps/eps_max) = i/{self.n_eps})"),
            (f"eps_max: {self.eps_max(self.p_nodes_kpa[1]):.4f} at {self.p_nodes_kpa[1]:.3g} kPa,"
             f" {self.eps_max(pm):.4f} at {pm:g} kPa"),
            (f"F at 0.5 eps_max, {pm:g} kPa: {self.force_n(0.5 * self.eps_max(pm), pm):.4g} N; "
             f"r_max at eps_max: {self.r_max_nodes[-1, -1]:.4g} mm"),
            f"joints stored: {'yes' if self.joints is not None else 'no'}",
            (f"format {m.get('format_version')}, hpam {m.get('package_version')}, built "
             f"{m.get('created', '?')} in {_seconds(m.get('build_seconds'))} s, "
             f"content hash {m.get('content_hash', self.content_hash)}"),
        ]
        return "\n".join(lines)


def _seconds(v) -> str:
    return f"{v:.2f}" if isinstance(v, (int, float)) and not isinstance(v, bool) else "?"


def build_table(design: MuscleDesign, **kwargs) -> ForceTable:
    """The table of ``design``: :meth:`ForceTable.build` (``kwargs``: resolution, executor,
    progress, keep_joints, chunks, options; see :func:`.build.solve_grid`)."""
    return ForceTable.build(design, **kwargs)


def load_table(path, design: MuscleDesign | None = None, cls: type = ForceTable) -> ForceTable:
    """Read a table written by :func:`.storage.save_table` (as ``cls``). Never unpickles.

    Raises ValueError if the file is not a table (:func:`.storage.read_table` says how), or its
    arrays do not make a table; ``design`` given and different from the table's is a ValueError.
    """
    path = Path(path)
    tdesign, p_kpa_max, p_scale_kpa, meta, arrays = read_table(path, design)
    try:
        return cls(design=tdesign, p_kpa_max=p_kpa_max, p_scale_kpa=p_scale_kpa, meta=meta,
                   **arrays)
    except (TypeError, ValueError, IndexError, KeyError, AttributeError) as exc:
        raise ValueError(f"{path}: table arrays do not match a force table ({exc})") from None

