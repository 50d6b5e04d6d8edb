"""Opt-in Rerun recordings of any simulation loop driven by a :class:`MuscleBank`.

What a recording holds (entity paths):

- ``world/static``: the geoms welded to the world (the pipe), logged once, static;
- ``world/bodies``: every other body's geoms as boxes/cylinders/spheres/capsules, per frame;
- ``world/frames/<body>``: each moving body's transform (position, orientation) with its axes;
- ``world/muscles/surface``: all muscles' rubber surfaces as one mesh, interpolated from a
  :class:`hpam_core.shapes.ShapeTable` at each muscle's contraction and pressure, placed between
  the two sites of its tendon; ``world/muscles/fibers``: their braids (both directions) as line
  strips;
- ``muscles/<k>/eps``, ``/pressure_kpa``, ``/command_kpa``, ``/force_n``: scalars on the
  ``sim_time`` timeline (s);

Frames are buffered as arrays and written at the end with ``send_columns`` (what never changes,
triangle indices, sizes and colours, is logged once as static), so a frame costs a few array
operations in the simulation loop.
- ``actions/<i>``, ``reward`` when given; ``world/target`` when given.

A blueprint puts the 3D view beside the plots. Nothing of this exists unless a recorder is made:
the simulation itself never computes a shape. The file is written atomically (a temporary file
renamed when the recorder closes).

Units: the 3D scene in metres (as MuJoCo), shapes from the tables in mm (converted by
:mod:`hpam_robot.units`), time in s.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

from hpam_core.geometry import fiber_strips, surface_mesh, surface_vertices
from hpam_core.recording import atomic_recording
from hpam_core.shapes import shape_table

from .. import units

_GEOM = mujoco.mjtGeom


_DRAWN = (_GEOM.mjGEOM_BOX, _GEOM.mjGEOM_CYLINDER, _GEOM.mjGEOM_SPHERE, _GEOM.mjGEOM_CAPSULE)


def _mat2quat_xyzw(mats: np.ndarray) -> np.ndarray:
    """Rotation matrices (G, 9) -> unit quaternions (G, 4) in Rerun's xyzw order (Shepperd)."""
    M = mats.reshape(-1, 3, 3)
    tr = np.trace(M, axis1=1, axis2=2)
    w = np.sqrt(np.maximum(0.0, 1.0 + tr)) / 2
    x = np.sqrt(np.maximum(0.0, 1.0 + M[:, 0, 0] - M[:, 1, 1] - M[:, 2, 2])) / 2
    y = np.sqrt(np.maximum(0.0, 1.0 - M[:, 0, 0] + M[:, 1, 1] - M[:, 2, 2])) / 2
    z = np.sqrt(np.maximum(0.0, 1.0 - M[:, 0, 0] - M[:, 1, 1] + M[:, 2, 2])) / 2
    x = np.copysign(x, M[:, 2, 1] - M[:, 1, 2])
    y = np.copysign(y, M[:, 0, 2] - M[:, 2, 0])
    z = np.copysign(z, M[:, 1, 0] - M[:, 0, 1])
    return np.stack([x, y, z, w], -1).astype(np.float32)


