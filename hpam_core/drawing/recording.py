"""Rerun recordings of one muscle's deformation (the paper's Fig. 8 as an animation), in the
robot recordings' conventions (metres, a blueprint) on the sweep's own timelines: a
quasi-static sweep has no time, so its frames are placed by contraction and by height.

A recording is written to a temporary file beside the target and renamed when complete, so an
interrupted run never leaves a half-written ``.rrd``. Rerun is imported here only, and only
when a recording is asked for.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numpy as np

from ..continuation.sweep import SweepResult
from ..infra.atomic import atomic_target, check_file_target
from .geometry import fiber_strips, surface_mesh, surface_normals

MM_TO_M = 1e-3  # the recordings' 3D unit is the metre, as the robot recordings' (MuJoCo's)
TIMELINE = "sim_time"  # the time of every robot recording (s)
# a sweep's timelines: Rerun's are integers (sequences) or times, so the contraction is counted in
# parts per million and the height in micrometres (exact to 1e-6 and 1 um, monotonic over a sweep)
SWEEP_TIMELINE = "eps_ppm"
HEIGHT_TIMELINE = "height_um"

@contextlib.contextmanager
def atomic_recording(path: str | os.PathLike, application_id: str = "hpam"):
    """Yield a RecordingStream that saves to a temporary file, renamed to ``path`` on success."""
    import rerun as rr

    check_file_target(path, suffix=".rrd", what="recording path")
    with atomic_target(path) as tmp:
        rec = rr.RecordingStream(application_id)
        try:
            rec.save(str(tmp))
            yield rec
            rec.flush()
        finally:
            with contextlib.suppress(Exception):
                rec.disconnect()


def log_muscle(rec, entity: str, joints: np.ndarray, n_fibers: int, *, n_around: int = 48,
               scale: float = 1.0) -> None:
    """Log one muscle's surface (Mesh3D) and braid (LineStrips3D) under ``entity``.

    ``scale`` converts mm to the recording's unit (1e-3 for metres)."""
    import rerun as rr

    verts, tris = surface_mesh(joints, n_around)
    rec.log(
        f"{entity}/surface",
        rr.Mesh3D(vertex_positions=verts * scale, vertex_normals=surface_normals(joints, n_around),
                  triangle_indices=tris, albedo_factor=[0.85, 0.55, 0.35, 0.55]),
    )
    if n_fibers >= 2:
        strips = fiber_strips(joints, n_fibers - n_fibers % 2) * scale
        rec.log(f"{entity}/fibers", rr.LineStrips3D(strips, radii=0.15 * scale,
                                                    colors=[60, 60, 70]))


def record_sweep(s: SweepResult, path: str | os.PathLike) -> Path:
    """Write a recording of a sweep kept with ``keep_joints=True``. Returns the path.

    Frame i (the relaxed muscle first, then decreasing height) is placed on the timelines
    ``eps_ppm`` (its contraction, parts per million) and ``height_um`` (its height h, um), the
    first one selected: a quasi-static sweep has no time of its own (on main it was put on a
    made-up 30 frames/s ``sim_time``). Logged: the muscle's surface and braid under
    ``muscle`` (metres, z up), and as plots ``plots/eps``, ``plots/force_n`` (N),
    ``plots/r_max_m`` (m) and ``plots/volume_m3`` (m^3), with a blueprint showing the 3D view
    beside them. Written atomically (complete or absent)."""
    import rerun as rr
    import rerun.blueprint as rrb

    if s.joints is None:
        raise ValueError("record_sweep needs a sweep run with keep_joints=True")
    d = s.design
    frames = [(0.0, 0.0, d.r_mm, float("nan"), d.relaxed_joints())]
    frames += list(zip(s.eps, s.force_n, s.r_max_mm, s.volume_mm3, s.joints))
    h_max = d.h_max_mm
    plots = {"eps": "contraction", "force_n": "force (N)", "r_max_m": "largest radius (m)",
             "volume_m3": "volume (m^3)"}
    with atomic_recording(path) as rec:
        rec.send_blueprint(rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="muscle", name="muscle"),
                rrb.Vertical(*[rrb.TimeSeriesView(origin=f"plots/{k}", name=name)
                               for k, name in plots.items()]),
                column_shares=[3, 2]),
            rrb.TimePanel(timeline=SWEEP_TIMELINE, state="expanded"),
            rrb.BlueprintPanel(state="expanded"),
            rrb.SelectionPanel(state="expanded"),
            collapse_panels=False))
        rec.log("muscle", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for k, name in plots.items():
            rec.log(f"plots/{k}", rr.SeriesLines(names=name), static=True)
        for i, (e, F, rm, V, P) in enumerate(frames):
            rec.set_time(SWEEP_TIMELINE, sequence=round(1e6 * float(e)))
            rec.set_time(HEIGHT_TIMELINE, sequence=round(1e3 * h_max * (1.0 - float(e))))
            log_muscle(rec, "muscle", P, d.n_fibers, scale=MM_TO_M)
            rec.log("plots/eps", rr.Scalars(float(e)))
            if i:
                rec.log("plots/force_n", rr.Scalars(float(F)))
                rec.log("plots/volume_m3", rr.Scalars(float(V) * MM_TO_M**3))
            rec.log("plots/r_max_m", rr.Scalars(float(rm) * MM_TO_M))
    return Path(path)
