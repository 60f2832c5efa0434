"""The accepted range of every input the nodes take, and the checks that apply them (no ROS imports).

The bounds live in ``config/robot.yaml`` (section ``input_ranges``, next to the deployment contract);
:func:`input_ranges` loads them into the typed :class:`InputRanges`. A check either returns the value or
raises :class:`MessageError` whose text names the field, the value and the range, numbers printed short
(``%.3g``), e.g. ``linear.x = 100 m/s outside [-2, 2] m/s``. :class:`InputCounters` counts, per input,
what a node received, rejected and (where the transport reports it) lost. See docs/input_ranges.md.
"""

from __future__ import annotations

import functools
import json
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from fly_g1_sim.config import ConfigError
from fly_g1_sim.typed_config import load

UNTIL_CLEARED = -1
"""Substitute ``calls`` value meaning "until cleared" (outside the numeric range by design)."""


class MessageError(ValueError):
    """A message that cannot be used; the text says why (for throttled logs and counters)."""


def short(value: float) -> str:
    """``value`` printed short (``%.3g``): 1e+300, 100, 0.5, nan."""
    return f"{float(value):.3g}"


@dataclass(frozen=True)
class Range:
    """Closed interval [low, high] of one scalar input, in ``unit`` (empty for counts)."""

    low: float
    high: float
    unit: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low <= self.high):
            raise ConfigError(f"input range [{self.low}, {self.high}] must be finite with low <= high")

    def contains(self, value: float) -> bool:
        """Whether ``value`` is finite and within [low, high]."""
        return math.isfinite(value) and self.low <= value <= self.high

    def text(self) -> str:
        """``[low, high] unit`` with short numbers."""
        return f"[{short(self.low)}, {short(self.high)}]" + (f" {self.unit}" if self.unit else "")

    def problem(self, name: str, value: float) -> str:
        """The rejection text for ``name = value`` (which is outside the range)."""
        unit = f" {self.unit}" if self.unit else ""
        return f"{name} = {short(value)}{unit} outside {self.text()}"


def check(name: str, value: float, rng: Range) -> float:
    """``value`` (as float) if it lies in ``rng``; else MessageError naming ``name``, the value, the range."""
    v = float(value)
    if not rng.contains(v):
        raise MessageError(rng.problem(name, v))
    return v


