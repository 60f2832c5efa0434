"""rosbag2 ``metadata.yaml`` (version 9): build from counts, write atomically, load and validate.

Shapes: ``topics`` maps a topic name to ``TopicInfo``; ``files`` is a list of ``FileInfo`` (one per MCAP
file, in recording order). Times are integer nanoseconds (log time = receive time, as in rosbag2).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from fly_g1_sim.bag import METADATA_FILE, SERIALIZATION, STORAGE_ID, BagError

VERSION = 9


@dataclass
class TopicInfo:
    """One recorded topic: ``pkg/msg/Name`` type, offered QoS profiles (rosbag2 dicts), message count."""

    name: str
    type: str
    qos: list[dict[str, Any]] = field(default_factory=list)
    count: int = 0


@dataclass
class FileInfo:
    """One storage file: relative path, first/last log time [ns], message count."""

    path: str
    start_ns: int = 0
    end_ns: int = 0
    count: int = 0

    def add(self, t_ns: int, n: int = 1) -> None:
        self.start_ns = t_ns if self.count == 0 else min(self.start_ns, t_ns)
        self.end_ns = t_ns if self.count == 0 else max(self.end_ns, t_ns)
        self.count += n


def build(
    topics: dict[str, TopicInfo],
    files: list[FileInfo],
    custom_data: dict[str, str] | None = None,
) -> dict[str, Any]:
    """The ``metadata.yaml`` mapping for these topics and files."""
    used = [f for f in files if f.count]
    start = min((f.start_ns for f in used), default=0)
    end = max((f.end_ns for f in used), default=0)
    return {
        "rosbag2_bagfile_information": {
            "version": VERSION,
            "storage_identifier": STORAGE_ID,
            "duration": {"nanoseconds": end - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": sum(f.count for f in files),
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": SERIALIZATION,
                        "offered_qos_profiles": t.qos,
                        "type_description_hash": "",
                    },
                    "message_count": t.count,
                }
                for t in topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [f.path for f in files],
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                    "duration": {"nanoseconds": f.end_ns - f.start_ns},
                    "message_count": f.count,
                }
                for f in files
            ],
            "custom_data": dict(custom_data) if custom_data else None,
            "ros_distro": "jazzy",
        }
    }


def dump(data: dict[str, Any]) -> str:
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False)


def write(bag_dir: Path, data: dict[str, Any]) -> None:
    """Write ``bag_dir/metadata.yaml`` atomically (temp file + fsync + rename): never half a file."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(dump(data))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise BagError(f"bag '{bag_dir}': cannot write {METADATA_FILE}: {exc.strerror or exc}") from exc


def load(bag_dir: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a bag; BagError naming the bag if it is unusable."""
    path = Path(bag_dir) / METADATA_FILE
    if not path.is_file():
        raise BagError(f"bag '{bag_dir}': no {METADATA_FILE} (not a rosbag2 bag directory)")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise BagError(f"bag '{bag_dir}': {METADATA_FILE} is not valid YAML ({exc})") from None
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"bag '{bag_dir}': {METADATA_FILE} has no rosbag2_bagfile_information mapping")
    for key in ("version", "storage_identifier", "relative_file_paths", "topics_with_message_count"):
        if key not in info:
            raise BagError(f"bag '{bag_dir}': {METADATA_FILE} lacks '{key}'")
    if info["storage_identifier"] != STORAGE_ID:
        raise BagError(
            f"bag '{bag_dir}': storage '{info['storage_identifier']}' is not supported (only {STORAGE_ID})"
        )
    if not isinstance(info["version"], int) or info["version"] > VERSION:
        raise BagError(
            f"bag '{bag_dir}': metadata version {info['version']!r} is not supported (<= {VERSION})"
        )
    return info
