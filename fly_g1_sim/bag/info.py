"""``ros2 bag info``: a bag's files, duration, counts per topic, and whether metadata and files agree."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

from fly_g1_sim.bag.reader import Bag, open_bag


def _fmt_time(ns: int) -> str:
    dt = datetime.fromtimestamp(ns / 1e9, tz=UTC)
    return f"{dt:%b %d %Y %H:%M:%S}.{ns % 1_000_000_000:09d} ({ns / 1e9:.9f})"


def _size(nbytes: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if nbytes < 1024 or unit == "GiB":
            return f"{nbytes:.1f} {unit}" if unit != "B" else f"{int(nbytes)} B"
        nbytes /= 1024
    return ""


def describe(bag: Bag) -> tuple[str, list[str]]:
    """(report text, problems) for ``bag`` from a full read of its files."""
    scans = bag.scan()
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    for s in scans:
        for t, n in s.counts.items():
            counts[t] = counts.get(t, 0) + n
        types.update(s.types)
    total = sum(counts.values())
    used = [s for s in scans if s.count]
    start = min((s.start_ns for s in used), default=0)
    end = max((s.end_ns for s in used), default=0)
    size = sum(Path(s.path).stat().st_size for s in scans)
    problems = [f"{Path(s.path).name}: {s.problem}" for s in scans if s.problem]
    if bag.info is not None:
        claimed = bag.metadata_counts()
        for topic in sorted(set(claimed) | set(counts)):
            if claimed.get(topic, 0) != counts.get(topic, 0):
                problems.append(
                    f"metadata.yaml says {claimed.get(topic, 0)} messages on {topic}, files hold "
                    f"{counts.get(topic, 0)}"
                )
    lines = [
        f"Files:             {', '.join(Path(s.path).name for s in scans)}",
        f"Bag size:          {_size(size)}",
        "Storage id:        mcap",
        f"Duration:          {(end - start) / 1e9:.9f}s",
    ]
    if total:
        lines += [f"Start:             {_fmt_time(start)}", f"End:               {_fmt_time(end)}"]
    lines.append(f"Messages:          {total}")
    lines.append(f"Chunks:            {sum(s.chunks for s in scans)}")
    lines.append(f"Finished:          {'yes' if all(s.complete for s in scans) else 'no'}")
    topic_lines = [
        f"Topic: {t} | Type: {types.get(t, '?')} | Count: {counts[t]} | Serialization Format: cdr"
        for t in sorted(counts)
    ]
    lines.append("Topic information: " + ("\n                   ".join(topic_lines) or "(none)"))
    if bag.custom_data:
        lines.append(
            "Custom data:       " + ", ".join(f"{k}={v}" for k, v in sorted(bag.custom_data.items()))
        )
    return "\n".join(lines), problems


def info_text(path: str | Path) -> tuple[str, list[str]]:
    """``describe`` of the bag at ``path`` (BagError if it cannot be opened)."""
    return describe(open_bag(path))
