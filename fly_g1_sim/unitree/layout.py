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


def unpack(packed: bytes) -> LowCmdFields:
    """The inverse of :func:`pack` (padding ignored)."""
    if len(packed) != LOWCMD_SIZE:
        raise ValueError(f"a packed LowCmd is {LOWCMD_SIZE} bytes, got {len(packed)}")
    rec = np.frombuffer(packed, dtype=LOWCMD_DTYPE)[0]
    motors = rec["motor_cmd"]
    return LowCmdFields(
        mode_pr=int(rec["mode_pr"]),
        mode_machine=int(rec["mode_machine"]),
        mode=motors["mode"].astype("u1"),
        q=motors["q"].astype("f4"),
        dq=motors["dq"].astype("f4"),
        tau=motors["tau"].astype("f4"),
        kp=motors["kp"].astype("f4"),
        kd=motors["kd"].astype("f4"),
        motor_reserve=motors["reserve"].astype("u4"),
        reserve=rec["reserve"].astype("u4"),
        crc=int(rec["crc"]),
    )


CDR_HEADER = b"\x00\x01\x00\x00"
"""Encapsulation of a little-endian plain CDR message (what rclpy publishes and a raw subscription gets)."""
CDR_SIZE = LOWCMD_SIZE
"""A serialized LowCmd: the 4-byte header and a 1,000-byte body."""


def to_cdr(cmd: LowCmdFields) -> bytes:
    """The serialized LowCmd (publishable as raw bytes), the same bytes as rclpy's serialization.

    CDR aligns each field to its size from the start of the body and pads nothing at the start of a nested
    struct, so its body is the C struct with the first motor's 3 padding bytes after ``mode`` cut to 1 and
    the 2 bytes after ``mode_machine`` cut to 0: ``mode_pr, mode_machine, mode[0], pad`` and then the struct
    from its offset 8 (motor 0's q) to the end."""
    p = pack(cmd)
    return CDR_HEADER + p[0:2] + p[4:5] + b"\0" + p[8:]


def from_cdr(data: bytes) -> LowCmdFields:
    """The LowCmd in serialized bytes (inverse of :func:`to_cdr`); ValueError for another size or
    encapsulation."""
    data = bytes(data)
    if len(data) < CDR_SIZE or data[:2] != CDR_HEADER[:2]:
        raise ValueError(f"not a little-endian CDR LowCmd: {len(data)} bytes, header {data[:4].hex()}")
    body = data[4:CDR_SIZE]
    return unpack(body[0:2] + b"\0\0" + body[2:3] + b"\0\0\0" + body[4:])
