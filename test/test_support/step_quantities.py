"""A :class:`fly_g1_policy.rl.rewards.StepQuantities` of zeros except the given foot fields, for tests of
single reward terms."""

from __future__ import annotations

import numpy as np

from fly_g1_policy.rl.rewards import StepQuantities


def quantities(**feet: np.ndarray) -> StepQuantities:
    z3 = np.zeros(3)
    return StepQuantities(
        v_heading=z3, w_body=z3, gravity_body=z3, command=z3, torques=np.zeros(29), action15=np.zeros(15),
        prev_action15=np.zeros(15), terminated=False, **feet,
    )  # fmt: skip