def check_int(name: str, value: int, rng: Range) -> int:
    """``value`` if it is an integer in ``rng``; else MessageError (counts: steps, calls)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise MessageError(f"{name} must be an integer, got {value!r}")
    if not rng.low <= int(value) <= rng.high:
        raise MessageError(f"{name} = {int(value)} outside [{int(rng.low)}, {int(rng.high)}]")
    return int(value)


def check_array(name: str, values: np.ndarray, rng: Range, labels: Sequence[str] | None = None) -> np.ndarray:
    """``values`` if every entry lies in ``rng``; else MessageError naming the first bad entry
    (``name[label]`` with ``labels``, else ``name[i]``)."""
    arr = np.asarray(values, dtype=np.float64)
    bad = np.flatnonzero(~(np.isfinite(arr) & (arr >= rng.low) & (arr <= rng.high)))
    if bad.size:
        i = int(bad[0])
        label = labels[i] if labels is not None else str(i)
        raise MessageError(rng.problem(f"{name}[{label}]", float(arr.flat[i])))
    return arr


def check_unit_quaternion(name: str, quat: np.ndarray, tolerance: float) -> np.ndarray:
    """``quat`` if it is finite with | |q|^2 - 1 | <= ``tolerance``; else MessageError."""
    q = np.asarray(quat, dtype=np.float64)
    if not np.all(np.isfinite(q)):
        raise MessageError(f"{name} contains NaN or inf")
    n2 = float(np.dot(q, q))
    if not abs(n2 - 1.0) <= tolerance:
        raise MessageError(
            f"{name} is not a unit quaternion (|q|^2 = {short(n2)}, accepted [{short(1 - tolerance)}, "
            f"{short(1 + tolerance)}])"
        )
    return q


@dataclass(frozen=True)
class InputRanges:
    """Every declared input range (``config/robot.yaml`` ``input_ranges``); units in each Range."""

    cmd_linear_x: Range
    cmd_linear_y: Range
    cmd_angular_z: Range
    target_margin: float  # rad accepted beyond each joint's range
    kp: Range
    kd: Range
    joint_position: Range
    joint_velocity: Range
    gyro: Range
    quaternion_norm_tolerance: float
    odom_position: Range
    reset_speed: Range
    reset_yaw_offset: Range
    step_steps: Range
    substitute_calls: Range
    parameters: dict[str, Range] = field(default_factory=dict)
    """Numeric node parameters by name (``input_ranges.parameters``; units in docs/input_ranges.md)."""


def _range(section: object, key: str, unit: str, where: str) -> Range:
    try:
        low, high = section[key] if isinstance(section, dict) else getattr(section, key)
    except (TypeError, ValueError):
        raise ConfigError(f"robot.yaml input_ranges.{where}.{key} must be [low, high]") from None
    return Range(float(low), float(high), unit)


@functools.cache
def input_ranges(config_name: str = "robot") -> InputRanges:
    """The typed ``input_ranges`` section of ``config/<config_name>.yaml`` (cached)."""
    cfg = load(config_name).input_ranges
    cmd, tg, js, imu = cfg.cmd_vel, cfg.joint_targets, cfg.joint_state, cfg.imu
    odom, reset, step, sub = cfg.odometry, cfg.reset, cfg.step_simulation, cfg.substitute
    return InputRanges(
        cmd_linear_x=_range(cmd, "linear_x", "m/s", "cmd_vel"),
        cmd_linear_y=_range(cmd, "linear_y", "m/s", "cmd_vel"),
        cmd_angular_z=_range(cmd, "angular_z", "rad/s", "cmd_vel"),
        target_margin=float(tg.position_margin),
        kp=_range(tg, "kp", "N m/rad", "joint_targets"),
        kd=_range(tg, "kd", "N m s/rad", "joint_targets"),
        joint_position=_range(js, "position", "rad", "joint_state"),
        joint_velocity=_range(js, "velocity", "rad/s", "joint_state"),
        gyro=_range(imu, "angular_velocity", "rad/s", "imu"),
        quaternion_norm_tolerance=float(imu.quaternion_norm_tolerance),
        odom_position=_range(odom, "position", "m", "odometry"),
        reset_speed=_range(reset, "speed", "m/s", "reset"),
        reset_yaw_offset=_range(reset, "yaw_offset", "rad", "reset"),
        step_steps=_range(step, "steps", "", "step_simulation"),
        substitute_calls=_range(sub, "calls", "", "substitute"),
        parameters={name: _range(cfg.parameters, name, "", "parameters") for name in cfg.parameters},
    )


def check_command(linear_x: float, linear_y: float, angular_z: float, ranges: InputRanges) -> np.ndarray:
    """The policy command (vx [m/s], vy [m/s], yaw rate [rad/s]) of a /cmd_vel Twist, range-checked."""
    return np.array(
        [
            check("linear.x", linear_x, ranges.cmd_linear_x),
            check("linear.y", linear_y, ranges.cmd_linear_y),
            check("angular.z", angular_z, ranges.cmd_angular_z),
        ]
    )


def check_substitute_calls(calls: int, ranges: InputRanges) -> int:
    """A Substitute ``calls``: -1 (until cleared) or an integer in the declared range."""
    if not isinstance(calls, bool) and isinstance(calls, (int, np.integer)) and int(calls) == UNTIL_CLEARED:
        return UNTIL_CLEARED
    try:
        return check_int("calls", calls, ranges.substitute_calls)
    except MessageError as exc:
        raise MessageError(f"{exc} (or -1 = until cleared)") from None


@dataclass
class _Count:
    received: int = 0
    rejected: int = 0
    lost: int = 0


@dataclass
class InputCounters:
    """Per-input counts of a node (thread-safe): messages or requests received, rejected, and lost in
    transport (reported by the middleware's message-lost event where it supports it)."""

    _counts: dict[str, _Count] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def _get(self, name: str) -> _Count:
        return self._counts.setdefault(name, _Count())

    def declare(self, *names: str) -> None:
        """List inputs with zero counts (so the figures show every input, used or not)."""
        with self._lock:
            for name in names:
                self._get(name)

    def received(self, name: str) -> None:
        with self._lock:
            self._get(name).received += 1

    def rejected(self, name: str) -> int:
        """Count a rejection of an input already counted as received; returns the rejections so far."""
        with self._lock:
            c = self._get(name)
            c.rejected += 1
            return c.rejected

    def lost(self, name: str, total: int) -> None:
        """Set the transport's cumulative lost count of ``name``."""
        with self._lock:
            self._get(name).lost = int(total)

    def get(self, name: str) -> tuple[int, int, int]:
        """(received, rejected, lost) of ``name``."""
        with self._lock:
            c = self._counts.get(name, _Count())
            return c.received, c.rejected, c.lost

    def total_rejected(self) -> int:
        with self._lock:
            return sum(c.rejected for c in self._counts.values())

    def as_dict(self) -> dict[str, dict[str, int]]:
        with self._lock:
            return {
                k: {"received": c.received, "rejected": c.rejected, "lost": c.lost}
                for k, c in self._counts.items()
            }

    def to_json(self) -> str:
        """JSON of :meth:`as_dict` (the ``~/input_stats`` answer)."""
        return json.dumps(self.as_dict(), sort_keys=True)

    def line(self) -> str:
        """One log line: ``name received/rejected[/lost]`` per input."""
        parts = []
        for name, c in sorted(self.as_dict().items()):
            lost = f", lost {c['lost']}" if c["lost"] else ""
            parts.append(f"{name} {c['received']} received, {c['rejected']} rejected{lost}")
        return "; ".join(parts)
