"""The unitree_bridge's safety state machine, without ROS and without a clock (every call gets ``now`` [s]).

Modes and transitions (every one is recorded as a :class:`Transition`, the node logs and publishes it)::

    WAIT ──(LowState tick advancing)──────────────────────────────> DAMPING
    DAMPING ──(operator: start, state live, not tilted)───────────> RAMP
    RAMP ──(ramp_time elapsed)────────────────────────────────────> POLICY
    RAMP | POLICY ──(tilt beyond tilt_limit | bad targets)────────> DAMPING
    POLICY ──(no targets for stale_after s)───────────────────────> DAMPING
    any but WAIT ──(operator: stop | Ctrl-C | LowState lost)──────> DAMPING

* WAIT sends nothing. DAMPING sends kp = 0, kd = damping_kd on the 29 body motors (the robot sags slowly
  into the hoist). RAMP moves the targets linearly from the measured pose at the start call to the spawn pose
  over ``ramp_time`` with the contract gains. POLICY sends the latest policy targets; entering it without
  fresh targets holds the spawn pose for up to ``stale_after`` s.
* Targets are checked when they arrive: NaN/inf, or a position outside the joint limits widened by
  ``margin``, is a fault (DAMPING when in POLICY; rejected otherwise). Valid targets are clamped to the
  joint limits and the gains to ``kp_cap`` / ``kd_cap``.
* ``lockstep`` (simulation only: the strict simulated G1 in lockstep, which spawns at the pose and waits
  for each command) goes WAIT -> POLICY at the first LowState, with no ramp; staleness and LowState loss
  are not timed (the simulator waits), tilt, bad targets and stop still drop to DAMPING.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from fly_g1_sim.episode import roll_pitch_yaw


class Mode(Enum):
    WAIT = "wait"
    DAMPING = "damping"
    RAMP = "ramp"
    POLICY = "policy"


@dataclass(frozen=True)
class Transition:
    """A mode change at ``time`` [s] (the same mode twice: a fault noted while damping)."""

    time: float
    source: Mode
    target: Mode
    reason: str

    def text(self) -> str:
        return f"{self.source.value} -> {self.target.value}: {self.reason}"


@dataclass(frozen=True)
class SafetySettings:
    """Limits and gains of the state machine; arrays (29,) in SDK order."""

    state_timeout: float
    """[s] LowState tick not advancing this long: lost."""
    stale_after: float
    """[s] POLICY without targets this long: damping."""
    ramp_time: float
    """[s] duration of the ramp to the spawn pose."""
    tilt_limit: float
    """[rad] |roll| or |pitch| beyond this: damping."""
    q_low: np.ndarray
    q_high: np.ndarray
    """Joint limits [rad] (targets are clamped to them)."""
    margin: float
    """[rad] beyond the limits by more than this: a fault, not a clamp."""
    kp: np.ndarray
    kd: np.ndarray
    """Contract gains: the ramp's and the policy's when it sends none."""
    kp_cap: np.ndarray
    kd_cap: np.ndarray
    damping_kd: np.ndarray
    spawn_q: np.ndarray
    """[rad] the ramp's end pose and the hold of an early POLICY."""
    lockstep: bool = False


@dataclass(frozen=True)
class MotorTargets:
    """What the 29 body motors get: q [rad], dq [rad/s], tau [N m], kp, kd (each (29,) float64)."""

    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    kp: np.ndarray
    kd: np.ndarray


