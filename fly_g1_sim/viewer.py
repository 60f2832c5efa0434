"""MuJoCo's own viewer on a live simulation: ``mujoco.viewer.launch_passive`` on a visual model.

The physics model carries no visual meshes (:mod:`fly_g1_sim.robot`), so the viewer shows the visual model
of the same terrain (``build_model(terrain, visual=True)``, identical bodies and ``qpos`` layout) whose
``qpos`` mirrors the physics state at each :meth:`LiveViewer.show`; the simulator's data is never touched.
Without a display (no ``DISPLAY``/``WAYLAND_DISPLAY``, or GLFW cannot open a window) :func:`open_viewer`
returns ``None`` with the reason, and the caller runs on headless.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any

import mujoco
import numpy as np

from fly_g1_sim.robot import build_model
from fly_g1_sim.terrain import TerrainInstance

MAX_FPS = 60.0
"""Upper bound (frames per wall second) of viewer updates; faster-than-realtime runs skip frames."""
CAMERA_DISTANCE, CAMERA_ELEVATION, CAMERA_AZIMUTH = 3.0, -15.0, 135.0
"""The camera tracks the pelvis from this distance (m), elevation and azimuth (deg)."""


def display_problem() -> str | None:
    """Why no window can be opened here (None when a display is set)."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display (DISPLAY is not set)"
    return None


class LiveViewer:
    """A passive MuJoCo viewer window on the visual model of one terrain, fed the physics ``qpos``."""

    def __init__(self, terrain: TerrainInstance, launch: Any = None) -> None:
        """Open the window (``launch`` defaults to ``mujoco.viewer.launch_passive``); raises when GLFW
        cannot open one."""
        if launch is None:
            import mujoco.viewer

            launch = mujoco.viewer.launch_passive
        self.terrain_key = (terrain.name, terrain.seed)
        self.model, self.data = build_model(terrain, visual=True)
        before = set(threading.enumerate())
        self.handle = launch(self.model, self.data, show_left_ui=False, show_right_ui=False)
        # the window's thread (launch_passive does not expose it): joined on close, since an interpreter
        # that exits while it still tears the window down crashes
        self._threads = [t for t in threading.enumerate() if t not in before]
        with self.handle.lock():
            cam = self.handle.cam
            cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            cam.trackbodyid = self.model.body("pelvis").id
            cam.distance, cam.elevation, cam.azimuth = CAMERA_DISTANCE, CAMERA_ELEVATION, CAMERA_AZIMUTH
        self._last = 0.0
        self.frames = 0

    def is_running(self) -> bool:
        return bool(self.handle.is_running())

    def show(self, qpos: np.ndarray, sim_time: float, force: bool = False) -> bool:
        """Mirror the physics state ``qpos`` (nq,) at ``sim_time`` (s) into the window, at most
        :data:`MAX_FPS` times per wall second unless ``force``; True when a frame was sent."""
        now = time.monotonic()
        if not force and now - self._last < 1.0 / MAX_FPS:
            return False
        if not self.is_running():
            return False
        with self.handle.lock():
            self.data.qpos[:] = qpos
            self.data.time = sim_time
            mujoco.mj_kinematics(self.model, self.data)
            mujoco.mj_camlight(self.model, self.data)
        self.handle.sync()
        self._last = now
        self.frames += 1
        return True

    def close(self, timeout: float = 5.0) -> None:
        """Close the window and wait (at most ``timeout`` s) until the viewer thread has ended."""
        self.handle.close()
        end = time.monotonic() + timeout
        for t in self._threads:
            t.join(timeout=max(0.0, end - time.monotonic()))


def open_viewer(terrain: TerrainInstance, launch: Any = None) -> tuple[LiveViewer | None, str]:
    """``(viewer, message)``: an open :class:`LiveViewer`, or ``None`` with why it could not open."""
    problem = display_problem() if launch is None else None
    if problem:
        return None, f"viewer off: {problem}; running on headless"
    try:
        viewer = LiveViewer(terrain, launch)
    except Exception as exc:  # GLFW/GL errors surface as RuntimeError or library-specific types
        return None, f"viewer off: could not open a window ({exc}); running on headless"
    return viewer, f"viewer on: {terrain.name} (MuJoCo passive viewer)"


class ViewerSlot:
    """The viewer of a node whose terrain may change: one window per terrain, reopened when the terrain
    changes; a refused window (no display) is reported once and never retried; one the user closed stays
    closed."""

    def __init__(self, log: Any, launch: Any = None) -> None:
        """``log(message)`` reports whether the window opened; ``launch`` as for :class:`LiveViewer`."""
        self._log, self._launch = log, launch
        self.viewer: LiveViewer | None = None
        self.refused = False

    def use_terrain(self, terrain: TerrainInstance) -> None:
        """Show ``terrain`` (open or reopen the window unless it already shows it)."""
        if self.refused:
            return
        if self.viewer is not None:
            if self.viewer.terrain_key == (terrain.name, terrain.seed) or not self.viewer.is_running():
                return
            self.viewer.close()
        self.viewer, message = open_viewer(terrain, self._launch)
        self.refused = self.viewer is None
        self._log(message)

    def show(self, qpos: np.ndarray, sim_time: float) -> None:
        """:meth:`LiveViewer.show` when a window is open."""
        if self.viewer is not None:
            self.viewer.show(qpos, sim_time)

    def close(self) -> None:
        if self.viewer is not None:
            self.viewer.close()
            self.viewer = None


class ViewedController:
    """A controller wrapper that shows the simulator's state before each call, paced at realtime.

    Used by ``fly-g1 episode --viewer``: ``act`` mirrors ``sim``'s state into the viewer, then sleeps until
    the wall clock reaches the sim time (50 Hz policy calls play at their real speed)."""

    def __init__(self, controller: Any, sim: Any, viewer: LiveViewer) -> None:
        self.controller, self.sim, self.viewer = controller, sim, viewer
        self._t0: float | None = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self.controller, name)

    def reset(self) -> None:
        self._t0 = None
        self.controller.reset()

    def act(self, obs: Any) -> Any:
        if self._t0 is None:
            self._t0 = time.monotonic() - self.sim.time
        delay = self._t0 + self.sim.time - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        self.viewer.show(self.sim.data.qpos, self.sim.time, force=True)
        return self.controller.act(obs)
