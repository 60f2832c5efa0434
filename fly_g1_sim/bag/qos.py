"""QoS profiles as rosbag2 (metadata version 9) stores them: plain dicts, plus rclpy conversions.

A profile dict has ``history``, ``depth``, ``reliability``, ``durability``, ``deadline``, ``lifespan``,
``liveliness``, ``liveliness_lease_duration`` ({sec, nsec}) and ``avoid_ros_namespace_conventions``; enum
values are lower-case names (``reliable``, ``transient_local``, ...). ``{sec: 9223372036, nsec: 854775807}``
means infinite, as in rosbag2.
"""

from __future__ import annotations

from typing import Any

import yaml

INFINITE = {"sec": 9223372036, "nsec": 854775807}
_INFINITE_NS = INFINITE["sec"] * 1_000_000_000 + INFINITE["nsec"]


def _duration(ns: int) -> dict[str, int]:
    if ns >= _INFINITE_NS:
        return dict(INFINITE)
    sec, nsec = divmod(max(int(ns), 0), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def profile_to_dict(profile: Any) -> dict[str, Any]:
    """rosbag2 dict of an rclpy ``QoSProfile`` (e.g. a publisher's, from ``get_publishers_info_by_topic``)."""
    return {
        "history": profile.history.name.lower(),
        "depth": int(profile.depth),
        "reliability": profile.reliability.name.lower(),
        "durability": profile.durability.name.lower(),
        "deadline": _duration(profile.deadline.nanoseconds),
        "lifespan": _duration(profile.lifespan.nanoseconds),
        "liveliness": profile.liveliness.name.lower(),
        "liveliness_lease_duration": _duration(profile.liveliness_lease_duration.nanoseconds),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


def profiles_yaml(profiles: list[dict[str, Any]]) -> str:
    """The YAML string rosbag2 puts in an MCAP channel's ``offered_qos_profiles`` metadata."""
    return yaml.safe_dump(profiles, default_flow_style=False, sort_keys=False)


def subscription_qos(profiles: list[dict[str, Any]], depth: int) -> Any:
    """rclpy QoS for recording: reliable / transient-local only if every offered profile is (rosbag2's rule).

    Args:
        profiles: the publishers' profiles (rosbag2 dicts); empty -> reliable, volatile.
        depth: history depth of the recording subscription [messages].
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliable = all(p.get("reliability") != "best_effort" for p in profiles)
    latched = bool(profiles) and all(p.get("durability") == "transient_local" for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def publisher_qos(profiles: list[dict[str, Any]], depth: int) -> Any:
    """rclpy QoS to play a recorded topic back with: the first recorded profile's reliability/durability."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    first = profiles[0] if profiles else {}
    reliable = first.get("reliability", "reliable") != "best_effort"
    latched = first.get("durability") == "transient_local"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


DEFAULT_PROFILE: dict[str, Any] = {
    "history": "keep_last",
    "depth": 10,
    "reliability": "reliable",
    "durability": "volatile",
    "deadline": dict(INFINITE),
    "lifespan": dict(INFINITE),
    "liveliness": "automatic",
    "liveliness_lease_duration": dict(INFINITE),
    "avoid_ros_namespace_conventions": False,
}


def normalize(profile: dict[str, Any]) -> dict[str, Any]:
    """A complete rosbag2 profile dict: missing keys take rosbag2's defaults; unknown keys are an error."""
    unknown = set(profile) - set(DEFAULT_PROFILE)
    if unknown:
        raise ValueError(f"unknown QoS keys {sorted(unknown)}")
    return {key: profile.get(key, default) for key, default in DEFAULT_PROFILE.items()}
