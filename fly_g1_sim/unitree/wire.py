"""What Unitree's interface does to the numbers of a policy call, as a :class:`~fly_g1_sim.runner.Simulator`:
the headless model of policy_node -> unitree_bridge -> unitree_sim_node.

Through the bridge the policy sees LowState's float32 values (quaternion, gyroscope, joint positions and
velocities, each rounded once from the simulator's float64), and the robot gets LowCmd's float32 values of
the bridge's targets, clamped to the joint limits, and of the gains. :class:`WireSimulator` applies exactly
these roundings and the clamp around the shared simulator, so
``run_episode(..., simulator=WireSimulator(...))`` is the bridged graph's episode, and its difference from
the native graph is only these roundings and the clamp
(test/test_unitree_graph.py checks both).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from fly_g1_sim.perturbation import Sensed
from fly_g1_sim.runner import Simulator
from fly_g1_sim.unitree.limits import joint_limits


def f32(a: np.ndarray) -> np.ndarray:
    """``a`` rounded to float32 and widened back to float64 (exact)."""
    return np.asarray(a, dtype=np.float32).astype(np.float64)


class WireSimulator(Simulator):
    """A Simulator whose sensor reading and servo inputs pass through LowState / LowCmd's float32, and whose
    targets are clamped to the joint limits as the bridge clamps them (``clamp=False``: rounding only)."""

    def __init__(self, *args, clamp: bool = True, **kwargs) -> None:
        self.clamp = clamp
        super().__init__(*args, **kwargs)

    def sensed(self) -> Sensed:
        seen = super().sensed()
        r = seen.reading
        reading = replace(r, quat_wxyz=f32(r.quat_wxyz), gyro_body=f32(r.gyro_body), q_sdk=f32(r.q_sdk),
                          qd_sdk=f32(r.qd_sdk))  # fmt: skip
        return Sensed(reading, seen.base_pos, seen.base_quat)

    def step(self, targets29: np.ndarray) -> None:
        self.set_gains(f32(self.params.kp), f32(self.params.kd))
        if self.clamp:
            targets29 = np.clip(targets29, *joint_limits())
        super().step(f32(targets29))
