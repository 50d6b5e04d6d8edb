"""Rendering of the hpam envs, as Gymnasium's MuJoCo envs do it.

``render_mode``:

- ``"rgb_array"``: ``render()`` returns a (height, width, 3) uint8 image;
- ``"depth_array"``: a (height, width) float32 image of the depth buffer (as Gymnasium's
  ``MujocoRenderer``: MuJoCo's depth in metres from the camera, ``mujoco.Renderer``'s
  ``enable_depth_rendering``);
- ``"human"``: MuJoCo's own viewer (``mujoco.viewer.launch_passive``), updated at every
  ``step`` and ``reset``; ``render()`` returns None. Needs a display.

The camera: ``camera_id`` (an index into the model's cameras, -1 for the free camera) or
``camera_name`` (a camera of the model), not both; by default the free camera of the env's
``default_camera_config`` (keys of ``mujoco.MjvCamera``: ``distance`` m, ``azimuth`` and
``elevation`` deg, ``lookat`` (3,) m), merged with the one given to the env. Without
``lookat`` in it the free camera follows the env's point of interest (the worm's centre).

Light: the model's headlight is raised (ambient 0.4, diffuse 0.8, specular 0.3; the robots'
models keep MuJoCo's 0.1/0.4/0.5, which left the frames at a mean pixel of 5/255 for the arm)
so that the robot spans the frame's range. It is visual only: the physics never reads it.

Why not Gymnasium's ``MujocoRenderer`` itself: its viewers clear markers after each frame and
are reached through a private ``_get_viewer``, its free camera cannot follow a moving point
without that, and its offscreen close terminates GLFW for the whole process; the contract (modes,
``camera_id``/``camera_name``/``default_camera_config``) is the same here on ``mujoco.Renderer``
and ``mujoco.viewer``.

The renderer is created on the first ``render()`` (nothing is allocated with
``render_mode=None``). Headless machines need ``MUJOCO_GL=egl`` (or ``osmesa``) before
``mujoco`` is first imported; if the GL context cannot start, that RuntimeError is raised by
this and every later render of the process (a second attempt aborts the process).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

RENDER_MODES = ("human", "rgb_array", "depth_array")
HEADLIGHT = {"ambient": 0.4, "diffuse": 0.8, "specular": 0.3}
CAMERA_KEYS = ("distance", "azimuth", "elevation", "lookat")
MARKER_EMISSION = 0.5  # a marker (the arm's target) glows: seen through the translucent muscles

_LOCK = threading.Lock()
_GL_FAILURE: list[str] = []
"""The message of the first failed ``mujoco.Renderer`` start in this process, if any. A second
attempt after a failed GL start aborts the process (SIGABRT in the GL loader), so every later
render raises the first error again instead of trying; the failure is the process's (its GL
platform), not one env's."""


def has_display() -> bool:
    from hpam_core.cli.commands.replay import has_display as core_has_display

    return core_has_display()


