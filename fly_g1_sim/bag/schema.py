"""ROS 2 message definitions as rosbag2 stores them in MCAP schemas (encoding ``ros2msg``).

The schema of ``pkg/msg/Name`` is the text of ``share/pkg/msg/Name.msg`` followed, for every type it
depends on (depth first, each once), by a separator line of 80 ``=``, ``MSG: dep_pkg/DepName`` and that
type's .msg text: the form rosbag2, rosbags and Foxglove read. The .msg files are looked up in the ament
index (the venv's ``share/`` for standard types, ``install/fly_g1_msgs/share`` for the project's own).
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

from fly_g1_sim.bag import BagError

SEPARATOR = "=" * 80
PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)
_FIELD = re.compile(r"^\s*([A-Za-z][\w/]*)(?:<=\d+)?(?:\[[^\]]*\])?\s+\w+")
_CONSTANT = re.compile(r"^\s*\S+\s+\w+\s*=")


def normalize_type(type_str: str) -> tuple[str, str]:
    """(package, Name) of ``pkg/msg/Name`` or ``pkg/Name``; BagError for anything else."""
    parts = type_str.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise BagError(f"malformed message type '{type_str}' (expected pkg/msg/Name)")


@functools.cache
def msg_file(package: str, name: str) -> Path:
    """Path of ``share/<package>/msg/<name>.msg`` from the ament index."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        share = Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError):
        raise BagError(f"no message definitions for '{package}/msg/{name}': package not installed") from None
    path = share / "msg" / f"{name}.msg"
    if not path.is_file():
        raise BagError(f"no message definition for '{package}/msg/{name}' ({path} is missing)")
    return path


def dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a .msg text as ``pkg/Name``, in order of appearance, each once."""
    out: list[str] = []
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        m = _FIELD.match(line)
        if m is None or _CONSTANT.match(line):  # constants (`uint8 RESET=0`) are primitives
            continue
        base = m.group(1)
        if base in PRIMITIVES:
            continue
        if "/" not in base:
            base = "std_msgs/Header" if base == "Header" else f"{package}/{base}"
        if base not in out:
            out.append(base)
    return out


@functools.cache
def definition(type_str: str) -> str:
    """The rosbag2 ``ros2msg`` schema text of ``type_str`` including every dependent type."""
    package, name = normalize_type(type_str)
    top = msg_file(package, name).read_text(encoding="utf-8")
    parts = [top.rstrip("\n")]
    seen: set[str] = {f"{package}/{name}"}
    stack = list(reversed(dependencies(top, package)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        dpkg, dname = normalize_type(dep)
        text = msg_file(dpkg, dname).read_text(encoding="utf-8")
        parts.append(f"{SEPARATOR}\nMSG: {dpkg}/{dname}\n{text.rstrip(chr(10))}")
        stack.extend(reversed(dependencies(text, dpkg)))
    return "\n".join(parts) + "\n"
