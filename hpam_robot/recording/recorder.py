"""Opt-in Rerun recordings of any simulation loop driven by a :class:`MuscleBank`.

What a recording holds (entity paths; every name comes from the MuJoCo model):

- ``world/bodies/<body>``: each body with drawn geoms, and under it ``world/bodies/<body>/<geom>``
  each geom in the body frame (static); a moving body is the named frame ``body/<body>``
  (:mod:`.scene`);
- ``world/muscles/<tendon>``: each muscle, in the named frame ``tendon/<tendon>`` (origin at its
  tendon's first site, z along the tendon), and under it ``/surface``, the rubber surface
  (Mesh3D), and ``/fibers``, the braid (both directions, LineStrips3D), interpolated from a
  :class:`hpam_core.drawing.shapes.ShapeTable` at the muscle's contraction and pressure, stretched to the
  tendon's length;
- ``world/frames``: the pose of every moving frame (bodies and muscles) per frame, one
  ``Transform3D`` row per frame with its ``child_frame`` (the way ROS tf is stored): one entity
  chunk per write instead of one per body, which is most of what a recording costs;
- ``muscles/force_n``, ``muscles/pressure_kpa``, ``muscles/command_kpa``, ``muscles/eps``,
  ``muscles/fiber_stress_mpa``: one series per muscle, named after its tendon, one colour per
  muscle (the command thinner); the fiber stress is the table's own where it records it, else
  the lid's force-balance estimate (:func:`hpam_robot.actuation.fibers.fiber_stress_mpa`);
- ``actions`` (one series per action component) and ``reward``, logged at every step given to
  :meth:`SimRecorder.log_step` (the Gymnasium wrapper gives each one); ``world/target`` when given.

Three timelines, on every row: ``sim_time`` (s), ``step`` (the env step: the number of steps
logged with :meth:`SimRecorder.log_step` before the row, so a step's action and reward and the
frame after it share it; a loop that logs no steps counts MuJoCo's physics steps instead) and
``episode`` (the recorder's ``episode``: :class:`RecordRerun` numbers them from 0). A blueprint
shows the 3D view beside the plots (forces, pressures, contractions, actions and reward), panels
expanded, the ``sim_time`` timeline selected.

Streaming: frames are buffered as arrays and sent as columns (``send_columns``) in chunks of
at most ``0.9 flush_every_s`` of simulated time (default 1 s), so a crash or a forgotten
:meth:`close` loses at most the last ``flush_every_s`` of simulated time and the file is readable
up to there (Rerun skips an incomplete last message). The loop does not wait for the file: a
chunk's write is started (``flush(timeout_sec=0)``; Rerun encodes and writes it on its own
threads) and confirmed ``0.1 flush_every_s`` of simulated time later by a blocking flush, which
by then has nothing left to wait for. What is guaranteed on the file at any moment is every
chunk confirmed so far: at most ``0.9 + 0.1`` flush_every_s behind. Memory holds one chunk, not
the episode. The path is checked when the recorder is made (a directory, a wrong suffix or
an unwritable place is a ``ValueError`` then, not after the run). Nothing of this exists unless
a recorder is made: the simulation itself never computes a shape.

Units: metres (as MuJoCo) in the 3D scene, s, N, kPa; shapes from the tables in mm (converted by
:mod:`hpam_robot.units`).
"""

from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import Self

import gymnasium as gym
import mujoco
import numpy as np

from hpam_core import MuscleDesign
from hpam_core.drawing.geometry import fiber_strips, sector_topology, sector_turns, surface_sector
from hpam_core.drawing.recording import TIMELINE
from hpam_core.drawing.shapes import shape_table
from hpam_core.infra.atomic import check_file_target

from .. import units
from ..actuation.fibers import fiber_stress_mpa
from .scene import FRAMES_ENTITY, WORLD_FRAME, _entity_part, log_scene, xyzw

STEP_TIMELINE = "step"  # the env step (sequence), beside TIMELINE (sim_time, s)
EPISODE_TIMELINE = "episode"  # the episode number (sequence)
DEFAULT_FLUSH_EVERY_S = 1.0  # simulated seconds a crash may lose at most
# Share of flush_every_s a chunk spans; the rest is the delay before its write is confirmed,
# by which time Rerun's threads have written it (a chunk is ~10 ms of their CPU time, the delay
# ~0.1 s of simulated time, several steps of the loop), so the confirmation does not wait.
CHUNK_SHARE = 0.9


