"""The one record format of a study, shared by both back ends and the analysis.

A run row (``results.jsonl``) has :data:`ROW_FIELDS`; an episode file ``episodes/<run_id>.npz`` has the
arrays of :data:`ARRAY_FIELDS` (state arrays have steps + 1 rows, spawn first; call arrays have steps rows)
plus, for t_graph runs, :data:`CORE_FIELDS`. Probe lines (``probes.jsonl``): ``{"run_id", "step", "kinds",
"delta"}`` with delta[i] = ||pi(I_i(xi)) - pi(xi)||_inf over the 15 raw actions.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROW_FIELDS = (
    "run_id",  # e.g. "t_graph-intact-flat-0.5-+0.00"
    "controller",  # t_graph | reference
    "intervention",  # intact | reset (bags also: live_reset | substitution, see bag_episode)
    "terrain",
    "terrain_seed",
    "speed",  # m/s
    "yaw_offset",  # rad
    "success",
    "terminated",
    "termination_type",  # "" | height | orientation | domain
    "termination_time",  # s, null when not terminated
    "steps",  # policy calls executed
    "forward_displacement",  # m
    "lateral_displacement",  # m
    "velocity_rmse",  # E_v, m/s
    "required_displacement",  # m
    "cost_of_transport",  # sum |tau qdot| dt / (m g dx), dimensionless (null if dx <= 0)
    "action_smoothness",  # mean over calls of ||q*_t - q*_{t-1}||^2 / 15 over the policy joints, rad^2
    "yaw_drift",  # rad, final yaw minus initial yaw
    "backend",  # headless | ros
    "wall_s",
)
ARRAY_FIELDS = (
    "time",  # (S+1,) s
    "base_pos",  # (S+1, 3) m, world
    "base_quat",  # (S+1, 4) w x y z
    "base_lin_vel",  # (S+1, 3) m/s, world
    "base_ang_vel",  # (S+1, 3) rad/s, body
    "q",  # (S+1, 29) rad, SDK order
    "qd",  # (S+1, 29) rad/s
    "height_above_ground",  # (S+1,) m
    "observation",  # (S, 82) p
    "raw_action",  # (S, 15 | 29)
    "targets",  # (S, 29) rad
    "actuator_force",  # (S, 29) N m at the end of each call
)
CORE_FIELDS = (
    "z",  # (S, 128) descending bottleneck
    "class_means",  # (S, 3) means of h' over DN, IN, MN (the GRU arm: (S, 1), its one class)
    "group_means",  # (S, 37) means of h' over the visualisation groups
)


class RecordError(RuntimeError):
    """A study directory or record that is missing, truncated or malformed (message names the file)."""


TORN_SUFFIX = ".torn"
"""A torn last line of ``X.jsonl`` is moved to ``X.jsonl.torn`` (appended, one fragment a line)."""


def append_jsonl(path: Path, row: dict[str, Any]) -> None:
    """Append one JSON line and fsync (a killed study keeps every finished line). A file whose last line
    lacks its newline (a torn or unterminated line) gets one first, so the new row is a line of its own."""
    lead = ""
    if path.exists() and path.stat().st_size > 0:
        with path.open("rb") as f:
            f.seek(-1, os.SEEK_END)
            lead = "" if f.read(1) == b"\n" else "\n"
    with path.open("a") as f:
        f.write(lead + json.dumps(row, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _warn(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


def _set_torn_line_aside(path: Path, start: int, fragment: bytes) -> Path:
    """Append ``fragment`` (the bytes of ``path`` from offset ``start``) to ``<path>.torn``, fsync it, then
    cut ``path`` at ``start``: the fragment is kept before it leaves the file."""
    aside = path.with_name(path.name + TORN_SUFFIX)
    with aside.open("ab") as f:
        f.write(fragment + b"\n")
        f.flush()
        os.fsync(f.fileno())
    with path.open("r+b") as f:
        f.truncate(start)
        f.flush()
        os.fsync(f.fileno())
    return aside


def read_jsonl(path: Path, repair: bool = False, require: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """Every row of the JSON-lines record ``path`` ([] if missing): the one reader of a study's and a
    sweep's ``results.jsonl`` and ``probes.jsonl`` (resume, analyze, report, digest, compare).

    A torn last line (no newline at its end and not JSON: a write cut short by a crash) is not a row: it
    is left out with a warning, and with ``repair`` (a resuming study, the only writer) moved to
    ``<path>.torn`` and cut from ``path``, so its run has no row and is redone. A complete last row
    without its newline gets one with ``repair``. Any other line that is not a JSON object, or a row
    lacking a key of ``require``, is a RecordError naming the file and line; the file is left as it is.
    """
    if not path.exists():
        return []
    data = path.read_bytes()
    rows: list[dict[str, Any]] = []
    start = 0
    number = 0
    while start < len(data):
        end = data.find(b"\n", start)
        terminated = end >= 0
        stop = end if terminated else len(data)
        raw = data[start:stop]
        number += 1
        if raw.strip():
            try:
                row = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                if terminated:
                    raise RecordError(
                        f"{path}: line {number} is not JSON ({exc}); nothing was changed: "
                        "remove or fix that line"
                    ) from exc
                if repair:
                    aside = _set_torn_line_aside(path, start, raw)
                    _warn(
                        f"{path}: torn last line {number} ({len(raw)} bytes, no newline) moved to "
                        f"{aside}; its run is redone"
                    )
                else:
                    _warn(f"{path}: torn last line {number} ({len(raw)} bytes, no newline) left out")
                break
            if not isinstance(row, dict):
                raise RecordError(f"{path}: line {number} is not a JSON object ({type(row).__name__})")
            missing = [k for k in require if k not in row]
            if missing:
                raise RecordError(f"{path}: line {number} lacks {missing}")
            rows.append(row)
            if not terminated and repair:
                with path.open("ab") as f:
                    f.write(b"\n")
                    f.flush()
                    os.fsync(f.fileno())
        start = stop + 1
    return rows


def resume_rows(out: Path) -> list[dict[str, Any]]:
    """The rows of ``out/results.jsonl`` for a resuming study or sweep, after setting a torn last line of
    ``results.jsonl`` and of ``probes.jsonl`` aside (:func:`read_jsonl` with ``repair``)."""
    read_jsonl(out / "probes.jsonl", repair=True, require=("run_id",))
    return read_jsonl(out / "results.jsonl", repair=True, require=("run_id",))


def drop_partial_probes(out: Path, redo: set[str]) -> None:
    """Remove the ``probes.jsonl`` lines of the runs in ``redo`` (left by a run killed before its row was
    written; both back ends write a run's probe lines before its row). Atomic: temp file + rename."""
    path = out / "probes.jsonl"
    lines = read_jsonl(path)
    keep = [p for p in lines if p["run_id"] not in redo]
    if len(keep) != len(lines):
        tmp = path.with_suffix(".tmp")
        tmp.write_text("".join(json.dumps(p, sort_keys=True) + "\n" for p in keep))
        tmp.replace(path)


def save_episode(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write an episode's arrays as an uncompressed ``.npz`` (atomic: temp file + rename). Deflate
    shrinks these float64 arrays by only about a fifth at 20 times the write time, so they are stored."""
    missing = [k for k in ARRAY_FIELDS if k not in arrays]
    if missing:
        raise RecordError(f"episode {path.name} lacks arrays {missing}")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def load_episode(path: Path) -> dict[str, np.ndarray]:
    """Read an episode file; RecordError naming it when missing or malformed."""
    try:
        with np.load(path) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError as exc:
        raise RecordError(f"episode record not found: {path}") from exc
    except (OSError, ValueError) as exc:
        raise RecordError(f"episode record {path} is unreadable: {exc}") from exc
    missing = [k for k in ARRAY_FIELDS if k not in arrays]
    if missing:
        raise RecordError(f"episode record {path} lacks arrays {missing}")
    return arrays


def run_id(controller: str, intervention: str, terrain: str, speed: float, yaw: float) -> str:
    """Stable id of a planned run, used as file name."""
    return f"{controller}-{intervention}-{terrain}-{speed:.1f}-{yaw:+.2f}"
