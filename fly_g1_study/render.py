"""Headless MuJoCo renders of recorded states (no re-simulation): frames, annotated images, videos.

A recorded state (base_pos (3,), base_quat (4,) w x y z, q (29,) SDK order) is written into ``qpos`` of the
contract robot on the recorded terrain (addresses from :class:`fly_g1_sim.robot.ModelIndex`), followed by
``mj_forward``, and drawn by :class:`mujoco.Renderer` with an offscreen OpenGL context. The back end is the
first of ``config/analysis.yaml: frames.backends`` that creates a context (here: ``egl`` = Mesa software
EGL; ``osmesa`` needs libOSMesa). MuJoCo fixes its GL back end at import from ``MUJOCO_GL``; when MuJoCo was
imported without it, the chosen back end's context class is installed into ``mujoco``'s renderer.

Videos: ``.gif`` via Pillow; ``.mp4`` needs an ffmpeg writer (imageio-ffmpeg or PyAV), which the pinned
environment lacks: :class:`RenderUnavailableError` says so.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fly_g1_study.analysis import analysis_config


class RenderUnavailableError(RuntimeError):
    """Headless rendering (or the requested video format) is not available on this machine."""


_BACKEND: str | None = None


def ensure_gl(backends: Sequence[str] | None = None) -> str:
    """Select a working headless GL back end (once per process) and return its name."""
    global _BACKEND
    if _BACKEND is not None:
        return _BACKEND
    backends = list(backends or analysis_config().frames.backends)
    if "mujoco" not in sys.modules and not os.environ.get("MUJOCO_GL"):
        os.environ["MUJOCO_GL"] = backends[0]
    import mujoco  # noqa: F401
    from mujoco.rendering.classic import gl_context

    errors = []
    for name in backends:
        try:
            cls = importlib.import_module(f"mujoco.{name}").GLContext
            ctx = cls(16, 16)
            ctx.make_current()
            ctx.free()
        except Exception as exc:  # any import/driver failure means: try the next back end
            errors.append(f"{name}: {type(exc).__name__}: {exc}")
            continue
        gl_context.GLContext = cls
        _BACKEND = name
        return name
    raise RenderUnavailableError("no headless OpenGL back end works here (" + "; ".join(errors) + ")")


@dataclass(frozen=True)
class Frame:
    """One rendered image (H, W, 3) uint8 and the recorded time (s) and position (m) it shows."""

    image: np.ndarray
    time: float
    position: np.ndarray
    caption: str


def state_index(times: np.ndarray, t: float) -> int:
    """Index of the recorded state nearest to time ``t`` (s), clamped to the record."""
    return int(np.clip(np.argmin(np.abs(np.asarray(times) - t)), 0, len(times) - 1))


class StateRenderer:
    """Renders recorded states of the contract robot on one terrain."""

    def __init__(
        self, terrain: str, seed: int | None = None, width: int | None = None, height: int | None = None
    ):
        ensure_gl()
        import mujoco

        from fly_g1_sim.robot import ModelIndex, build_model
        from fly_g1_sim.terrain import make_terrain

        cfg = analysis_config().frames
        self.width = int(width or cfg.width)
        self.height = int(height or cfg.height)
        self.camera_cfg = cfg.camera
        self.model, self.data = build_model(make_terrain(terrain, seed), visual=True)
        self.model.vis.global_.offwidth = max(self.width, self.model.vis.global_.offwidth)
        self.model.vis.global_.offheight = max(self.height, self.model.vis.global_.offheight)
        light = self.model.vis.headlight
        light.ambient[:] = float(cfg.headlight_ambient)
        light.diffuse[:] = float(cfg.headlight_diffuse)
        self.index = ModelIndex.from_model(self.model)
        self.terrain = terrain
        try:
            self.renderer = mujoco.Renderer(self.model, self.height, self.width)
        except Exception as exc:
            raise RenderUnavailableError(f"MuJoCo cannot create an offscreen renderer: {exc}") from exc
        self.camera = mujoco.MjvCamera()
        self._mujoco = mujoco

    def image(self, base_pos: np.ndarray, base_quat: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 image of one state (camera follows the pelvis)."""
        mj, d = self._mujoco, self.data
        b = self.index.base_qpos
        d.qpos[b : b + 3] = base_pos
        d.qpos[b + 3 : b + 7] = base_quat
        d.qpos[self.index.joint_qpos] = q
        d.qvel[:] = 0.0
        mj.mj_forward(self.model, d)
        c = self.camera_cfg
        self.camera.lookat[:] = (base_pos[0], base_pos[1], base_pos[2] - 0.75 + float(c.lookat_height))
        self.camera.distance = float(c.distance)
        self.camera.azimuth = float(c.azimuth)
        self.camera.elevation = float(c.elevation)
        self.renderer.update_scene(d, camera=self.camera)
        return np.asarray(self.renderer.render(), dtype=np.uint8).copy()

    def frame(
        self, arrays: dict[str, np.ndarray], t: float, label: str = "", speed: float | None = None
    ) -> Frame:
        """Annotated frame of the recorded state nearest to ``t`` (s)."""
        k = state_index(arrays["time"], t)
        pos = np.asarray(arrays["base_pos"][k], dtype=np.float64)
        img = self.image(pos, arrays["base_quat"][k], arrays["q"][k])
        time = float(arrays["time"][k])
        parts = [label] if label else []
        parts.append(f"t = {time:.2f} s")
        if speed is not None:
            parts.append(f"command {speed:.1f} m/s")
        parts.append(f"x = {pos[0]:.2f} m, y = {pos[1]:+.2f} m")
        caption = " | ".join(parts)
        return Frame(annotate(img, caption), time, pos, caption)

    def close(self) -> None:
        self.renderer.close()