def _palette(n: int) -> np.ndarray:
    """n distinct colours (RGB uint8), evenly spaced hues."""
    import colorsys

    return np.array([[int(255 * c) for c in colorsys.hsv_to_rgb(k / max(n, 1), 0.75, 0.9)]
                     for k in range(n)], dtype=np.uint8)


def _mat2quat_xyzw(mats: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4) in Rerun's xyzw order, by
    MuJoCo's ``mju_mat2Quat`` (right at every rotation: the sign-from-differences formula this
    replaced got 654 of 2000 exact 180-degree rotations wrong, where those differences are 0)."""
    m = np.ascontiguousarray(mats, dtype=np.float64).reshape(-1, 9)
    q = np.empty((m.shape[0], 4))
    for k in range(m.shape[0]):
        mujoco.mju_mat2Quat(q[k], m[k])  # wxyz
    return q[:, [1, 2, 3, 0]].astype(np.float32).reshape(*np.shape(mats)[:-2], 4)


class _ArrowBatch:
    """A ready arrow column (one list of values per row) with its Rerun descriptor: what
    ``send_columns`` asks of a column (``component_descriptor``, ``as_arrow_array``)."""

    def __init__(self, descriptor, array) -> None:
        self._descriptor, self._array = descriptor, array

    def component_descriptor(self):
        return self._descriptor

    def as_arrow_array(self):
        return self._array


def split_columns(columns, parts: int, rows: int, per_row: int = 1) -> list[list]:
    """Columns converted once for ``parts`` entities x ``rows`` rows (entity-major, ``per_row``
    items a row), split into one column list per entity. Each component becomes one arrow list
    array of ``parts * rows`` rows, built once; an entity's column is a zero-copy slice of it.
    Converting and partitioning once is what makes a chunk of many entities cheap: Rerun's
    ``ComponentColumn`` rebuilds its list array at every send."""
    import pyarrow as pa

    offsets = pa.array(np.arange(parts * rows + 1, dtype=np.int32) * per_row)
    out: list[list] = [[] for _ in range(parts)]
    for col in columns:
        d = col.component_descriptor()
        rows_arr = pa.ListArray.from_arrays(offsets, col.component_batch.as_arrow_array())
        for k in range(parts):
            out[k].append(_ArrowBatch(d, rows_arr.slice(k * rows, rows)))
    return out


def strips_column(strips: np.ndarray):
    """``rr.LineStrips3D.columns(strips=...)`` for an array (S, P, 3) of S strips of P points,
    built from the flat points in one conversion (Rerun's own path walks the strips in Python)."""
    import pyarrow as pa
    import rerun as rr

    S, P = strips.shape[:2]
    (col,) = rr.LineStrips3D.columns(strips=strips.reshape(-1, 3))  # one strip of all points
    one = col.component_batch.as_arrow_array()
    arr = pa.ListArray.from_arrays(pa.array(np.arange(S + 1, dtype=np.int32) * P), one.values,
                                   type=one.type)
    return [_Column(col.component_descriptor(), arr)]


class _Column:
    """A component batch (flat arrow array) under a descriptor, as ``split_columns`` takes."""

    def __init__(self, descriptor, array) -> None:
        self._descriptor = descriptor
        self.component_batch = _ArrowBatch(descriptor, array)

    def component_descriptor(self):
        return self._descriptor


class TiledStrings:
    """A list of strings repeated ``reps`` times as one arrow utf8 array, built from its byte
    buffers with numpy (``pa.array`` of a Python list converts string by string; arrow's
    ``take`` loads its compute kernels, 80 ms, on first use)."""

    def __init__(self, names) -> None:
        enc = [str(n).encode() for n in names]
        self._n = len(enc)
        self._lens = np.array([len(e) for e in enc], dtype=np.int32)
        self._data = np.frombuffer(b"".join(enc), dtype=np.uint8)

    def __call__(self, reps: int):
        import pyarrow as pa

        offsets = np.zeros(self._n * reps + 1, dtype=np.int32)
        np.cumsum(np.tile(self._lens, reps), out=offsets[1:])
        return pa.StringArray.from_buffers(self._n * reps, pa.py_buffer(offsets),
                                           pa.py_buffer(np.tile(self._data, reps)))


def muscle_frames(a: np.ndarray, b: np.ndarray, site_mat: np.ndarray):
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


class _FrameBuffer:
    """The raw state of one chunk's frames, row k per frame, in arrays allocated once and grown
    by doubling (a chunk holds ``0.9 flush_every_s * fps`` frames when taken at ``fps``, more if
    :meth:`SimRecorder.frame` is called at every step). ``buf[name]`` is the filled part."""

    def __init__(self, shapes: dict[str, tuple[int, ...]], capacity: int = 32) -> None:
        self._shapes, self.n = shapes, 0
        self._a = {k: np.empty((capacity, *s)) for k, s in shapes.items()}

    def next_row(self) -> dict[str, np.ndarray]:
        """The arrays, with room for row ``n`` (the caller fills it, then increments ``n``)."""
        cap = len(self._a["t"])
        if self.n == cap:
            grown = {k: np.empty((2 * cap, *s)) for k, s in self._shapes.items()}
            for k, a in self._a.items():
                grown[k][:cap] = a
            self._a = grown
        return self._a

    def __getitem__(self, name: str) -> np.ndarray:
        return self._a[name][: self.n]

    def __len__(self) -> int:
        return self.n


class SimRecorder:
    """Record a MuJoCo simulation with a muscle bank to a Rerun ``.rrd`` file, streamed.

    Parameters
    ----------
    path : str or Path
        Target ``.rrd`` file, checked now; written every ``flush_every_s`` of simulated time.
    model, data : mujoco.MjModel, mujoco.MjData
    bank : MuscleBank
        The muscles (their tendons must run between two sites).
    design : MuscleDesign
        The muscles' design (for their shapes).
    fps : float
        Frames per simulated second (3D scene and muscle scalars), > 0.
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
    flush_every_s : float
        What a crash may lose at most, in simulated seconds (> 0): chunks of at most
        0.9 of it are written without waiting, each confirmed on the file 0.1 of it later.
    action_names : sequence of str, optional
        Names of the action components (default: the tendons' names when there is one action
        per muscle, else ``a0, a1, ...``).
    step_views : bool
        Put the actions and reward plots in the blueprint from the start (the Gymnasium
        wrapper does); otherwise they are added when the first ones are logged. It also makes
        the ``step`` timeline count env steps from the start (see the module docstring).
    episode : int
        The ``episode`` timeline's value of every row (>= 0).
    recording_id : str, optional
        Rerun's recording id (default: a random one).
    """

    def __init__(self, path, model, data, bank, design, *, fps: float = 30.0, fibers: bool = True,
                 fibers_drawn: int = 12, n_around: int = 16, p_kpa_max: float | None = None,
                 shapes=None, application_id: str = "hpam",
                 flush_every_s: float = DEFAULT_FLUSH_EVERY_S, action_names=None,
                 step_views: bool = False, episode: int = 0,
                 recording_id: str | None = None) -> None:
        import rerun as rr

        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be > 0 frames per simulated second, got {fps!r}")
        if not isinstance(design, MuscleDesign):  # e.g. a robot whose muscle is a force lookup
            raise ValueError(f"design: the recording draws the muscles' shapes from a "
                             f"MuscleDesign, got {type(design).__name__}")
        if not (isinstance(flush_every_s, (int, float)) and math.isfinite(flush_every_s)
                and flush_every_s > 0):
            raise ValueError(f"flush_every_s must be > 0 simulated seconds, got {flush_every_s!r}")
        if fibers and (fibers_drawn < 2 or fibers_drawn % 2 or fibers_drawn > design.n_fibers):
            raise ValueError(f"fibers_drawn must be even, in [2, n_fibers = {design.n_fibers}], "
                             f"got {fibers_drawn}")
        if isinstance(episode, bool) or not isinstance(episode, (int, np.integer)) or episode < 0:
            raise ValueError(f"episode must be an integer >= 0, got {episode!r}")
        if not (isinstance(n_around, (int, np.integer)) and n_around >= 3):
            raise ValueError(f"n_around must be an integer >= 3 (vertices around a ring), "
                             f"got {n_around!r}")
        self.path = check_file_target(path, suffix=".rrd", what="recording path")
        self.model, self.data, self.bank, self.design = model, data, bank, design
        self.fps = float(fps)
        self.flush_every_s = float(flush_every_s)
        self.fibers = fibers
        self._n_fib = fibers_drawn
        self.n_around = int(n_around)
        self._action_names = None if action_names is None else [str(a) for a in action_names]
        self._sites = self._tendon_sites()
        m = model
        self.muscle_names = [m.tendon(int(t)).name or f"muscle{k}"
                             for k, t in enumerate(bank.tendon_ids)]
        self._muscle_paths = [f"world/muscles/{_entity_part(n)}" for n in self.muscle_names]
        self._muscle_frames = [f"tendon/{n}" for n in self.muscle_names]
        pmax = float(p_kpa_max if p_kpa_max is not None else bank.curves.p_kpa_max)
        # fiber shapes over (eps, p): given (e.g. ShapeTable.from_force_table of a table built
        # with keep_joints=True), or built once per design in this process
        self.shapes = shapes if shapes is not None else shape_table(design, pmax)
        self._tris = sector_topology(design.relaxed_joints().shape[0])
        self._next_t = -np.inf
        self._flushed_t = -np.inf  # sim time of the last frame sent to Rerun
        self._pending_t: float | None = None  # ... if its write is not yet confirmed
        self._chunk_s = CHUNK_SHARE * self.flush_every_s  # simulated s a chunk spans at most
        self._confirm_s = self.flush_every_s - self._chunk_s  # when a write is confirmed
        self.confirmed_t = -np.inf  # sim time up to which the file surely holds every frame
        self._views: tuple[bool, bool] | None = None  # (actions, reward) in the sent blueprint
        self._step_views = bool(step_views)
        self._actions_named = False
        self._cols: _FrameBuffer | None = None  # made once the scene's moving bodies are known
        self._steps: list[tuple[float, int, np.ndarray | None, float | None]] = []
        self.episode = int(episode)
        self.steps_logged = 0  # env steps given to log_step (the step timeline)
        self._counts_env_steps = self._step_views
        self._closed = False
        self.frames_written = 0
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        # streamed to its final path (a crash leaves the file readable up to the last flush);
        # missing parent directories are made, as atomic writes make them
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec.save(str(self.path))
        try:
            self._log_static()
            self.rec.flush()
        except BaseException:
            self.abort()
            raise

    # ---- set-up --------------------------------------------------------------------------------
    def _clear(self) -> None:
        self._cols.n = 0
        self._steps = []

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

    def _log_static(self) -> None:
        import rerun as rr

        mujoco.mj_kinematics(self.model, self.data)  # geom and site poses of the current state
        rec = self.rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._scene = log_scene(rec, self.model, self.data)
        n, B = self.bank.n, len(self._scene.moving_ids)
        self._cols = _FrameBuffer({"t": (), "step": (), "eps": (n,), "p": (n,), "c": (n,), "F": (n,),
                                   "sites": (n, 2, 3), "site_mat": (n, 9), "bx": (B, 3),
                                   "bq": (B, 4)})
        colors = _palette(self.bank.n)
        self._colors = colors
        for k, path in enumerate(self._muscle_paths):
            albedo = np.append(colors[k], 150).astype(np.uint8)  # translucent rubber
            frame = rr.CoordinateFrame(self._muscle_frames[k])
            rec.log(path, frame, static=True)
            # one sector of the axisymmetric surface per frame, drawn n_around times turned
            # about the muscle's axis (Rerun instances a mesh over its InstancePoses3D)
            rec.log(f"{path}/surface", rr.Mesh3D.from_fields(triangle_indices=self._tris,
                                                              albedo_factor=albedo),
                    rr.InstancePoses3D(quaternions=sector_turns(self.n_around)),
                    frame, static=True)
            if self.fibers:
                rec.log(f"{path}/fibers", rr.LineStrips3D.from_fields(
                    radii=0.0002, colors=[50, 50, 60]), frame, static=True)
        # every moving frame's name, per row of world/frames (frame-major: all frames at t0, ...)
        self._frame_names = list(self._scene.moving_frames) + self._muscle_frames
        self._child_frames = TiledStrings(self._frame_names)  # a chunk's rows, as arrow
        self._parent_frames = TiledStrings([WORLD_FRAME] * len(self._frame_names))
        names = self.muscle_names
        for key, suffix, width in (("force_n", "", 2.0), ("pressure_kpa", "", 2.0),
                                   ("command_kpa", " command", 1.0), ("eps", "", 2.0),
                                   ("fiber_stress_mpa", "", 2.0)):
            rec.log(f"muscles/{key}", rr.SeriesLines(colors=colors, widths=width,
                                                     names=[n + suffix for n in names]),
                    static=True)
        self._send_blueprint(actions=self._step_views, reward=self._step_views)

    def _send_blueprint(self, actions: bool, reward: bool) -> None:
        import rerun.blueprint as rrb

        self._views = (actions, reward)
        plots = [
            rrb.TimeSeriesView(origin="muscles", name="force (N)", contents=["muscles/force_n"]),
            rrb.TimeSeriesView(origin="muscles", name="pressure and command (kPa)",
                               contents=["muscles/pressure_kpa", "muscles/command_kpa"]),
            rrb.TimeSeriesView(origin="muscles", name="contraction", contents=["muscles/eps"]),
            rrb.TimeSeriesView(origin="muscles", name="fiber stress (MPa)",
                               contents=["muscles/fiber_stress_mpa"]),
        ]
        if actions:
            plots.append(rrb.TimeSeriesView(origin="actions", name="actions"))
        if reward:
            plots.append(rrb.TimeSeriesView(origin="reward", name="reward"))
        self.rec.send_blueprint(rrb.Blueprint(
            rrb.Horizontal(rrb.Spatial3DView(origin="world", name="scene"), rrb.Vertical(*plots),
                           column_shares=[3, 2]),
            rrb.TimePanel(timeline=TIMELINE, state="expanded"),
            rrb.BlueprintPanel(state="expanded"),
            rrb.SelectionPanel(state="expanded"),
            collapse_panels=False,
        ))

    def log_target(self, pos_m, radius_m: float = 0.005) -> None:
        """A target point (m), e.g. the arm's, as a sphere from the current time on."""
        import rerun as rr

        self.rec.set_time(TIMELINE, duration=float(self.data.time))
        self.rec.set_time(STEP_TIMELINE, sequence=self._step_now())
        self.rec.set_time(EPISODE_TIMELINE, sequence=self.episode)
        self.rec.log("world/target", rr.Points3D([pos_m], radii=radius_m, colors=[220, 40, 40]))

    # ---- per step and per frame ------------------------------------------------------------------
    def log_step(self, action=None, reward: float | None = None) -> None:
        """Log an action and/or a reward at the current simulation time (call it every step)."""
        if self._closed:
            raise ValueError("the recorder is closed")
        a = None if action is None else np.array(action, dtype=float).ravel()
        r = None if reward is None else float(reward)
        self.steps_logged += 1
        self._counts_env_steps = True
        self._steps.append((float(self.data.time), self.steps_logged, a, r))

    def _step_now(self) -> int:
        """The ``step`` timeline's value now: env steps logged, else MuJoCo's physics steps."""
        if self._counts_env_steps:
            return self.steps_logged
        return round(float(self.data.time) / float(self.model.opt.timestep))

    def _times(self, t, step) -> list:
        """The three timelines of rows at sim times ``t`` (s) and steps ``step``."""
        import rerun as rr

        step = np.asarray(step, dtype=np.int64)
        return [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=np.float64)),
                rr.TimeColumn(STEP_TIMELINE, sequence=step),
                rr.TimeColumn(EPISODE_TIMELINE, sequence=np.full(len(step), self.episode))]

    def frame(self, action=None, reward: float | None = None) -> None:
        """Take one frame at the current simulation time (and log ``action``/``reward`` if
        given, as :meth:`log_step`). Only raw state is copied here (a few microseconds);
        surfaces, braids and poses are computed for a chunk of frames at once, and written,
        every ``flush_every_s`` of simulated time."""
        if self._closed:
            raise ValueError("the recorder is closed")
        if action is not None or reward is not None:
            self.log_step(action, reward)
        t = float(self.data.time)
        b, d, buf = self.bank, self.data, self._cols
        a, k = buf.next_row(), buf.n
        a["t"][k] = t
        a["step"][k] = self._step_now()
        a["eps"][k] = b.eps
        a["p"][k] = b.pressure_kpa
        a["c"][k] = b.command_kpa
        a["F"][k] = b.force_n
        np.take(d.site_xpos, self._sites, axis=0, out=a["sites"][k])
        np.take(d.site_xmat, self._sites[:, 0], axis=0, out=a["site_mat"][k])
        ids = self._scene.moving_ids
        np.take(d.xpos, ids, axis=0, out=a["bx"][k])
        np.take(d.xquat, ids, axis=0, out=a["bq"][k])
        buf.n = k + 1
        # confirm the last write before a crash could lose more than flush_every_s
        dt = 1.0 / self.fps  # the next frame's distance
        if self._pending_t is not None and t + dt > self._pending_t + self._confirm_s + 1e-9:
            self._confirm()
        # write when the chunk would otherwise span more than its share at the next frame
        if t + dt > self._flushed_t + self._chunk_s + 1e-9:
            self._write(wait=False)

    def maybe_frame(self, action=None, reward: float | None = None) -> bool:
        """Log a frame if one is due at ``fps`` frames per simulated second; True if logged.
        ``action``/``reward`` are logged only with a frame (use :meth:`log_step` for every
        step)."""
        if self.data.time + 1e-12 < self._next_t:
            return False
        self._next_t = max(self._next_t + 1.0 / self.fps, float(self.data.time))
        self.frame(action, reward)
        return True

    # ---- writing ------------------------------------------------------------------------------
    def flush(self) -> None:
        """Send the buffered frames and steps and write them to the file now (waits for it)."""
        self._write(wait=True)

    def _write(self, wait: bool) -> None:
        """Send what is buffered; wait until it is on the file, or only start the write (then
        it is confirmed later, in :meth:`frame`)."""
        if len(self._cols) or self._steps:
            self._send()
            if len(self._cols):
                self._flushed_t = float(self._cols["t"][-1])
                self.frames_written += len(self._cols)
            self._clear()
        if wait:
            self._confirm()
        else:
            self.rec.flush(timeout_sec=0.0)  # started; Rerun's threads write it
            if self._pending_t is None:
                self._pending_t = self._flushed_t

    def _confirm(self) -> None:
        """Block until everything sent is on the file (normally written already)."""
        self.rec.flush()
        self._pending_t = None
        self.confirmed_t = self._flushed_t

    def _send(self) -> None:
        import rerun as rr

        rec, c = self.rec, self._cols
        nf, n = len(c["t"]), self.bank.n
        if nf:
            times = self._times(c["t"], c["step"])
            counts = np.full(nf, n)
            for key, name in (("F", "force_n"), ("p", "pressure_kpa"), ("c", "command_kpa"),
                              ("eps", "eps")):
                rec.send_columns(f"muscles/{name}", indexes=times, columns=rr.Scalars.columns(
                    scalars=c[key].ravel()).partition(counts))
            # the fibers' stress from the frames' state (the table's own or the lid balance)
            sig = fiber_stress_mpa(self.bank.curves.table, self.design, c["eps"], c["F"], c["p"])
            rec.send_columns("muscles/fiber_stress_mpa", indexes=times,
                             columns=rr.Scalars.columns(scalars=sig.ravel()).partition(counts))
            origin, quat = self._send_muscles(times, nf, n)
            self._send_frames(nf, origin, quat)
        if self._steps:
            self._send_steps()

    def _send_muscles(self, times, nf: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Send the muscles' surfaces and braids; return their frames' origins (frames, n, 3)
        and rotations (frames, n, 4) xyzw."""
        import rerun as rr

        rec, c = self.rec, self._cols
        # muscle shapes at each frame's (eps, p), in the muscle's frame, stretched to its tendon
        eps = np.clip(c["eps"], 0.0, None).ravel()
        J = self.shapes.joints_at(eps, c["p"].ravel())
        J = J.reshape(nf, n, *J.shape[1:])  # (frames, n, N, 3) mm
        sx = c["sites"]  # (frames, n, 2, 3)
        sm = c["site_mat"].reshape(nf, n, 3, 3)
        origin, R, L = muscle_frames(sx[:, :, 0], sx[:, :, 1], sm)
        Jm = units.mm_to_m(J)
        Jm[..., 2] = J[..., 2] / J[..., -1:, 2] * L[..., None]
        Jm = Jm.astype(np.float32)
        # entity-major (n, frames, ...) arrays, converted once and split per muscle
        V, Nrm = surface_sector(Jm.transpose(1, 0, 2, 3), self.n_around)  # float32 in, out
        mesh = split_columns(rr.Mesh3D.columns(vertex_positions=V.reshape(-1, 3),
                                               vertex_normals=Nrm.reshape(-1, 3)), n, nf,
                             V.shape[2])
        fib = None
        if self.fibers:
            f = fiber_strips(Jm.transpose(1, 0, 2, 3), self._n_fib)  # (n, frames, F, N, 3)
            fib = split_columns(strips_column(f.reshape(-1, *f.shape[3:])), n, nf, f.shape[2])
        for k, path in enumerate(self._muscle_paths):
            rec.send_columns(f"{path}/surface", indexes=times, columns=mesh[k])
            if fib is not None:
                rec.send_columns(f"{path}/fibers", indexes=times, columns=fib[k])
        return origin.astype(np.float32), _mat2quat_xyzw(R)

    def _send_frames(self, nf: int, muscle_origin: np.ndarray, muscle_quat: np.ndarray) -> None:
        """Every moving frame's pose at every buffered frame, as rows of one entity: the moving
        bodies' (from MuJoCo) then the muscles' (frames, n, 3 / 4)."""
        import rerun as rr

        c = self._cols
        K = len(self._frame_names)
        pos = np.concatenate([c["bx"].astype(np.float32), muscle_origin], axis=1)  # (frames, K, 3)
        quat = np.concatenate([xyzw(c["bq"]), muscle_quat], axis=1)  # (frames, K, 4)
        self.rec.send_columns(FRAMES_ENTITY,
                              indexes=self._times(np.repeat(c["t"], K), np.repeat(c["step"], K)),
                              columns=rr.Transform3D.columns(
                                  translation=pos.reshape(-1, 3), quaternion=quat.reshape(-1, 4),
                                  child_frame=self._child_frames(nf),
                                  parent_frame=self._parent_frames(nf)))

    def _send_steps(self) -> None:
        import rerun as rr

        acts = [(t, k, a) for t, k, a, _ in self._steps if a is not None]
        rews = [(t, k, r) for t, k, _, r in self._steps if r is not None]
        if acts:
            A = np.asarray([a for _, _, a in acts])
            if not self._actions_named:  # the first actions: name their series
                self._actions_named = True
                names = self._action_names
                if names is not None and len(names) != A.shape[1]:
                    raise ValueError(f"action_names has {len(names)} names for actions of "
                                     f"{A.shape[1]} components")
                if names is None:
                    names = (self.muscle_names if A.shape[1] == self.bank.n
                             else [f"a{i}" for i in range(A.shape[1])])
                self.rec.log("actions", rr.SeriesLines(names=names), static=True)
            self.rec.send_columns(
                "actions", indexes=self._times([t for t, _, _ in acts], [k for _, k, _ in acts]),
                columns=rr.Scalars.columns(scalars=A.ravel()).partition(
                    np.full(len(acts), A.shape[1])))
        if rews:
            Rw = np.asarray(rews)
            self.rec.send_columns("reward", indexes=self._times(Rw[:, 0], Rw[:, 1]),
                                  columns=rr.Scalars.columns(scalars=Rw[:, 2]))
        want = (self._views[0] or bool(acts), self._views[1] or bool(rews))
        if want != self._views:
            self._send_blueprint(*want)

    # ---- end ----------------------------------------------------------------------------------
    def close(self) -> Path:
        """Write what is buffered and finish the file. Returns its path."""
        if self._closed:
            return self.path
        try:
            self.flush()
        finally:
            self._closed = True
            with contextlib.suppress(Exception):
                self.rec.disconnect()
        return self.path

    def abort(self) -> None:
        """Stop recording and delete the file."""
        if not self._closed:
            self._closed = True
            with contextlib.suppress(Exception):
                self.rec.disconnect()
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, typ, exc, tb) -> None:
        # an exception in the run keeps what was recorded up to it (as a crash would, and more)
        self.close()


class RecordRerun(gym.Wrapper):
    """A Gymnasium wrapper that records episodes of the hpam envs to Rerun ``.rrd`` files, one
    file per recorded episode (as ``gymnasium.wrappers.RecordVideo`` writes one video each).

    The env must expose ``model``, ``data``, ``bank`` and ``config.muscle_design`` (the hpam envs
    do; the muscle shapes need a MuscleDesign). Which episodes (numbered from 0 at the first
    reset): ``episode_trigger(episode) -> bool`` as RecordVideo's; without it, every episode if
    ``path`` has an ``{episode}`` pattern, else the first ``episodes`` (default 1). The file of
    episode k is ``path`` with ``{episode}`` replaced by k, or without the pattern ``path`` for
    episode 0 and ``<stem>-ep<k>.rrd`` for the others; each has its own recording id
    (``<stem>-ep<k>``) and every row carries the ``episode`` timeline k. The path is checked
    here. Every step logs its action and reward (on the ``step`` timeline too); the physics is
    drawn at ``fps`` frames per simulated second; the arm's target is drawn when the env has one
    (``target_m``). The file is written as the episode runs (see :class:`SimRecorder`) and
    closed at the next reset or at :meth:`close`. Without the wrapper nothing is logged or
    computed. ``paths`` lists the files written so far.
    """

    def __init__(self, env, path, *, fps: float = 30.0, episodes: int | None = None,
                 episode_trigger=None, **recorder_kw):
        super().__init__(env)
        self._path, self._fps, self._kw = str(path), fps, recorder_kw
        check_file_target(self._path.replace("{episode}", "0"), suffix=".rrd",
                          what="recording path")
        if episode_trigger is not None and episodes is not None:
            raise ValueError("give episodes or episode_trigger, not both")
        if episode_trigger is not None and not callable(episode_trigger):
            raise ValueError(f"episode_trigger must be a callable episode -> bool, got "
                             f"{episode_trigger!r}")
        if episodes is not None and (isinstance(episodes, bool) or
                                     not isinstance(episodes, (int, np.integer)) or episodes < 0):
            raise ValueError(f"episodes must be an integer >= 0, got {episodes!r}")
        n_first = 1 if episodes is None else int(episodes)
        pattern = "{episode}" in self._path
        self.episode_trigger = episode_trigger or (
            (lambda k: True) if pattern and episodes is None else (lambda k: k < n_first))
        self._episode, self._rec = -1, None
        self.paths: list[Path] = []

    def _finish(self) -> None:
        if self._rec is not None:
            self.paths.append(self._rec.close())
            self._rec = None

    def path_of(self, episode: int) -> Path:
        """The file of episode ``episode``."""
        if "{episode}" in self._path:
            return Path(self._path.format(episode=episode))
        p = Path(self._path)
        return p if episode == 0 else p.with_name(f"{p.stem}-ep{episode}.rrd")

    def reset(self, **kw):
        self._finish()
        obs, info = self.env.reset(**kw)
        self._episode += 1
        if self.episode_trigger(self._episode):
            u = self.env.unwrapped
            p = self.path_of(self._episode)
            kw = {"step_views": True, "episode": self._episode,
                  "recording_id": f"{Path(self._path.replace('{episode}', '')).stem}-ep"
                                  f"{self._episode}", **self._kw}
            self._rec = SimRecorder(p, u.model, u.data, u.bank, u.config.muscle_design,
                                    fps=self._fps, **kw)
            target = getattr(u, "target_m", None)  # the arm env's current target (m)
            if target is not None:
                self._rec.log_target(np.asarray(target, dtype=float))
            self._rec.frame()
        return obs, info

    def step(self, action):
        out = self.env.step(action)
        if self._rec is not None:
            self._rec.log_step(action, out[1])
            self._rec.maybe_frame()
        return out

    def close(self):
        self._finish()
        return self.env.close()
