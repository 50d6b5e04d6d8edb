"""A MuJoCo model's drawn geometry as Rerun entities named from the model.

Every body with a drawn geom is the entity ``world/bodies/<body name>``; each of its geoms is a
child ``world/bodies/<body name>/<geom name>`` holding the shape at its pose in the body frame
(logged once, static). A body welded to the world carries its pose as a static ``Transform3D``.
A moving body is the named coordinate frame ``body/<body name>``: the body and its geoms are
placed in it (``CoordinateFrame``, static), and its pose is logged per frame as a row of the one
entity ``world/frames`` (``Transform3D`` with ``child_frame`` = that frame, ``parent_frame`` =
``tf#/world``), the way ROS tf messages are stored. One entity for every moving pose is what
keeps a recording cheap: Rerun's cost is mostly per entity chunk (about 0.15 ms of CPU each,
``benchmarks/bench_recording.py``), and a robot has dozens of bodies. Unnamed bodies and geoms
are ``body<i>`` / ``geom<i>``. Drawn: visible (alpha > 0) boxes, cylinders, spheres and capsules;
planes, meshes, height fields and ellipsoids (the worm's waist stand-ins, which the muscle meshes
replace) are not.

Units: metres (as MuJoCo). Quaternions: MuJoCo's wxyz -> Rerun's xyzw.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

_GEOM = mujoco.mjtGeom
DRAWN = (_GEOM.mjGEOM_BOX, _GEOM.mjGEOM_CYLINDER, _GEOM.mjGEOM_SPHERE, _GEOM.mjGEOM_CAPSULE)


def xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo quaternions (..., 4) wxyz -> Rerun's xyzw (float32)."""
    return np.asarray(quat_wxyz)[..., [1, 2, 3, 0]].astype(np.float32)


FRAMES_ENTITY = "world/frames"  # carries the pose of every moving frame, one row per frame
WORLD_FRAME = "tf#/world"  # the implicit frame of the entity ``world`` (the 3D view's origin)


def _entity_part(name: str) -> str:
    import rerun as rr

    return rr.escape_entity_path_part(name)


def body_name(model: mujoco.MjModel, b: int) -> str:
    return model.body(b).name or f"body{b}"


def geom_name(model: mujoco.MjModel, g: int) -> str:
    return model.geom(g).name or f"geom{g}"


@dataclass(frozen=True)
class Scene:
    """What :func:`log_scene` logged: the moving bodies' ids (B,), entity paths (B,) and
    named coordinate frames (B,), whose poses are to be logged per frame."""

    moving_ids: np.ndarray
    moving_paths: tuple[str, ...]
    moving_frames: tuple[str, ...]


def _geom_archetype(model: mujoco.MjModel, g: int):
    """The Rerun archetype of geom ``g`` at its pose in its body's frame."""
    import rerun as rr

    typ = int(model.geom_type[g])
    size = model.geom_size[g]
    pos = model.geom_pos[g].astype(np.float32)
    quat = xyzw(model.geom_quat[g])
    col = (np.clip(model.geom_rgba[g], 0, 1) * 255).astype(np.uint8)
    if typ == _GEOM.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], centers=[pos], quaternions=[quat], colors=[col])
    if typ == _GEOM.mjGEOM_CYLINDER:  # both centred on the origin along z
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], centers=[pos],
                              quaternions=[quat], colors=[col])
    if typ == _GEOM.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], centers=[pos], colors=[col])
    # capsule: MuJoCo's is centred on its pose, Rerun's runs from the origin to (0, 0, length)
    zaxis = np.empty(9)
    mujoco.mju_quat2Mat(zaxis, model.geom_quat[g])
    start = pos - zaxis.reshape(3, 3)[:, 2].astype(np.float32) * size[1]
    return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[start],
                         quaternions=[quat], colors=[col])


def log_scene(rec, model: mujoco.MjModel, data: mujoco.MjData, root: str = "world/bodies"
              ) -> Scene:
    """Log every drawn geom under its body (static) and the pose of the bodies welded to the
    world (static); ``data`` must hold the current kinematics (``mj_kinematics``). Returns the
    moving bodies, whose frames' poses are to be logged per frame on :data:`FRAMES_ENTITY`."""
    import rerun as rr

    drawn: dict[int, list[int]] = {}
    for g in range(model.ngeom):
        if model.geom_rgba[g, 3] > 0 and int(model.geom_type[g]) in DRAWN:
            drawn.setdefault(int(model.geom_bodyid[g]), []).append(g)
    moving, paths, frames = [], [], []
    for b, geoms in sorted(drawn.items()):
        name = body_name(model, b)
        path = f"{root}/{_entity_part(name)}"
        fixed = model.body_weldid[b] == 0  # welded to the world: its pose never changes
        frame = [] if fixed else [rr.CoordinateFrame(f"body/{name}")]
        for g in geoms:
            rec.log(f"{path}/{_entity_part(geom_name(model, g))}", _geom_archetype(model, g),
                    *frame, static=True)
        if fixed:
            rec.log(path, rr.Transform3D(translation=data.xpos[b], quaternion=xyzw(data.xquat[b])),
                    static=True)
        else:
            rec.log(path, *frame, static=True)
            moving.append(b)
            paths.append(path)
            frames.append(f"body/{name}")
    return Scene(np.asarray(moving, dtype=int), tuple(paths), tuple(frames))
