"""sha256 digest of a study's records: every episode's arrays and every result and probe line.

Two studies of the same runs agree exactly when their records are bit-identical. Lines are compared
without their wall-clock fields (:data:`WALL_KEYS`), which differ from run to run.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from fly_g1_study.records import read_jsonl

WALL_KEYS = ("wall_s", "policy_s", "probe_s", "io_s", "elapsed_s", "started", "finished")


def _clean(obj: object) -> object:
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in sorted(obj.items()) if k not in WALL_KEYS}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    return obj


def digest_lines(path: Path) -> str:
    """Digest of a JSON-lines file, each line without its wall-clock fields, in run-id order (read by
    :func:`fly_g1_study.records.read_jsonl`: a torn last line is left out with a warning, a bad line
    elsewhere is a RecordError naming it)."""
    h = hashlib.sha256()
    lines = read_jsonl(path)
    for row in sorted(lines, key=lambda r: json.dumps(_clean(r), sort_keys=True)):
        h.update(json.dumps(_clean(row), sort_keys=True).encode())
    return h.hexdigest()


def digest_episodes(folder: Path) -> str:
    """Digest of every ``episodes/*.npz``: file name, array names, dtypes, shapes and bytes."""
    h = hashlib.sha256()
    for f in sorted(folder.glob("*.npz")):
        h.update(f.name.encode())
        with np.load(f, allow_pickle=False) as z:
            for k in sorted(z.files):
                a = z[k]
                h.update(f"{k}:{a.dtype}:{a.shape}".encode())
                h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def study_digests(study: Path) -> dict[str, str]:
    """{part: sha256 hex} of ``study``'s ``episodes`` and each ``*.jsonl``, plus ``all`` over the parts."""
    parts = {"episodes": digest_episodes(study / "episodes")}
    for f in sorted(study.glob("*.jsonl")):
        parts[f.name] = digest_lines(f)
    parts["all"] = hashlib.sha256("".join(parts[k] for k in sorted(parts)).encode()).hexdigest()
    return parts
