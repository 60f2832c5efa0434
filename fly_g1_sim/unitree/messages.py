"""unitree_hg messages <-> the project's quantities, duck-typed (the message classes come from the caller,
so this module imports no ROS package).

* A LowState carries float32 values; :func:`read_lowstate` widens them to float64 exactly, so what the
  policy sees through the bridge is the simulator's reading rounded once to float32 (nothing else).
* :func:`build_lowcmd` lays :class:`~fly_g1_sim.unitree.safety.MotorTargets` into the 35 slots (0-28 the
  body in SDK order, enabled; 29-34 disabled and zero), ``mode_pr`` 0, ``mode_machine`` as the robot's
  LowState says, and the CRC.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fly_g1_sim.interface import SensorReading
from fly_g1_sim.unitree.crc import lowcmd_crc
from fly_g1_sim.unitree.layout import NUM_BODY, NUM_MOTORS, LowCmdFields
from fly_g1_sim.unitree.safety import MotorTargets

LOCKSTEP_TAG = 0
"""Index in LowCmd.reserve that carries, in lockstep simulation only, the LowState tick a command answers
(the robot and unitree_mujoco ignore reserve; it is part of the CRC)."""


@dataclass(frozen=True)
class LowStateReading:
    """What a LowState says, float64 (each value exactly its float32)."""

    tick: int
    mode_machine: int
    reading: SensorReading
    accel: np.ndarray
    """(3,) specific force [m/s^2]."""
    tau_est: np.ndarray
    """(29,) estimated joint torques [N m]."""


def read_lowstate(msg: Any) -> LowStateReading:
    """The body slots (0-28) and IMU of a unitree_hg/LowState."""
    ms = msg.motor_state
    q = np.array([ms[i].q for i in range(NUM_BODY)], dtype=np.float64)
    dq = np.array([ms[i].dq for i in range(NUM_BODY)], dtype=np.float64)
    tau = np.array([ms[i].tau_est for i in range(NUM_BODY)], dtype=np.float64)
    imu = msg.imu_state
    reading = SensorReading(
        quat_wxyz=np.asarray(imu.quaternion, dtype=np.float64).copy(),
        gyro_body=np.asarray(imu.gyroscope, dtype=np.float64).copy(),
        q_sdk=q,
        qd_sdk=dq,
    )
    return LowStateReading(
        int(msg.tick),
        int(msg.mode_machine),
        reading,
        np.asarray(imu.accelerometer, dtype=np.float64).copy(),
        tau,
    )


def fill_lowstate(
    msg: Any,
    tick: int,
    mode_machine: int,
    reading: SensorReading,
    accel: np.ndarray,
    tau_est: np.ndarray,
    rpy: tuple[float, float, float],
) -> None:
    """Write a simulated robot's state into a unitree_hg/LowState (body motors mode 1, slots 29-34 zero)."""
    msg.tick = int(tick) & 0xFFFFFFFF
    msg.mode_pr = 0
    msg.mode_machine = int(mode_machine)
    imu = msg.imu_state
    imu.quaternion = np.asarray(reading.quat_wxyz, dtype=np.float32)
    imu.gyroscope = np.asarray(reading.gyro_body, dtype=np.float32)
    imu.accelerometer = np.asarray(accel, dtype=np.float32)
    imu.rpy = np.asarray(rpy, dtype=np.float32)
    q, dq, tau = (np.asarray(a, dtype=np.float32) for a in (reading.q_sdk, reading.qd_sdk, tau_est))
    for i in range(NUM_BODY):
        m = msg.motor_state[i]
        m.mode = 1
        m.q, m.dq, m.tau_est = float(q[i]), float(dq[i]), float(tau[i])


def build_lowcmd(targets: MotorTargets | None, mode_machine: int, tag: int = 0) -> LowCmdFields:
    """The LowCmd for ``targets`` (None: every slot disabled), with its CRC; ``tag`` goes to
    reserve[LOCKSTEP_TAG]."""
    cmd = LowCmdFields(mode_pr=0, mode_machine=int(mode_machine))
    if targets is not None:
        cmd.mode[:NUM_BODY] = 1
        for name in ("q", "dq", "tau", "kp", "kd"):
            getattr(cmd, name)[:NUM_BODY] = getattr(targets, name)
    cmd.reserve[LOCKSTEP_TAG] = int(tag) & 0xFFFFFFFF
    cmd.crc = lowcmd_crc(cmd)
    return cmd


def fill_lowcmd(msg: Any, cmd: LowCmdFields) -> None:
    """Write ``cmd`` into a unitree_hg/LowCmd."""
    msg.mode_pr, msg.mode_machine = int(cmd.mode_pr), int(cmd.mode_machine)
    cols = [getattr(cmd, n).tolist() for n in ("mode", "q", "dq", "tau", "kp", "kd", "motor_reserve")]
    for i in range(NUM_MOTORS):
        m = msg.motor_cmd[i]
        m.mode, m.q, m.dq, m.tau, m.kp, m.kd, m.reserve = (c[i] for c in cols)
    msg.reserve = np.asarray(cmd.reserve, dtype=np.uint32)
    msg.crc = int(cmd.crc)


def lowcmd_fields(msg: Any) -> LowCmdFields:
    """A unitree_hg/LowCmd as arrays (float32, as on the wire)."""
    mc = msg.motor_cmd
    cmd = LowCmdFields(mode_pr=int(msg.mode_pr), mode_machine=int(msg.mode_machine), crc=int(msg.crc))
    cmd.mode[:] = [m.mode for m in mc]
    for name in ("q", "dq", "tau", "kp", "kd"):
        getattr(cmd, name)[:] = [getattr(m, name) for m in mc]
    cmd.motor_reserve[:] = [m.reserve for m in mc]
    cmd.reserve[:] = np.asarray(msg.reserve, dtype=np.uint32)
    return cmd
