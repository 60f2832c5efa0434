"""The study's terrain atlas as its own render: one picture per terrain, from the recorded states.

For every configured terrain present in the study (config order), the intact t_graph episode at the atlas
speed (``config/analysis.yaml: frames.atlas``, 0.5 m/s) and zero yaw is drawn at the atlas time (4 s): the
recorded state nearest to it, on that episode's terrain instance, by :mod:`fly_g1_study.render` (no
re-simulation). Terrains without such a recorded episode are left out and named.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fly_g1_study.analysis import StudyData, analysis_config


def atlas_settings() -> tuple[float, float]:
    """(speed m/s, time s) of the atlas from the analysis config."""
    a = analysis_config().frames.atlas
    return float(a.speed), float(a.time)


def atlas_frames(data: StudyData) -> tuple[list[Any], list[str]]:
    """(frames, missing): one :class:`~fly_g1_study.render.Frame` per terrain with a recorded intact
    t_graph episode at the atlas speed and zero yaw, and the terrains that have none."""
    from fly_g1_sim.terrain import terrain_names
    from fly_g1_study import render
    from fly_g1_study.figures import FigureSkippedError, _display, _nominal_run

    speed, t = atlas_settings()
    frames, missing = [], []
    for terrain in terrain_names():
        try:
            row = _nominal_run(data, terrain, speed)
        except FigureSkippedError:
            missing.append(terrain)
            continue
        arrays = data.episode(row["run_id"])
        frames += render.render_times(terrain, arrays, [t], _display(terrain), speed, row.get("terrain_seed"))
    return frames, missing


def render_atlas(data: StudyData, out: Path) -> tuple[Path, list[Any], list[str]]:
    """Write the atlas grid to ``out`` (.png); returns (path, frames, missing terrains). ValueError when no
    terrain has a recorded episode for it."""
    from fly_g1_study.figures import frame_grid

    frames, missing = atlas_frames(data)
    speed, t = atlas_settings()
    if not frames:
        raise ValueError(f"no recorded intact t_graph episode at {speed} m/s, yaw 0, on any terrain")
    out = Path(out)
    path = frame_grid(frames, out.parent, out.stem, f"Terrain atlas at {t:.2f} s, {speed} m/s, yaw 0", 4)
    return path, frames, missing
