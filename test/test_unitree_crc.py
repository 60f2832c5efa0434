"""unitree_hg LowCmd: its packed C layout (1,004 bytes, field offsets, zeroed padding) and Unitree's
CRC-32 against a bit-by-bit reference written here from the description (poly 0x04C11DB7, init
0xFFFFFFFF, no reflection, no final XOR, 32-bit words MSB first) and against catalogue values."""

from __future__ import annotations

import numpy as np
import pytest

from fly_g1_sim.unitree import crc, layout

POLY = 0x04C11DB7


def reference_crc_words(words) -> int:
    """Bit by bit: for every word, its 32 bits from the most significant; shift the register left and
    XOR the polynomial when the bit shifted out differs from the data bit."""
    reg = 0xFFFFFFFF
    for w in words:
        w = int(w) & 0xFFFFFFFF
        for bit in range(31, -1, -1):
            top = (reg >> 31) & 1
            reg = (reg << 1) & 0xFFFFFFFF
            if top ^ ((w >> bit) & 1):
                reg ^= POLY
    return reg


def reference_crc_bytes(data: bytes) -> int:
    reg = 0xFFFFFFFF
    for byte in data:
        for bit in range(7, -1, -1):
            top = (reg >> 31) & 1
            reg = (reg << 1) & 0xFFFFFFFF
            if top ^ ((byte >> bit) & 1):
                reg ^= POLY
    return reg


def sample_command(seed: int = 3) -> layout.LowCmdFields:
    rng = np.random.default_rng(seed)
    cmd = layout.LowCmdFields(mode_pr=0, mode_machine=5)
    cmd.mode[:29] = 1
    for name in ("q", "dq", "tau", "kp", "kd"):
        getattr(cmd, name)[:29] = rng.normal(size=29).astype(np.float32)
    cmd.crc = 0xDEADBEEF  # must not enter
    return cmd


def test_lowcmd_is_1004_bytes_with_the_c_offsets():
    assert layout.LOWCMD_SIZE == 1004 == layout.LOWCMD_DTYPE.itemsize
    fields = layout.LOWCMD_DTYPE.fields
    assert {k: v[1] for k, v in fields.items()} == {
        "mode_pr": 0, "mode_machine": 1, "motor_cmd": 4, "reserve": 984, "crc": 1000,
    }  # fmt: skip
    m = layout.MOTOR_CMD_DTYPE
    assert m.itemsize == 28
    assert {k: v[1] for k, v in m.fields.items()} == {
        "mode": 0, "q": 4, "dq": 8, "tau": 12, "kp": 16, "kd": 20, "reserve": 24,
    }  # fmt: skip


def test_pack_places_each_field_at_its_offset_and_zeroes_padding():
    import struct

    cmd = layout.LowCmdFields(mode_pr=7, mode_machine=9)
    cmd.mode[34] = 1
    cmd.q[34], cmd.dq[34], cmd.tau[34], cmd.kp[34], cmd.kd[34] = 1.5, -2.0, 3.25, 40.0, 2.5
    cmd.motor_reserve[34] = 0x01020304
    cmd.reserve[:] = [11, 12, 13, 14]
    cmd.crc = 0xA1B2C3D4
    b = layout.pack(cmd)
    assert b[0] == 7 and b[1] == 9 and b[2:4] == b"\0\0"
    base = 4 + 34 * 28
    assert b[base] == 1 and b[base + 1 : base + 4] == b"\0\0\0"
    assert struct.unpack_from("<5fI", b, base + 4) == (1.5, -2.0, 3.25, 40.0, 2.5, 0x01020304)
    assert struct.unpack_from("<4II", b, 984) == (11, 12, 13, 14, 0xA1B2C3D4)
    assert b[4:base] == bytes(base - 4)  # motors 0-33 all zero


def test_bytewise_crc_matches_the_catalogue_check_value():
    # CRC-32/MPEG-2 of "123456789" is 0x0376E6E7 (the CRC catalogue's check value).
    assert crc.crc32_mpeg2(b"123456789") == 0x0376E6E7
    assert reference_crc_bytes(b"123456789") == 0x0376E6E7


@pytest.mark.parametrize("words", [[], [0], [0xFFFFFFFF], [1, 2, 3], list(range(0, 2**32, 2**27 + 12345))])
def test_word_crc_matches_the_bit_by_bit_reference(words):
    assert crc.crc32_words(np.array(words, dtype=np.uint32)) == reference_crc_words(words)


def test_lowcmd_crc_matches_the_reference_over_all_words_but_the_last():
    cmd = sample_command()
    words = np.frombuffer(layout.pack(cmd), dtype="<u4")
    assert words.size == 251
    assert crc.lowcmd_crc(cmd) == reference_crc_words(words[:250])


def test_lowcmd_crc_ignores_its_own_field_and_sees_every_other_bit():
    cmd = sample_command()
    value = crc.lowcmd_crc(cmd)
    cmd.crc = 0
    assert crc.lowcmd_crc(cmd) == value
    cmd.reserve[3] ^= 1  # last word before the crc
    assert crc.lowcmd_crc(cmd) != value
    cmd.reserve[3] ^= 1
    cmd.mode_pr = 1  # first byte
    assert crc.lowcmd_crc(cmd) != value


def test_golden_values():
    """Regression anchors (computed once with reference_crc_words above; the reference still checks)."""
    zero = layout.LowCmdFields()
    assert crc.lowcmd_crc(zero) == reference_crc_words([0] * 250) == GOLDEN_ZERO
    assert crc.lowcmd_crc(sample_command()) == GOLDEN_SAMPLE


GOLDEN_ZERO = 0xFE172F9F
GOLDEN_SAMPLE = 0xA6BBD272


def test_unpack_inverts_pack():
    cmd = sample_command()
    back = layout.unpack(layout.pack(cmd))
    assert layout.pack(back) == layout.pack(cmd)


def test_cdr_bytes_are_rclpys_serialization_and_read_back():
    from rclpy.serialization import deserialize_message, serialize_message
    from unitree_hg.msg import LowCmd

    from fly_g1_sim.unitree import messages

    cmd = sample_command()
    cmd.reserve[:] = [1, 2, 3, 4]
    cmd.motor_reserve[33] = 9
    data = layout.to_cdr(cmd)
    assert len(data) == 1004
    msg = LowCmd()
    messages.fill_lowcmd(msg, cmd)
    theirs = np.frombuffer(bytes(serialize_message(msg))[: len(data)], dtype=np.uint8).copy()
    pads = [4 + 3] + [4 + 28 * i + k for i in range(1, 35) for k in (1, 2, 3)]  # rclpy leaves them unset
    theirs[pads] = 0
    assert theirs.tobytes() == data
    assert layout.pack(messages.lowcmd_fields(deserialize_message(data, LowCmd))) == layout.pack(cmd)
    assert layout.pack(layout.from_cdr(bytes(serialize_message(msg)))) == layout.pack(cmd)
    with pytest.raises(ValueError, match="not a little-endian CDR"):
        layout.from_cdr(b"\x00\x00\x00\x00" + data[4:])
