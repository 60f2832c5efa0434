"""The strict simulated G1's handling of a LowCmd: what the real robot would reject, and the PD law.

:func:`check_lowcmd` rejects (one reason per command, checked in this order):

* ``crc``: the crc field is not Unitree's CRC-32 of the command (the robot ignores such commands);
* ``mode_machine``: not the robot's (its LowState's) mode_machine;
* ``mode``: a motor mode other than 0 (disable) and 1 (enable);
* ``nan``: a NaN or inf in q, dq, tau, kp or kd of any slot;
* ``disabled_driven``: a disabled motor (mode 0) with non-zero tau, kp or kd, or an enabled slot 29-34
  (the G1 has no motor there).

An accepted command gives every body motor (slot i = SDK joint i) the torque
``tau + kp (q* - q) + kd (dq* - dq)`` (zero while disabled), clipped to the joint's effort limit, at every
physics substep: MuJoCo's affine actuator with ``gain = kp``, ``bias = (tau + kd dq*, -kp, -kd)`` and
``ctrl = q*`` (:func:`pd_terms`), the servo law of the contract extended by the feed-forward terms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fly_g1_sim.runner import Simulator
from fly_g1_sim.unitree.crc import lowcmd_crc
from fly_g1_sim.unitree.layout import NUM_BODY, LowCmdFields

REJECTIONS = ("malformed", "crc", "mode_machine", "mode", "nan", "disabled_driven")
"""The reasons of a rejection: bytes that are not a LowCmd (the node), then :func:`check_lowcmd`'s in
the order checked."""


def check_lowcmd(cmd: LowCmdFields, mode_machine: int) -> tuple[str, str] | None:
    """(reason, detail) why the robot would reject ``cmd``, or None when it would apply it."""
    want = lowcmd_crc(cmd)
    if int(cmd.crc) != want:
        return "crc", f"crc 0x{int(cmd.crc):08x}, the command's CRC-32 is 0x{want:08x}"
    if int(cmd.mode_machine) != int(mode_machine):
        return "mode_machine", f"mode_machine {cmd.mode_machine}, the robot's is {mode_machine}"
    bad = np.flatnonzero((cmd.mode != 0) & (cmd.mode != 1))
    if bad.size:
        return "mode", f"motor {int(bad[0])} mode {int(cmd.mode[bad[0]])} (0 disable, 1 enable)"
    values = np.stack([cmd.q, cmd.dq, cmd.tau, cmd.kp, cmd.kd])
    if not np.all(np.isfinite(values)):
        slot = int(np.flatnonzero(~np.all(np.isfinite(values), axis=0))[0])
        return "nan", f"motor {slot} has NaN or inf"
    off = cmd.mode == 0
    driven = off & ((cmd.tau != 0) | (cmd.kp != 0) | (cmd.kd != 0))
    if np.any(driven):
        slot = int(np.flatnonzero(driven)[0])
        return "disabled_driven", f"motor {slot} is disabled (mode 0) but has tau/kp/kd"
    if np.any(cmd.mode[NUM_BODY:] == 1):
        slot = NUM_BODY + int(np.flatnonzero(cmd.mode[NUM_BODY:] == 1)[0])
        return "disabled_driven", f"slot {slot} enabled: the G1 has no motor there"
    return None


@dataclass(frozen=True)
class PdTerms:
    """The affine actuator of each body motor, (29,) float64:
    force = gain ctrl + bias0 - kp q - kd dq (MuJoCo's bias1 = -kp, bias2 = -kd)."""

    ctrl: np.ndarray
    gain: np.ndarray
    bias0: np.ndarray
    kd: np.ndarray

    @property
    def kp(self) -> np.ndarray:
        return self.gain


def pd_terms(cmd: LowCmdFields) -> PdTerms:
    """The body motors' PD law from an accepted command (disabled motors: all zero)."""
    on = cmd.mode[:NUM_BODY] == 1
    f = {
        n: np.where(on, getattr(cmd, n)[:NUM_BODY].astype(np.float64), 0.0)
        for n in ("q", "dq", "tau", "kp", "kd")
    }
    return PdTerms(ctrl=f["q"], gain=f["kp"], bias0=f["tau"] + f["kd"] * f["dq"], kd=f["kd"])


def apply_pd(sim: Simulator, terms: PdTerms) -> np.ndarray:
    """Set the simulator's servos to ``terms`` (times the episode's motor strength, as
    :meth:`~fly_g1_sim.runner.Simulator.set_gains` scales kp and kd); returns ctrl, the targets that
    :meth:`~fly_g1_sim.runner.Simulator.step` holds."""
    sim.set_gains(terms.gain, terms.kd)
    set_feedforward(sim, terms.bias0)
    return terms.ctrl


def set_feedforward(sim: Simulator, bias0: np.ndarray) -> None:
    """The affine actuators' constant term: tau + kd dq* (29,) [N m], times the episode's motor strength."""
    sim.model.actuator_biasprm[:, 0] = bias0 * sim.perturbation.motor_strength


def clear_feedforward(sim: Simulator) -> None:
    """Zero the feed-forward bias (the contract's servo law: bias0 = 0), e.g. at a reset."""
    sim.model.actuator_biasprm[:, 0] = 0.0


@dataclass(frozen=True)
class Hoist:
    """A simulated hoist (elastic band), as unitree_mujoco's: a spring-damper pulling a body (the torso)
    toward ``anchor``, so a robot in damping hangs instead of falling."""

    stiffness: float
    """[N/m]"""
    damping: float
    """[N s/m]"""

    def force(self, anchor: np.ndarray, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """(3,) world force [N] on the body at position ``pos`` [m], velocity ``vel`` [m/s]."""
        return self.stiffness * (np.asarray(anchor) - pos) - self.damping * np.asarray(vel)
