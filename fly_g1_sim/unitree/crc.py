"""Unitree's CRC-32 of a LowCmd: polynomial 0x04C11DB7, initial value 0xFFFFFFFF, no reflection, no final
XOR, over the command packed as its C struct (:mod:`fly_g1_sim.unitree.layout`), every 32-bit word but the
last (the crc field itself), each word taken most significant bit first.

Feeding a little-endian word MSB first is the same as feeding its bytes in big-endian order to the
bytewise MSB-first CRC (CRC-32/MPEG-2). That CRC is computed here with ``zlib.crc32`` (the reflected
CRC-32 of the same polynomial): bit-reversing every input byte, and the 32-bit result, turns one into the
other; zlib's initial and final inversion cancel against the 0xFFFFFFFF start with one XOR.
"""

from __future__ import annotations

import zlib

import numpy as np

from fly_g1_sim.unitree.layout import LOWCMD_SIZE, LowCmdFields, pack

_BITREV8 = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))


def _bitrev32(x: int) -> int:
    return int(f"{x:032b}"[::-1], 2)


def crc32_mpeg2(data: bytes) -> int:
    """CRC-32/MPEG-2 of ``data`` (bytes MSB first; poly 0x04C11DB7, init 0xFFFFFFFF, no reflection, no
    final XOR)."""
    return _bitrev32(zlib.crc32(bytes(data).translate(_BITREV8)) ^ 0xFFFFFFFF)


def crc32_words(words: np.ndarray) -> int:
    """Unitree's CRC-32 over 32-bit ``words`` (any integer array), each MSB first."""
    return crc32_mpeg2(np.asarray(words, dtype=np.uint32).astype(">u4").tobytes())


def struct_crc(packed: bytes) -> int:
    """The CRC of a packed struct: every little-endian 32-bit word but the last."""
    if len(packed) % 4:
        raise ValueError(f"a packed struct is whole 32-bit words, got {len(packed)} bytes")
    return crc32_words(np.frombuffer(packed, dtype="<u4")[:-1])


def lowcmd_crc(cmd: LowCmdFields) -> int:
    """The crc a LowCmd must carry (its own crc field does not enter)."""
    packed = pack(cmd)
    assert len(packed) == LOWCMD_SIZE
    return struct_crc(packed)
