"""The student as a runner :class:`~fly_g1_sim.runner.Controller`: the float64 NumPy core on its params
(any core kind of :mod:`fly_g1_policy.cores`: Params of the graph core, GRUParams of the GRU arm).

Used for rollouts and evaluation during training (no ONNX export per iteration); the NumPy reference and
the exported ONNX agree to ~1e-6 (``fly_g1_policy.checkpoint.numerical_check``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fly_g1_policy.cores import step, zero_state
from fly_g1_sim.interface import targets_from_action15
from fly_g1_sim.runner import ControllerOutput, Observation


class CoreController:
    """The student core on its params: carries (beta, h); zero depth; 15 raw actions -> 29 targets."""

    name = "t_graph"

    def __init__(self, params: Any) -> None:
        self.params = params
        self.reset()

    def reset(self) -> None:
        self.beta, self.h = zero_state(self.params)

    def raw_action(self, p: np.ndarray) -> np.ndarray:
        """Advance the state on p (82,) and return the raw action (15,)."""
        a, self.beta, self.h, _ = step(self.params, p, None, self.beta, self.h)
        return a

    def act(self, obs: Observation) -> ControllerOutput:
        a = self.raw_action(obs.p)
        return ControllerOutput(raw_action=a, targets=targets_from_action15(a))