def annotate(image: np.ndarray, text: str) -> np.ndarray:
    """Draw ``text`` on a dark band at the top of ``image`` (Pillow)."""
    from PIL import Image, ImageDraw

    im = Image.fromarray(image)
    draw = ImageDraw.Draw(im)
    draw.rectangle([0, 0, im.width, 18], fill=(20, 20, 20))
    draw.text((6, 3), text, fill=(255, 255, 255))
    return np.asarray(im)


def render_times(
    terrain: str,
    arrays: dict[str, np.ndarray],
    times: Sequence[float],
    label: str = "",
    speed: float | None = None,
    seed: int | None = None,
) -> list[Frame]:
    """Frames of one recorded episode at ``times`` (s)."""
    r = StateRenderer(terrain, seed)
    try:
        return [r.frame(arrays, t, label, speed) for t in times]
    finally:
        r.close()


def _progress(done: int, total: int, width: int = 40) -> None:
    n = int(width * done / max(total, 1))
    sys.stderr.write(f"\rrendering [{'#' * n}{'.' * (width - n)}] {done}/{total}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def video_writer(path: Path) -> Callable[[list[np.ndarray], float], None]:
    """A writer of frames to ``path`` at ``fps``; RenderUnavailableError if the format is unavailable."""
    suffix = path.suffix.lower()
    if suffix == ".gif":

        def write_gif(frames: list[np.ndarray], fps: float) -> None:
            from PIL import Image

            ims = [Image.fromarray(f) for f in frames]
            ims[0].save(path, save_all=True, append_images=ims[1:], duration=round(1000 / fps), loop=0)

        return write_gif
    if suffix == ".mp4":
        for module in ("imageio_ffmpeg", "av"):
            try:
                importlib.import_module(module)
            except ImportError:
                continue
            return _mp4_writer(path, module)
        raise RenderUnavailableError(
            "MP4 needs imageio-ffmpeg or PyAV and neither is installed (not in requirements.lock); "
            f"write a GIF instead: --video {path.with_suffix('.gif')}"
        )
    raise RenderUnavailableError(f"unknown video format {suffix!r} (use .mp4 or .gif)")


def _mp4_writer(path: Path, module: str) -> Callable[[list[np.ndarray], float], None]:
    def write(frames: list[np.ndarray], fps: float) -> None:
        if module == "av":
            import av

            with av.open(str(path), "w") as out:
                stream = out.add_stream("libx264", rate=round(fps))
                stream.height, stream.width = frames[0].shape[:2]
                stream.pix_fmt = "yuv420p"
                for f in frames:
                    out.mux(stream.encode(av.VideoFrame.from_ndarray(f, format="rgb24")))
                out.mux(stream.encode())
        else:
            import imageio_ffmpeg

            h, w = frames[0].shape[:2]
            gen = imageio_ffmpeg.write_frames(str(path), (w, h), fps=fps)
            gen.send(None)
            for f in frames:
                gen.send(np.ascontiguousarray(f))
            gen.close()

    return write


def render_video(
    terrain: str,
    arrays: dict[str, np.ndarray],
    out: Path,
    speed: float | None = None,
    label: str = "",
    seed: int | None = None,
    progress: bool = True,
) -> Path:
    """Render a whole recorded episode to ``out`` (.gif, or .mp4 with a writer), with a progress bar."""
    out = Path(out)
    write = video_writer(out)  # fail before rendering if the format is unavailable
    cfg = analysis_config().video
    fps = float(cfg.fps)
    times = np.asarray(arrays["time"])
    sample = np.arange(float(times[0]), float(times[-1]) + 1e-9, 1.0 / fps)
    r = StateRenderer(terrain, seed, int(cfg.width), int(cfg.height))
    frames: list[np.ndarray] = []
    try:
        for i, t in enumerate(sample):
            frames.append(r.frame(arrays, float(t), label, speed).image)
            if progress:
                _progress(i + 1, len(sample))
    finally:
        r.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    write(frames, fps)
    return out


_SAFE_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._+-")


def safe_basename(text: str, fallback: str = "episode") -> str:
    """A file name made from recorded text (a run id built from a bag's metadata): every character outside
    ``[A-Za-z0-9._+-]`` (path separators included) becomes ``_`` and leading dots are dropped, so the name
    has no directory part and cannot climb out of the folder it is joined to; ``fallback`` when empty."""
    name = "".join(c if c in _SAFE_CHARS else "_" for c in str(text)).lstrip(".")
    return name or fallback


def default_frame_path(run_id: str, folder: Path | None = None) -> Path:
    """``<folder>/<safe run id>.png``: the default output of ``fly-g1 render`` (``folder``: the working
    folder when None), never outside ``folder`` whatever the recorded names hold."""
    return (Path.cwd() if folder is None else Path(folder)) / f"{safe_basename(run_id)}.png"


def episode_source(data: Any, run_id: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(row, arrays) of ``run_id`` in a :class:`StudyData`; KeyError listing the runs when absent."""
    row = data.find(run_id=run_id)
    if row is None:
        runs = ", ".join(r["run_id"] for r in data.rows[:8])
        raise KeyError(f"no run {run_id!r} (runs: {runs}{', ...' if len(data.rows) > 8 else ''})")
    return row, data.episode(run_id)
