"""The unitree_hg LowCmd as its C struct: 1,004 bytes, natural alignment, padding zeroed.

Byte offsets (little-endian)::

    0     uint8  mode_pr
    1     uint8  mode_machine
    2     2 bytes padding
    4     MotorCmd[35], 28 bytes each: +0 uint8 mode, +1 3 bytes padding, +4 float32 q, +8 dq, +12 tau,
          +16 kp, +20 kd, +24 uint32 reserve
    984   uint32[4] reserve
    1000  uint32 crc

:class:`LowCmdFields` holds one command as arrays (what the bridge builds and the strict simulator
checks); :func:`pack` lays it out as the struct, the input of :func:`fly_g1_sim.unitree.crc.lowcmd_crc`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NUM_MOTORS = 35
"""Motor slots of LowCmd / LowState; the 29 body joints fill slots 0-28 in SDK order."""
NUM_BODY = 29
MOTOR_CMD_SIZE = 28
MOTOR_CMD_OFFSET = 4
RESERVE_OFFSET = MOTOR_CMD_OFFSET + NUM_MOTORS * MOTOR_CMD_SIZE
CRC_OFFSET = RESERVE_OFFSET + 16
LOWCMD_SIZE = CRC_OFFSET + 4

MOTOR_CMD_DTYPE = np.dtype(
    {
        "names": ["mode", "q", "dq", "tau", "kp", "kd", "reserve"],
        "formats": ["u1", "<f4", "<f4", "<f4", "<f4", "<f4", "<u4"],
        "offsets": [0, 4, 8, 12, 16, 20, 24],
        "itemsize": MOTOR_CMD_SIZE,
    }
)
LOWCMD_DTYPE = np.dtype(
    {
        "names": ["mode_pr", "mode_machine", "motor_cmd", "reserve", "crc"],
        "formats": ["u1", "u1", (MOTOR_CMD_DTYPE, (NUM_MOTORS,)), ("<u4", (4,)), "<u4"],
        "offsets": [0, 1, MOTOR_CMD_OFFSET, RESERVE_OFFSET, CRC_OFFSET],
        "itemsize": LOWCMD_SIZE,
    }
)
"""numpy's view of the C struct (explicit offsets; bytes not covered by a field are padding)."""


def _zeros(dtype: str) -> np.ndarray:
    return np.zeros(NUM_MOTORS, dtype=dtype)


@dataclass
class LowCmdFields:
    """One LowCmd as arrays over the 35 motor slots (float fields float32 as on the wire)."""

    mode_pr: int = 0
    mode_machine: int = 0
    mode: np.ndarray = field(default_factory=lambda: _zeros("u1"))
    """(35,) 1 enable, 0 disable."""
    q: np.ndarray = field(default_factory=lambda: _zeros("f4"))
    """(35,) target positions [rad]."""
    dq: np.ndarray = field(default_factory=lambda: _zeros("f4"))
    """(35,) target velocities [rad/s]."""
    tau: np.ndarray = field(default_factory=lambda: _zeros("f4"))
    """(35,) feed-forward torques [N m]."""
    kp: np.ndarray = field(default_factory=lambda: _zeros("f4"))
    """(35,) [N m/rad]."""
    kd: np.ndarray = field(default_factory=lambda: _zeros("f4"))
    """(35,) [N m s/rad]."""
    motor_reserve: np.ndarray = field(default_factory=lambda: _zeros("u4"))
    reserve: np.ndarray = field(default_factory=lambda: np.zeros(4, dtype="u4"))
    crc: int = 0


def pack(cmd: LowCmdFields) -> bytes:
    """The 1,004 bytes of ``cmd`` as the C struct, padding zeroed (crc field included as it stands)."""
    rec = np.zeros((), dtype=LOWCMD_DTYPE)
    rec["mode_pr"] = cmd.mode_pr
    rec["mode_machine"] = cmd.mode_machine
    motors = rec["motor_cmd"]
    for name in ("mode", "q", "dq", "tau", "kp", "kd"):
        motors[name] = getattr(cmd, name)
    motors["reserve"] = cmd.motor_reserve
    rec["reserve"] = cmd.reserve
    rec["crc"] = cmd.crc
    return rec.tobytes()
