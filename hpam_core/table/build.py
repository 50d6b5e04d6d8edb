"""Building a force table: the solver run over the table grid (pressures in parallel groups), the
p = 0 row, and the build metadata, as the fields of a table (plain arrays and a dict).
:meth:`.container.ForceTable.build` makes the table of them; this module never imports it."""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Executor, as_completed

import numpy as np

from .. import __version__
from ..continuation.sweep import sweep_pressures
from ..infra.pool import default_workers, process_pool, terminate
from ..model.design import MuscleDesign
from ..model.energy import volume
from ..model.spec import as_spec
from ..solver import DEFAULT_OPTIONS, ConvergenceError
from .interpolation import (
    DEFAULT_N_EPS,
    DEFAULT_N_P,
    DEFAULT_P_KPA_MAX,
    DEFAULT_P_SCALE_KPA,
    check_resolution,
    contraction_fractions,
    pressure_nodes,
)
from .storage import FORMAT_VERSION


def solve_grid(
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
) -> dict:
    """Solve ``design`` on the table grid: the fields of its :class:`.container.ForceTable`
    (keyword arguments: design, resolution, node arrays, ``meta`` without its content hash).

    ``n_p`` pressures (kPa, uniform in log(1 + p / p_scale_kpa) up to ``p_kpa_max``) times
    ``n_eps`` contractions (fractions (i / n_eps)^2 of eps_max(p)). Pressures are split into
    ``chunks`` groups (default: 2 per worker), each one call of
    :func:`hpam_core.continuation.sweep.sweep_pressures` submitted to ``executor`` (any
    ``concurrent.futures.Executor``; default a local process pool over the CPUs whose workers
    ignore Ctrl-C and die with this process, :mod:`hpam_core.infra.pool`).
    ``progress(done, total)`` is called as pressures complete. ``keep_joints`` stores the fiber
    shapes (drawing needs them). Raises ConvergenceError naming the pressure that failed.
    ``design``: a design or a :class:`hpam_core.model.spec.ModelSpec` (fiber law, pipe); ``options``
    here are the former model options (``fiber_compliance``, ``pipe_radius_mm``), mapped onto
    the spec.
    """
    spec, rest = as_spec(design, options, warn=False)
    if rest:
        raise ValueError(f"unknown table options {sorted(rest)}; valid: fiber_compliance, "
                         "pipe_radius_mm (the solver's tolerances are fixed for tables; the "
                         "model is a ModelSpec)")
    design = spec.design
    p_kpa_max, n_p, n_eps, p_scale_kpa = check_resolution(p_kpa_max, n_p, n_eps, p_scale_kpa)
    t0 = time.perf_counter()
    p_nodes = pressure_nodes(p_kpa_max, n_p, p_scale_kpa)
    fr = contraction_fractions(n_eps)
    solved = p_nodes[1:]
    own = executor is None
    if own:  # workers that ignore Ctrl-C and die with this process (hpam_core.infra.pool)
        workers = default_workers(n_p)
        executor = process_pool(workers)
    else:
        workers = getattr(executor, "_max_workers", 2)
    if chunks is None:
        chunks = 2 * workers
    chunks = max(1, min(int(chunks), n_p))
    # interleaved groups balance the cost (low pressures are the slow ones)
    groups = [np.arange(c, n_p, chunks) for c in range(chunks)]
    results: list = [None] * n_p
    done = 0
    try:
        futs = {
            executor.submit(_sweep_group, spec, solved[g], fr, keep_joints): g
            for g in groups
        }
        for fut in as_completed(futs):
            g = futs[fut]
            for k, res in zip(g, fut.result()):
                results[k] = res
            done += len(g)
            if progress is not None:
                progress(done, n_p)
    except BaseException:
        if own:
            terminate(executor)  # Ctrl-C or a failed pressure: stop the workers now
        raise
    if own:
        executor.shutdown(wait=True)
    n_nodes = n_p + 1
    em = np.empty(n_nodes)
    G = np.empty((n_nodes, n_eps))
    R = np.empty((n_nodes, n_eps))
    V = np.empty((n_nodes, n_eps))
    J = np.empty((n_nodes, n_eps, design.n_joints, 3)) if keep_joints else None
    confined = spec.pipe_radius_mm is not None
    Wf = np.zeros((n_nodes, n_eps)) if confined else None  # p = 0: no wall force
    S = np.zeros((n_nodes, n_eps))  # fiber stress, MPa (p = 0: none)
    for k, (eps_max, eps, F, rmax, vol, joints, wall, stress) in enumerate(results, start=1):
        if Wf is not None:
            Wf[k] = wall
        S[k] = stress
        em[k] = eps_max
        G[k] = F * np.sqrt(eps) / p_nodes[k]
        G[k, -1] = 0.0  # F = 0 at eps_max by definition
        R[k] = rmax
        V[k] = vol
        if J is not None:
            J[k] = joints
    # the p -> 0 limit: H = F sqrt(eps) / p extrapolated (cubic through the first 4 nodes)
    G[0] = 4 * G[1] - 6 * G[2] + 4 * G[3] - G[4] if n_p >= 4 else 3 * G[1] - 3 * G[2] + G[3]
    G[0, -1] = 0.0
    if design.has_rubber or design.has_bending:
        relaxed = design.relaxed_joints()
        em[0] = 0.0
        R[0] = max(design.r_mm, float(np.max(np.hypot(relaxed[:, 0], relaxed[:, 1]))))
        V[0] = float(volume(relaxed))
        if J is not None:
            J[0] = relaxed
    else:  # shape independent of p: F = p * g(eps)
        em[0], R[0], V[0] = em[1], R[1], V[1]
        if J is not None:
            J[0] = J[1]
    meta = {
        "format_version": FORMAT_VERSION,
        "package_version": __version__,
        "design": design.to_dict(),
        "design_hash": design.design_hash(),
        "resolution": {"p_kpa_max": p_kpa_max, "n_p": n_p, "n_eps": n_eps,
                       "p_scale_kpa": p_scale_kpa},
        "solver": {"method": "newton", "options": {**DEFAULT_OPTIONS, "eig": False,
                                                    }},
        **({"model": spec.model_dict()} if not spec.plain else {}),
        "build_seconds": time.perf_counter() - t0,
        "workers": workers,
        "chunks": chunks,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    return {"design": design, "p_kpa_max": p_kpa_max, "p_scale_kpa": p_scale_kpa,
            "p_nodes_kpa": p_nodes, "u_nodes": np.sqrt(fr), "eps_max_nodes": em, "g_nodes": G,
            "r_max_nodes": R, "volume_nodes": V, "joints": J, "meta": meta,
            "wall_force_nodes": Wf, "fiber_stress_nodes": S}


def _sweep_group(design, p_kpa, fractions, keep_joints, options=None):
    """One unit of work of a build (runs in a worker): plain arrays back, so results pickle small.
    A failing group is retried one pressure at a time so the error names the pressure."""
    try:
        res = sweep_pressures(design, p_kpa, fractions, keep_joints=keep_joints, options=options)
    except ConvergenceError:
        res = []
        for pk in p_kpa:
            try:
                res += sweep_pressures(design, np.array([pk]), fractions,
                                       keep_joints=keep_joints, options=options)
            except ConvergenceError as exc:
                raise ConvergenceError(f"table build failed at p = {pk:g} kPa: {exc}") from None
    return [(r.eps_max, r.eps, r.force_n, r.r_max_mm, r.volume_mm3, r.joints, r.wall_force_n,
             r.fiber_stress_mpa if r.fiber_stress_mpa is not None else np.zeros(r.eps.size))
            for r in res]
