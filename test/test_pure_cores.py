"""The cores under the nodes import neither rclpy nor a node module (they run and are tested without DDS)."""

from __future__ import annotations

import subprocess
import sys

import pytest

CORES = {
    "fly_g1_sim.lockstep": "",
    "fly_g1_sim.events": "",
    "fly_g1_sim.bag.recorder": "",
    "fly_g1_policy.intervention_events": "",
    "fly_g1_policy.intervention": "m.default_depth_value(); m.validate_request('zero_input', 3)",
}
"""Core module -> calls that run its function-local imports too."""

CHECK = """
import importlib, sys
m = importlib.import_module({module!r})
{calls}
banned = ("rclpy.", "fly_g1_sim.nodes", "fly_g1_policy.nodes")
bad = sorted(n for n in sys.modules if n == "rclpy" or n.startswith(banned))
print(",".join(bad))
"""


@pytest.mark.parametrize("module", sorted(CORES))
def test_core_imports_no_ros_and_no_node_module(module: str) -> None:
    code = CHECK.format(module=module, calls=CORES[module])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "", f"{module} loads {out.strip()}"
