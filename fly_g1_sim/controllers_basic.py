"""Trivial controllers for tests and benchmarks."""

from __future__ import annotations

import numpy as np

from fly_g1_sim import joints
from fly_g1_sim.interface import targets_from_action15
from fly_g1_sim.runner import ControllerOutput, Observation


class HoldController:
    """Zero raw action every call: the targets are the exported default pose (eq. S-target15 with a = 0)."""

    name = "hold"

    def __init__(self) -> None:
        self._raw = np.zeros(joints.NUM_POLICY_JOINTS)
        self._targets = targets_from_action15(self._raw)

    def reset(self) -> None:
        """Stateless."""

    def act(self, obs: Observation) -> ControllerOutput:
        return ControllerOutput(raw_action=self._raw, targets=self._targets)
