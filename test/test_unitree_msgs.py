"""The built unitree_hg messages carry the field list of Unitree's definitions (issue 34), field for field."""

from __future__ import annotations

import pytest
from unitree_hg import msg  # built by scripts/bootstrap.sh (interfaces/unitree_hg)

EXPECTED = {
    "MotorCmd": {
        "mode": "uint8", "q": "float", "dq": "float", "tau": "float", "kp": "float", "kd": "float",
        "reserve": "uint32",
    },
    "LowCmd": {
        "mode_pr": "uint8", "mode_machine": "uint8", "motor_cmd": "unitree_hg/MotorCmd[35]",
        "reserve": "uint32[4]", "crc": "uint32",
    },
    "IMUState": {
        "quaternion": "float[4]", "gyroscope": "float[3]", "accelerometer": "float[3]", "rpy": "float[3]",
        "temperature": "int16",
    },
    "MotorState": {
        "mode": "uint8", "q": "float", "dq": "float", "ddq": "float", "tau_est": "float",
        "temperature": "int16[2]", "vol": "float", "sensor": "uint32[2]", "motorstate": "uint32",
        "reserve": "uint32[4]",
    },
    "LowState": {
        "version": "uint32[2]", "mode_pr": "uint8", "mode_machine": "uint8", "tick": "uint32",
        "imu_state": "unitree_hg/IMUState", "motor_state": "unitree_hg/MotorState[35]",
        "wireless_remote": "uint8[40]", "reserve": "uint32[4]", "crc": "uint32",
    },
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_fields_in_order(name):
    fields = getattr(msg, name).get_fields_and_field_types()
    assert list(fields.items()) == list(EXPECTED[name].items())
