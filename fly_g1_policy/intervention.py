"""The study's interventions on T_graph (paper, "State and input interventions"), independent of ROS.

Two interventions act on live policy calls:
    * the motor-state reset: while on, h = 0 before every call (:attr:`TGraph.reset_state_every_call`);
    * one of six substitutions of one call's input ``xi = (p, d, beta, h)``, for the next call only,
      the next N calls, or until cleared (:class:`InterventionSchedule`).

The six substitution kinds (:data:`KINDS`, the names of ``fly_g1_msgs/srv/Substitute``):
    ``depth_neg``         d = -v everywhere (36, 32), v = ``substitution_depth`` (0.5, config/policy.yaml)
    ``depth_pos``         d = +v everywhere
    ``depth_alt``         d = +v / -v alternating in a checkerboard over (row, column): +v where
                          row + column is even. Reading of the paper's "alternating +/-0.5 depth": the
                          probe is one call per recorded state, so alternation per call would repeat
                          depth_pos or depth_neg there; a spatial alternation is a distinct third input,
                          and the same array is used on every call it is applied to.
    ``zero_upstream``     beta = 0 (256,)
    ``zero_motor_state``  h = 0 (n,)
    ``zero_input``        p = 0 (82,): all body-and-command components, command and previous action too.
Depth values live in the normalised depth space the checkpoint reads (its "normalised zero" is 0.0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KINDS: tuple[str, ...] = (
    "depth_neg",
    "depth_pos",
    "depth_alt",
    "zero_upstream",
    "zero_motor_state",
    "zero_input",
)
CLEAR = "clear"
UNTIL_CLEARED = -1
MOTOR_STATE_RESET = "motor_state_reset"
DURATIONS_TEXT = "calls: 1 = next call only, N > 1 = the next N calls, -1 = until cleared"


class InterventionError(ValueError):
    """A request that names an unknown kind or a bad duration; the text lists the valid ones."""


def valid_kinds() -> tuple[str, ...]:
    """Every kind a Substitute request accepts (the six substitutions and ``clear``)."""
    return (*KINDS, CLEAR)


def default_depth_value() -> float:
    """The substitution depth magnitude v of the study (``policy_node.substitution_depth`` in config)."""
    from fly_g1_sim.node_config import node_defaults

    return float(node_defaults("policy", "policy_node")["substitution_depth"])


def validate_request(kind: str, calls: int) -> None:
    """Raise :class:`InterventionError` unless (kind, calls) is a valid Substitute request: a known kind,
    and (except for ``clear``) calls = -1 or within config/robot.yaml input_ranges.substitute.calls."""
    if kind not in valid_kinds():
        raise InterventionError(f"unknown substitution kind '{kind}' (valid: {', '.join(valid_kinds())})")
    if kind == CLEAR:
        return
    from fly_g1_sim.input_ranges import MessageError, check_substitute_calls, input_ranges

    try:
        check_substitute_calls(calls, input_ranges())
    except MessageError as exc:
        raise InterventionError(f"bad duration: {exc} ({DURATIONS_TEXT})") from None


def substitution(kind: str, shapes: dict[str, tuple[int, ...]], depth_value: float) -> dict[str, np.ndarray]:
    """The one-call substitution dict for :meth:`TGraph.step` / :meth:`TGraph.substitute` (float32).

    Args:
        kind: one of :data:`KINDS`.
        shapes: the checkpoint's input shapes (``p``, ``depth``, ``beta``, ``h``; a leading batch 1 is fine).
        depth_value: magnitude v of the depth substitutions (normalised depth units).
    """
    if kind not in KINDS:
        raise InterventionError(f"unknown substitution kind '{kind}' (valid: {', '.join(KINDS)})")
    v = np.float32(depth_value)
    if kind == "depth_neg":
        return {"depth": np.full(shapes["depth"], -v, np.float32)}
    if kind == "depth_pos":
        return {"depth": np.full(shapes["depth"], v, np.float32)}
    if kind == "depth_alt":
        rows, cols = shapes["depth"][-2:]
        parity = np.add.outer(np.arange(rows), np.arange(cols)) % 2
        return {"depth": np.broadcast_to(np.where(parity == 0, v, -v), shapes["depth"]).astype(np.float32)}
    target = {"zero_upstream": "beta", "zero_motor_state": "h", "zero_input": "p"}[kind]
    return {target: np.zeros(shapes[target], np.float32)}


@dataclass(frozen=True)
class Applied:
    """What acts on one policy call: the motor-state reset and at most one substitution kind."""

    motor_state_reset: bool = False
    substitution: str = ""

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the interventions in force (``motor_state_reset`` first), e.g. for events."""
        return ((MOTOR_STATE_RESET,) if self.motor_state_reset else ()) + (
            (self.substitution,) if self.substitution else ()
        )


class InterventionSchedule:
    """What the next policy calls get: the reset flag and a substitution with its remaining calls.

    A new substitution replaces the current one; ``clear`` removes it. Episode resets do not change the
    schedule (an N-call substitution keeps counting calls; the reset flag stays as set).
    """

    def __init__(self) -> None:
        self.motor_state_reset = False
        self.kind = ""
        self.remaining = 0  # calls left for ``kind``; -1 = until cleared

    def set_motor_state_reset(self, on: bool) -> None:
        self.motor_state_reset = bool(on)

    def set_substitution(self, kind: str, calls: int) -> None:
        """Apply a Substitute request; :class:`InterventionError` (and no change) if it is invalid."""
        validate_request(kind, int(calls))
        if kind == CLEAR:
            self.kind, self.remaining = "", 0
        else:
            self.kind, self.remaining = kind, int(calls)

    def upcoming(self) -> Applied:
        """What the next call will get (nothing is consumed)."""
        return Applied(self.motor_state_reset, self.kind)

    def take_call(self) -> Applied:
        """What this call gets; counts the call against an N-call substitution."""
        applied = self.upcoming()
        if self.kind and self.remaining > 0:
            self.remaining -= 1
            if self.remaining == 0:
                self.kind = ""
        return applied

    def describe(self) -> str:
        """Human-readable summary of what is in force for the next calls."""
        parts = [f"motor_state_reset={'on' if self.motor_state_reset else 'off'}"]
        if not self.kind:
            parts.append("substitution=none")
        elif self.remaining == UNTIL_CLEARED:
            parts.append(f"substitution={self.kind} until cleared")
        else:
            parts.append(f"substitution={self.kind} for the next {self.remaining} call(s)")
        return "in force: " + ", ".join(parts)