class SafetyCore:
    """See the module rules. ``transitions`` collects every transition until :meth:`drain`."""

    def __init__(self, settings: SafetySettings) -> None:
        self.s = settings
        self.mode = Mode.WAIT
        self.transitions: list[Transition] = []
        self.live = False
        self.last_tick: int | None = None
        self.last_advance = 0.0
        self.q_meas: np.ndarray | None = None
        self.mode_machine = 0
        self.tick = 0
        self.targets = MotorTargets(*self._hold())
        self.targets_time = -np.inf
        self.ramp_from: np.ndarray | None = None
        self.ramp_start = 0.0
        self.faults = 0
        self.tilt = 0.0
        """[rad] max(|roll|, |pitch|) of the latest LowState."""

    # ------------------------------------------------------------------ helpers
    def _hold(self) -> tuple[np.ndarray, ...]:
        z = np.zeros_like(self.s.spawn_q)
        return self.s.spawn_q.copy(), z, z.copy(), self.s.kp.copy(), self.s.kd.copy()

    def _go(self, now: float, target: Mode, reason: str) -> None:
        self.transitions.append(Transition(float(now), self.mode, target, reason))
        self.mode = target

    def _fault(self, now: float, reason: str) -> None:
        self.faults += 1
        if self.mode in (Mode.RAMP, Mode.POLICY):
            self._go(now, Mode.DAMPING, reason)

    def drain(self) -> list[Transition]:
        """The transitions since the last call."""
        out, self.transitions = self.transitions, []
        return out

    # ------------------------------------------------------------------ inputs
    def on_state(
        self, now: float, tick: int, q: np.ndarray, quat_wxyz: np.ndarray, mode_machine: int
    ) -> None:
        """A LowState: its tick, the 29 measured positions [rad], the IMU quaternion (w first)."""
        advancing = self.last_tick is not None and int(tick) != self.last_tick
        self.last_tick, self.tick = int(tick), int(tick)
        self.q_meas = np.asarray(q, dtype=np.float64).copy()
        self.mode_machine = int(mode_machine)
        if advancing or self.s.lockstep:
            self.last_advance = float(now)
            if not self.live:
                self.live = True
                if self.mode is Mode.WAIT:
                    if self.s.lockstep:
                        self.targets_time = float(now)
                        self._go(now, Mode.POLICY, "first LowState (lockstep simulation: no ramp)")
                    else:
                        self._go(now, Mode.DAMPING, f"LowState live (tick {tick} advancing)")
                else:
                    self.transitions.append(
                        Transition(float(now), self.mode, self.mode, "LowState live again")
                    )
        roll, pitch, _ = roll_pitch_yaw(np.asarray(quat_wxyz, dtype=np.float64))
        self.tilt = max(abs(roll), abs(pitch))
        if self.tilted() and self.mode in (Mode.RAMP, Mode.POLICY):
            self._fault(now, f"tilt roll={roll:.3f} pitch={pitch:.3f} rad beyond {self.s.tilt_limit} rad")

    def on_targets(
        self, now: float, q: np.ndarray, kp: np.ndarray | None = None, kd: np.ndarray | None = None
    ) -> str | None:
        """Policy targets (29,) [rad] and optional gains; None when taken, else why they were refused
        (a fault: POLICY drops to DAMPING)."""
        q = np.asarray(q, dtype=np.float64)
        problem = self._target_problem(q, kp, kd)
        if problem is not None:
            self._fault(now, f"bad targets: {problem}")
            return problem
        qc = np.clip(q, self.s.q_low, self.s.q_high)
        kpc = np.minimum(self.s.kp if kp is None else np.asarray(kp, dtype=np.float64), self.s.kp_cap)
        kdc = np.minimum(self.s.kd if kd is None else np.asarray(kd, dtype=np.float64), self.s.kd_cap)
        z = np.zeros_like(qc)
        self.targets = MotorTargets(qc, z, z.copy(), kpc, kdc)
        self.targets_time = float(now)
        return None

    def _target_problem(self, q: np.ndarray, kp, kd) -> str | None:
        if q.shape != self.s.spawn_q.shape:
            return f"need {self.s.spawn_q.size} positions, got shape {q.shape}"
        if not np.all(np.isfinite(q)):
            return "positions contain NaN or inf"
        bad = np.flatnonzero((q < self.s.q_low - self.s.margin) | (q > self.s.q_high + self.s.margin))
        if bad.size:
            i = int(bad[0])
            return (
                f"position[{i}] = {q[i]:.3g} rad outside [{self.s.q_low[i]:.3g}, {self.s.q_high[i]:.3g}] "
                f"+- {self.s.margin} rad"
            )
        for label, g in (("kp", kp), ("kd", kd)):
            if g is None:
                continue
            g = np.asarray(g, dtype=np.float64)
            if g.shape != q.shape or not np.all(np.isfinite(g)) or np.any(g < 0):
                return f"{label} must be {q.size} finite values >= 0"
        return None

    def reject(self, now: float, problem: str) -> None:
        """Targets that could not even be read (wrong names, NaN, bad gains): a fault like bad targets."""
        self._fault(now, f"bad targets: {problem}")

    def start(self, now: float) -> tuple[bool, str]:
        """Operator: ramp from DAMPING to the spawn pose; (accepted, why)."""
        if self.mode is not Mode.DAMPING:
            return False, f"start needs mode damping, mode is {self.mode.value}"
        if not self.live or self.q_meas is None:
            return False, "no live LowState (tick not advancing)"
        if self.tilted():
            return False, f"tilted beyond {self.s.tilt_limit} rad: put the robot upright in the hoist first"
        self.ramp_from = self.q_meas.copy()
        self.ramp_start = float(now)
        self._go(now, Mode.RAMP, f"operator start: ramp to the spawn pose over {self.s.ramp_time} s")
        return True, f"ramping to the spawn pose over {self.s.ramp_time} s, then policy"

    def stop(self, now: float, reason: str) -> tuple[bool, str]:
        """Operator stop or Ctrl-C: DAMPING (from any mode but WAIT)."""
        if self.mode is Mode.WAIT:
            return False, "waiting for a live LowState: nothing is sent"
        if self.mode is not Mode.DAMPING:
            self._go(now, Mode.DAMPING, reason)
        return True, "damping"

    def update(self, now: float) -> None:
        """Timers: LowState loss, ramp end, stale policy."""
        if self.live and not self.s.lockstep and now - self.last_advance > self.s.state_timeout:
            self.live = False
            reason = f"LowState lost (tick {self.last_tick} for {now - self.last_advance:.3f} s)"
            self.faults += 1
            if self.mode is Mode.DAMPING:
                self.transitions.append(Transition(float(now), Mode.DAMPING, Mode.DAMPING, reason))
            else:
                self._go(now, Mode.DAMPING, reason)
        if self.mode is Mode.RAMP and now - self.ramp_start >= self.s.ramp_time - 1e-9:  # 1 ns: rounding
            if now - self.targets_time > self.s.stale_after:
                self.targets = MotorTargets(*self._hold())  # hold the spawn pose until targets come
                self.targets_time = float(now)
            self._go(now, Mode.POLICY, "ramp done")
        if self.mode is Mode.POLICY and not self.s.lockstep and now - self.targets_time > self.s.stale_after:
            self._fault(now, f"stale policy: no targets for {now - self.targets_time:.3f} s")

    def tilted(self) -> bool:
        """Whether the latest LowState's |roll| or |pitch| exceeds tilt_limit."""
        return self.tilt > self.s.tilt_limit

    # ------------------------------------------------------------------ output
    def command(self, now: float) -> MotorTargets | None:
        """What the body motors get now (None in WAIT: send nothing)."""
        if self.mode is Mode.WAIT:
            return None
        if self.mode is Mode.DAMPING:
            z = np.zeros_like(self.s.spawn_q)
            q = self.q_meas.copy() if self.q_meas is not None else z.copy()
            return MotorTargets(q, z, z.copy(), z.copy(), self.s.damping_kd.copy())
        if self.mode is Mode.RAMP:
            a = (
                min(1.0, max(0.0, (now - self.ramp_start) / self.s.ramp_time))
                if self.s.ramp_time > 0
                else 1.0
            )
            q = self.ramp_from + a * (self.s.spawn_q - self.ramp_from)
            z = np.zeros_like(q)
            return MotorTargets(
                q, z, z.copy(), np.minimum(self.s.kp, self.s.kp_cap), np.minimum(self.s.kd, self.s.kd_cap)
            )
        return self.targets
