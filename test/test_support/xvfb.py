"""A virtual X display for window tests: Xvfb (Debian's ``xvfb``, requirements-apt.txt) with its framebuffer
in a file, read back as an RGB screenshot; unix socket only (``-nolisten tcp``)."""

from __future__ import annotations

import random
import shutil
import struct
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from test_support.processes import ProcessGroup, Started

SCREEN = (800, 600)
"""(width, height) of the virtual screen, pixels."""


@dataclass
class VirtualDisplay:
    display: str
    """The DISPLAY value, e.g. ``:123``."""
    fb_file: Path
    process: Started

    def screenshot(self) -> np.ndarray:
        """(height, width, 3) uint8 RGB of the whole screen now."""
        return read_xwd(self.fb_file.read_bytes())


def read_xwd(raw: bytes) -> np.ndarray:
    """(height, width, 3) uint8 RGB of an XWD image in ZPixmap format with 32 bits per pixel (as Xvfb's
    ``-fbdir`` file at depth 24 is)."""
    h = struct.unpack(">25I", raw[:100])
    header_size, width, height, bits_per_pixel, bytes_per_line, ncolors = (
        h[0],
        h[4],
        h[5],
        h[11],
        h[12],
        h[19],
    )
    byte_order, red_mask = h[7], h[14]
    if bits_per_pixel != 32:
        raise ValueError(f"XWD with {bits_per_pixel} bits per pixel is not handled")
    start = header_size + 12 * ncolors
    px = np.frombuffer(raw, np.uint8, count=bytes_per_line * height, offset=start).reshape(
        height, bytes_per_line
    )
    px = px[:, : 4 * width].reshape(height, width, 4)
    if byte_order == 0:  # LSBFirst: bytes B, G, R, X for masks 0xff0000, 0xff00, 0xff
        order = [2, 1, 0] if red_mask == 0xFF0000 else [0, 1, 2]
    else:
        order = [1, 2, 3] if red_mask == 0xFF0000 else [3, 2, 1]
    return np.ascontiguousarray(px[..., order])


def start_xvfb(
    procs: ProcessGroup, fb_dir: Path, env: dict[str, str], timeout: float = 15.0
) -> VirtualDisplay:
    """Start Xvfb on a free display; raises RuntimeError (with the reason) when it cannot start."""
    exe = shutil.which("Xvfb")
    if exe is None:
        raise RuntimeError("Xvfb is not installed (Debian package xvfb, requirements-apt.txt)")
    for _ in range(20):
        n = random.randint(100, 899)
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            break
    else:
        raise RuntimeError("no free X display number found")
    fb_dir.mkdir(parents=True, exist_ok=True)
    w, h = SCREEN
    item = procs.start(
        [exe, f":{n}", "-screen", "0", f"{w}x{h}x24", "-fbdir", str(fb_dir), "-nolisten", "tcp"], env
    )
    fb_file = fb_dir / "Xvfb_screen0"
    socket = Path(f"/tmp/.X11-unix/X{n}")
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if item.proc.poll() is not None:
            raise RuntimeError(f"Xvfb exited: {item.output()[-2000:]}")
        if socket.exists() and fb_file.exists():
            return VirtualDisplay(f":{n}", fb_file, item)
        time.sleep(0.1)
    procs.stop(item)
    raise RuntimeError(f"Xvfb did not start within {timeout} s: {item.output()[-2000:]}")


def robot_in_centre(img: np.ndarray, min_fraction: float = 0.02) -> tuple[bool, str]:
    """Whether the centre of the window on ``img`` (the bounding box of the non-black pixels; the root
    window is black) shows something other than the scene's background: at least ``min_fraction`` of the
    pixels of the central fifth differ (sum |dRGB| > 60) from the window's most common colour."""
    lit = img.astype(np.int32).sum(axis=2) > 0
    if not lit.any():
        return False, "the screen is black: no window was drawn"
    ys, xs = np.nonzero(lit)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    win = img[y0:y1, x0:x1].astype(np.int32)
    colours, counts = np.unique(win.reshape(-1, 3), axis=0, return_counts=True)
    background = colours[np.argmax(counts)]
    hh, ww = win.shape[:2]
    centre = win[2 * hh // 5 : 3 * hh // 5, 2 * ww // 5 : 3 * ww // 5]
    differ = np.abs(centre - background).sum(axis=2) > 60
    frac = float(differ.mean())
    return (
        frac >= min_fraction,
        f"window {ww}x{hh} at ({x0}, {y0}), background {background.tolist()}, "
        f"{frac:.3f} of the centre differs",
    )