class SimRecorder:
    """Record a MuJoCo simulation with a muscle bank to a Rerun ``.rrd`` file.

    Parameters
    ----------
    path : str or Path
        Target ``.rrd`` file (written when :meth:`close` is called).
    model, data : mujoco.MjModel, mujoco.MjData
    bank : MuscleBank
        The muscles (their tendons must run between two sites).
    design : MuscleDesign
        The muscles' design (for their shapes).
    fps : float
        Frames per simulated second (3D scene and scalars), > 0.
    fibers : bool
        Also draw each muscle's braid (line strips).
    fibers_drawn : int
        Fibers drawn per muscle, half in each braid direction (even, >= 2; the design's
        n_fibers at most). The braid is regular, so a dozen show its shape; all 60 of the
        Table 1 muscle triple the file and the time to write it.
    n_around : int
        Vertices around each muscle surface ring.
    shapes : ShapeTable, optional
        Where the muscle shapes come from (anything with ``joints_at(eps, p_kpa)``).
    """

    def __init__(self, path, model, data, bank, design, *, fps: float = 30.0, fibers: bool = True,
                 fibers_drawn: int = 12, n_around: int = 16, p_kpa_max: float | None = None,
                 shapes=None, application_id: str = "hpam") -> None:
        if not (math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be > 0 frames per simulated second, got {fps!r}")
        self.model, self.data, self.bank, self.design = model, data, bank, design
        self.fps = float(fps)
        self.fibers = fibers
        self.n_around = int(n_around)
        pmax = float(p_kpa_max if p_kpa_max is not None else bank.curves.p_kpa_max)
        # fiber shapes over (eps, p): given (e.g. ShapeTable.from_force_table of a table built
        # with keep_joints=True), or built once per design in this process
        self.shapes = shapes if shapes is not None else shape_table(design, pmax)
        self._ctx = atomic_recording(path, application_id)
        self.rec = self._ctx.__enter__()
        self.path = Path(path)
        self._next_t = -np.inf
        self._cols: dict[str, list] = {"t": [], "eps": [], "p": [], "c": [], "F": []}
        self._actions: list[tuple[float, np.ndarray]] = []
        self._rewards: list[tuple[float, float]] = []
        self._geom_buf: list[tuple[np.ndarray, np.ndarray]] = []
        self._body_buf: list[tuple[np.ndarray, np.ndarray]] = []
        self._site_buf: list[tuple[np.ndarray, np.ndarray]] = []
        if fibers and (fibers_drawn < 2 or fibers_drawn % 2 or fibers_drawn > design.n_fibers):
            raise ValueError(f"fibers_drawn must be even, in [2, n_fibers = {design.n_fibers}], "
                             f"got {fibers_drawn}")
        self._n_fib = fibers_drawn
        self._sites = self._tendon_sites()
        self._closed = False
        _, self._tris = surface_mesh(design.relaxed_joints(), self.n_around)
        self._log_static()

    # ---- set-up --------------------------------------------------------------------------------
    def _tendon_sites(self) -> np.ndarray:
        m = self.model
        out = []
        for t in self.bank.tendon_ids:
            adr, num = m.tendon_adr[t], m.tendon_num[t]
            types = m.wrap_type[adr : adr + num]
            if num != 2 or np.any(types != mujoco.mjtWrap.mjWRAP_SITE):
                raise ValueError(f"tendon {t} must run between exactly two sites to be drawn")
            out.append(m.wrap_objid[adr : adr + 2])
        return np.array(out)

    def _geoms(self, ids: np.ndarray) -> dict[int, np.ndarray]:
        by_type: dict[int, list[int]] = {}
        for g in ids:
            if self.model.geom_rgba[g, 3] > 0 and int(self.model.geom_type[g]) in _DRAWN:
                by_type.setdefault(int(self.model.geom_type[g]), []).append(int(g))
        return {t: np.array(v) for t, v in by_type.items()}

    def _poses(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World centres (G, 3) and xyzw quaternions (G, 4) of geoms, vectorised."""
        d = self.data
        return d.geom_xpos[ids].astype(np.float32), _mat2quat_xyzw(d.geom_xmat[ids])

    def _log_geom_shapes(self, entity: str, by_type: dict[int, np.ndarray], with_pose: bool) -> None:
        """Sizes and colours (static); the poses too when ``with_pose`` (static geometry)."""
        import rerun as rr

        m = self.model
        for typ, ids in by_type.items():
            size = m.geom_size[ids]
            col = (np.clip(m.geom_rgba[ids], 0, 1) * 255).astype(np.uint8)
            pose = {}
            if with_pose:
                c, q = self._poses(ids)
                pose = {"centers": c, "quaternions": q}
            if typ == _GEOM.mjGEOM_BOX:
                arch = rr.Boxes3D.from_fields(half_sizes=size, colors=col, **pose)
            elif typ == _GEOM.mjGEOM_CYLINDER:
                arch = rr.Cylinders3D.from_fields(lengths=2 * size[:, 1], radii=size[:, 0],
                                                  colors=col, **pose)
            elif typ == _GEOM.mjGEOM_SPHERE:
                arch = rr.Ellipsoids3D.from_fields(half_sizes=np.repeat(size[:, :1], 3, 1),
                                                   colors=col, **pose)
            else:  # capsule
                if pose:
                    pose = {"translations": pose["centers"], "quaternions": pose["quaternions"]}
                arch = rr.Capsules3D.from_fields(lengths=2 * size[:, 1], radii=size[:, 0],
                                                 colors=col, **pose)
            self.rec.log(f"{entity}/type{typ}", arch, static=True)

    def _log_static(self) -> None:
        import rerun as rr
        import rerun.blueprint as rrb

        m = self.model
        mujoco.mj_kinematics(m, self.data)  # geom and site poses of the current state
        fixed = m.body_weldid[m.geom_bodyid] == 0  # geoms welded to the world never move
        world = np.nonzero(fixed)[0]
        self._body_geoms = self._geoms(np.nonzero(~fixed)[0])
        self._body_ids = (np.concatenate(list(self._body_geoms.values()))
                          if self._body_geoms else np.zeros(0, int))
        # rigid-body transforms of every moving body, as frames with axes under world/frames
        self._moving = np.nonzero(m.body_weldid[np.arange(m.nbody)] != 0)[0]
        self._frame_names = [m.body(int(b)).name or f"body{int(b)}" for b in self._moving]
        for name in self._frame_names:
            self.rec.log(f"world/frames/{name}", rr.TransformAxes3D(axis_length=0.01),
                         static=True)
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._log_geom_shapes("world/static", self._geoms(world), with_pose=True)
        self._log_geom_shapes("world/bodies", self._body_geoms, with_pose=False)
        n = self.bank.n
        tris = np.concatenate([self._tris + k * self.n_around * self.design.n_joints
                               for k in range(n)])
        self.rec.log("world/muscles/surface",
                     rr.Mesh3D.from_fields(triangle_indices=tris,
                                           albedo_factor=[0.85, 0.55, 0.35, 0.6]), static=True)
        self.rec.log("world/muscles/fibers",
                     rr.LineStrips3D.from_fields(radii=0.0002, colors=[50, 50, 60]), static=True)
        self.rec.send_blueprint(
            rrb.Blueprint(
                rrb.Horizontal(
                    rrb.Spatial3DView(origin="world", name="scene"),
                    rrb.Vertical(
                        rrb.TimeSeriesView(origin="muscles", name="force (N)",
                                           contents=[f"muscles/{k}/force_n" for k in range(n)]),
                        rrb.TimeSeriesView(origin="muscles", name="pressure (kPa)",
                                           contents=[f"muscles/{k}/pressure_kpa" for k in range(n)]
                                           + [f"muscles/{k}/command_kpa" for k in range(n)]),
                        rrb.TimeSeriesView(origin="muscles", name="contraction",
                                           contents=[f"muscles/{k}/eps" for k in range(n)]),
                    ),
                    column_shares=[3, 2],
                ),
                collapse_panels=True,
            )
        )

    def log_target(self, pos_m, radius_m: float = 0.005) -> None:
        """A target point (m), e.g. the arm's, as a static-looking sphere at the current time."""
        import rerun as rr

        self.rec.set_time("sim_time", duration=float(self.data.time))
        self.rec.log("world/target", rr.Points3D([pos_m], radii=radius_m, colors=[220, 40, 40]))

    # ---- per frame --------------------------------------------------------------------------
    @staticmethod
    def _muscle_frames(a, b, site_mat):
        """From the tendon end sites a, b (..., 3) and the first site's rotation (..., 3, 3):
        origin a, rotation (..., 3, 3) with z along the tendon, and the tendon length (...)."""
        ax = b - a
        L = np.linalg.norm(ax, axis=-1)
        z = ax / L[..., None]
        ref = site_mat[..., :, 0]  # the site's x axis (its y axis if x is near the tendon)
        ref = np.where(np.abs(np.sum(ref * z, -1))[..., None] > 0.9, site_mat[..., :, 1], ref)
        x = ref - np.sum(ref * z, -1)[..., None] * z
        x /= np.linalg.norm(x, axis=-1)[..., None]
        y = np.cross(z, x)
        return a, np.stack([x, y, z], axis=-1), L

    def frame(self, action=None, reward: float | None = None) -> None:
        """Take one frame at the current simulation time. Only raw state is copied here (a few
        microseconds); surfaces, braids and poses are computed for all frames at once, and
        written, by :meth:`close`."""
        t = float(self.data.time)
        b, d = self.bank, self.data
        c = self._cols
        c["t"].append(t)
        c["eps"].append(b.eps)
        c["p"].append(b.pressure_kpa.copy())
        c["c"].append(b.command_kpa.copy())
        c["F"].append(b.force_n)
        if action is not None:
            self._actions.append((t, np.array(action, dtype=float).ravel()))
        if reward is not None:
            self._rewards.append((t, float(reward)))
        self._geom_buf.append((d.geom_xpos[self._body_ids].copy(),
                               d.geom_xmat[self._body_ids].copy()))
        self._site_buf.append((d.site_xpos[self._sites].copy(),
                               d.site_xmat[self._sites[:, 0]].copy()))
        self._body_buf.append((d.xpos[self._moving].copy(), d.xquat[self._moving].copy()))

    def maybe_frame(self, action=None, reward: float | None = None) -> bool:
        """Log a frame if one is due at ``fps`` frames per simulated second; True if logged."""
        if self.data.time + 1e-12 < self._next_t:
            return False
        self._next_t = max(self._next_t + 1.0 / self.fps, float(self.data.time))
        self.frame(action, reward)
        return True

    # ---- end ----------------------------------------------------------------------------------
    def close(self) -> Path:
        """Send the buffered frames as columns, finish the file and rename it into place."""
        if self._closed:
            return self.path
        self._closed = True
        try:
            self._send()
        except BaseException as exc:
            self._ctx.__exit__(type(exc), exc, exc.__traceback__)
            raise
        self._ctx.__exit__(None, None, None)
        return self.path

    def _send(self) -> None:
        import rerun as rr

        rec = self.rec
        nf = len(self._cols["t"])
        if not nf:
            return
        times = rr.TimeColumn("sim_time", duration=np.array(self._cols["t"]))
        for key, name in (("eps", "eps"), ("p", "pressure_kpa"), ("c", "command_kpa"),
                          ("F", "force_n")):
            arr = np.asarray(self._cols[key])
            for k in range(arr.shape[1]):
                rec.send_columns(f"muscles/{k}/{name}", indexes=[times],
                                 columns=rr.Scalars.columns(scalars=arr[:, k]))
        # muscle shapes at each frame's (eps, p), stretched to the tendon between its sites
        n = self.bank.n
        eps = np.clip(np.asarray(self._cols["eps"]), 0.0, None).ravel()
        J = self.shapes.joints_at(eps, np.asarray(self._cols["p"]).ravel())
        J = J.reshape(nf, n, *J.shape[1:])  # (frames, n, N, 3) mm
        sx = np.asarray([s[0] for s in self._site_buf])  # (frames, n, 2, 3)
        sm = np.asarray([s[1] for s in self._site_buf]).reshape(nf, n, 3, 3)
        origin, R, L = self._muscle_frames(sx[:, :, 0], sx[:, :, 1], sm)
        Jm = units.mm_to_m(J)
        Jm[..., 2] = J[..., 2] / J[..., -1:, 2] * L[..., None]
        Jm = Jm.astype(np.float32)
        R = R.astype(np.float32)[:, :, None]  # (frames, n, 1, 3, 3)
        org = origin.astype(np.float32)[:, :, None, :]

        def to_world(v):  # (frames, n, m, 3) in muscle frames -> world, as three FMAs
            return org + v[..., 0:1] * R[..., 0] + v[..., 1:2] * R[..., 1] + v[..., 2:3] * R[..., 2]
        V = to_world(surface_vertices(Jm, self.n_around).astype(np.float32))
        rec.send_columns("world/muscles/surface", indexes=[times],
                         columns=rr.Mesh3D.columns(vertex_positions=V.reshape(-1, 3)).partition(
                             np.full(nf, V.shape[1] * V.shape[2])))
        del V
        if self.fibers and self._n_fib >= 2:
            f = fiber_strips(Jm, self._n_fib)  # (frames, n, F, N, 3)
            S = to_world(f.reshape(f.shape[:2] + (-1, 3)))
            strips = S.reshape(-1, f.shape[-2], 3)
            rec.send_columns("world/muscles/fibers", indexes=[times],
                             columns=rr.LineStrips3D.columns(strips=strips).partition(
                                 np.full(nf, f.shape[1] * f.shape[2])))
        gx = np.asarray([g[0] for g in self._geom_buf])  # (frames, G, 3)
        gq = _mat2quat_xyzw(np.asarray([g[1] for g in self._geom_buf])).reshape(nf, -1, 4)
        col0 = 0
        for typ, ids in self._body_geoms.items():
            g = ids.size
            cen = gx[:, col0:col0 + g].reshape(-1, 3).astype(np.float32)
            quat = gq[:, col0:col0 + g].reshape(-1, 4)
            col0 += g
            arch = {_GEOM.mjGEOM_BOX: rr.Boxes3D, _GEOM.mjGEOM_CYLINDER: rr.Cylinders3D,
                    _GEOM.mjGEOM_SPHERE: rr.Ellipsoids3D, _GEOM.mjGEOM_CAPSULE: rr.Capsules3D}[typ]
            kw = ({"translations": cen, "quaternions": quat} if typ == _GEOM.mjGEOM_CAPSULE
                  else {"centers": cen, "quaternions": quat})
            if typ == _GEOM.mjGEOM_SPHERE:
                kw.pop("quaternions")
            rec.send_columns(f"world/bodies/type{typ}", indexes=[times],
                             columns=arch.columns(**kw).partition(np.full(nf, g)))
        bx = np.asarray([b[0] for b in self._body_buf])  # (frames, B, 3)
        bq = np.asarray([b[1] for b in self._body_buf])[..., [1, 2, 3, 0]]  # wxyz -> xyzw
        for j, name in enumerate(self._frame_names):
            rec.send_columns(f"world/frames/{name}", indexes=[times],
                             columns=rr.Transform3D.columns(translation=bx[:, j],
                                                            quaternion=bq[:, j]))
        if self._actions:
            ta = rr.TimeColumn("sim_time", duration=np.array([a[0] for a in self._actions]))
            A = np.asarray([a[1] for a in self._actions])
            for i in range(A.shape[1]):
                rec.send_columns(f"actions/{i}", indexes=[ta],
                                 columns=rr.Scalars.columns(scalars=A[:, i]))
        if self._rewards:
            Rw = np.asarray(self._rewards)
            rec.send_columns("reward", indexes=[rr.TimeColumn("sim_time", duration=Rw[:, 0])],
                             columns=rr.Scalars.columns(scalars=Rw[:, 1]))

    def abort(self) -> None:
        """Drop the recording (nothing is written)."""
        if not self._closed:
            self._closed = True
            err = RuntimeError("recording aborted")
            try:
                self._ctx.__exit__(RuntimeError, err, None)
            except RuntimeError:
                pass

    def __enter__(self) -> SimRecorder:
        return self

    def __exit__(self, typ, exc, tb) -> None:
        if typ is None:
            self.close()
        else:
            self.abort()


class RecordRerun(gym.Wrapper):
    """A Gymnasium wrapper that records episodes of the hpam envs to Rerun ``.rrd`` files.

    The env must expose ``model``, ``data``, ``bank`` and ``config.muscle_design`` (both hpam envs
    do; the muscle shapes need a MuscleDesign).
    ``path``: the file, or a pattern with ``{episode}`` to record every episode; without the
    pattern the first ``episodes`` episodes are recorded (the second as ``<stem>-ep1.rrd``, ...).
    Each recorded step logs the action and reward beside the physics; the arm's target is drawn
    when the env has one (``target_m``). Without the wrapper nothing is logged or computed.
    ``paths`` lists the files written so far.
    """

    def __init__(self, env, path, *, fps: float = 30.0, episodes: int = 1, **recorder_kw):
        super().__init__(env)
        self._path, self._fps, self._kw = str(path), fps, recorder_kw
        self._episodes, self._episode, self._rec = episodes, -1, None
        self.paths: list[Path] = []

    def _finish(self) -> None:
        if self._rec is not None:
            self.paths.append(self._rec.close())
            self._rec = None

    def reset(self, **kw):
        self._finish()
        obs, info = self.env.reset(**kw)
        self._episode += 1
        pattern = "{episode}" in self._path
        if pattern or self._episode < self._episodes:
            u = self.env.unwrapped
            p = Path(self._path.format(episode=self._episode))
            if not pattern and self._episode:
                p = p.with_name(f"{p.stem}-ep{self._episode}.rrd")
            self._rec = SimRecorder(p, u.model, u.data, u.bank, u.config.muscle_design,
                                    fps=self._fps, **self._kw)
            target = getattr(u, "target_m", None)  # the arm env's current target (m)
            if target is not None:
                self._rec.log_target(np.asarray(target, dtype=float))
            self._rec.frame()
        return obs, info

    def step(self, action):
        out = self.env.step(action)
        if self._rec is not None:
            self._rec.maybe_frame(action, out[1])
        return out

    def close(self):
        self._finish()
        return self.env.close()