def check_render_options(render_mode, camera_id, camera_name, default_camera_config,
                         defaults: Mapping[str, Any]) -> dict[str, Any]:
    """The camera config (``defaults`` updated by ``default_camera_config``), or ValueError
    naming the argument. ``camera_id``/``camera_name`` are checked against the model later
    (:meth:`EnvRenderer.resolve_camera`)."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be None or one of {list(RENDER_MODES)}, got "
                         f"{render_mode!r}")
    if camera_id is not None and camera_name is not None:
        raise ValueError("camera_id and camera_name cannot both be given")
    if camera_id is not None and (isinstance(camera_id, bool) or
                                  not isinstance(camera_id, (int, np.integer)) or camera_id < -1):
        raise ValueError(f"camera_id must be an integer >= -1 (-1: the free camera) or None, got "
                         f"{camera_id!r}")
    if camera_name is not None and not isinstance(camera_name, str):
        raise ValueError(f"camera_name must be a string or None, got {camera_name!r}")
    if default_camera_config is not None and not isinstance(default_camera_config, Mapping):
        raise ValueError(f"default_camera_config must be a dict or None, got "
                         f"{default_camera_config!r}")
    config = dict(defaults)
    for key, value in dict(default_camera_config or {}).items():
        if key not in CAMERA_KEYS:
            raise ValueError(f"default_camera_config: unknown key {key!r}, allowed "
                             f"{list(CAMERA_KEYS)}")
        shape = (3,) if key == "lookat" else ()
        try:
            v = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            v = np.array(np.nan)
        if v.shape != shape or not np.all(np.isfinite(v)) or (key == "distance" and v <= 0):
            want = "3 finite numbers (m)" if key == "lookat" else (
                "a finite number > 0 (m)" if key == "distance" else "a finite number (deg)")
            raise ValueError(f"default_camera_config[{key!r}] must be {want}, got {value!r}")
        config[key] = v.copy() if shape else float(v)
    return config


class EnvRenderer:
    """The renderer of one env's model and data (see the module docstring).

    ``lookat()`` gives the followed point (m) when the config has no ``lookat``; ``markers()``
    the spheres drawn into each frame: (position (3,) m, radius m, rgba (4,))."""

    def __init__(self, model, data, render_mode: str | None, width: int, height: int, *,
                 camera_id: int | None = None, camera_name: str | None = None,
                 camera_config: Mapping[str, Any],
                 lookat: Callable[[], np.ndarray] = lambda: np.zeros(3),
                 markers: Callable[[], Sequence] = list) -> None:
        self.model, self.data = model, data
        self.render_mode = render_mode
        self.width, self.height = width, height
        self.camera_config = dict(camera_config)
        self._lookat, self._markers = lookat, markers
        self.camera_id = self.resolve_camera(model, camera_id, camera_name)
        self._renderer = None
        self._viewer = None
        self._camera = None

    @staticmethod
    def resolve_camera(model, camera_id, camera_name) -> int:
        """The camera index: -1 (the free camera) or one of the model's ``ncam``."""
        import mujoco

        if camera_name is not None:
            cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera_name)
            if cid < 0:
                names = [model.camera(i).name for i in range(model.ncam)]
                raise ValueError(f"camera_name {camera_name!r} is not a camera of the model "
                                 f"(its cameras: {names})")
            return int(cid)
        cid = -1 if camera_id is None else int(camera_id)
        if cid >= model.ncam:
            raise ValueError(f"camera_id must be in [-1, {model.ncam - 1}] (the model has "
                             f"{model.ncam} cameras), got {camera_id}")
        return cid

    @property
    def allocated(self) -> bool:
        return self._renderer is not None or self._viewer is not None

    def _light(self) -> None:
        hl = self.model.vis.headlight
        for key, value in HEADLIGHT.items():
            getattr(hl, key)[:] = value

    def _set_camera(self, cam) -> None:
        import mujoco

        if self.camera_id >= 0:
            cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = self.camera_id
            return
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        for key in ("distance", "azimuth", "elevation"):
            if key in self.camera_config:
                setattr(cam, key, self.camera_config[key])
        cam.lookat[:] = self.camera_config.get("lookat", self._lookat())

    def _add_markers(self, scn) -> None:
        import mujoco

        for pos, radius, rgba in self._markers():
            if scn.ngeom >= scn.maxgeom:
                break
            g = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, radius),
                                np.asarray(pos, float), np.eye(3).ravel(),
                                np.asarray(rgba, np.float32))
            g.emission = MARKER_EMISSION
            scn.ngeom += 1

    def _start_offscreen(self) -> None:
        import mujoco

        with _LOCK:
            if _GL_FAILURE:  # a second GL start would abort the process
                raise RuntimeError(_GL_FAILURE[0])
            vis = self.model.vis.global_
            vis.offwidth = max(int(vis.offwidth), self.width)
            vis.offheight = max(int(vis.offheight), self.height)
            self._light()
            try:
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            except Exception as exc:  # no GL context: say how to get one
                gl = os.environ.get("MUJOCO_GL")
                tried = f" with MUJOCO_GL={gl}" if gl else " (MUJOCO_GL unset)"
                _GL_FAILURE.append(
                    f"cannot create a MuJoCo offscreen renderer{tried} ({exc}); on a headless "
                    f"machine set MUJOCO_GL=egl (or osmesa, with its library installed) "
                    f"before mujoco is first imported")
                raise RuntimeError(_GL_FAILURE[0]) from exc
        if self.render_mode == "depth_array":
            self._renderer.enable_depth_rendering()
        self._camera = mujoco.MjvCamera()

    def _start_viewer(self) -> None:
        if not has_display():
            raise RuntimeError("render_mode='human' needs a display (DISPLAY/WAYLAND_DISPLAY "
                               "unset): MuJoCo's viewer opens a window; use 'rgb_array' here")
        import mujoco.viewer

        self._light()
        self._viewer = mujoco.viewer.launch_passive(self.model, self.data,
                                                    show_left_ui=False, show_right_ui=False)
        with self._viewer.lock():
            self._set_camera(self._viewer.cam)

    def render(self):
        """The frame of ``render_mode`` (None for ``human``: the viewer is updated)."""
        if self.render_mode == "human":
            if self._viewer is None:
                self._start_viewer()
            if not self._viewer.is_running():  # the user closed the window
                return None
            with self._viewer.lock():
                self._viewer.user_scn.ngeom = 0
                self._add_markers(self._viewer.user_scn)
                if self.camera_id < 0 and "lookat" not in self.camera_config:
                    self._viewer.cam.lookat[:] = self._lookat()
            self._viewer.sync()
            return None
        if self._renderer is None:
            self._start_offscreen()
        self._set_camera(self._camera)
        self._renderer.update_scene(self.data, camera=self._camera)
        self._add_markers(self._renderer.scene)
        return self._renderer.render()  # a new array: (H, W, 3) uint8 or (H, W) float32

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


__all__ = ["CAMERA_KEYS", "HEADLIGHT", "RENDER_MODES", "EnvRenderer", "check_render_options"]
