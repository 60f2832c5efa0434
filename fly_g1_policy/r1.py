"""The privileged reference R1 (``models/r1.onnx``) as a :class:`fly_g1_sim.runner.Controller`.

Input: the walker observation (:class:`fly_g1_policy.reference.WalkerObservation`, 100 entries, gait clock
included) followed by the height scan (:class:`fly_g1_policy.height_scan.HeightScan`, 187 entries) taken
from the privileged pelvis pose and terrain query of the :class:`~fly_g1_sim.runner.Observation`. Output:
29 raw actions, SDK order; targets = q0 + 0.25 a with the arms held (the study's 15 leg+waist joints act).
The network (the pretrained walker's MLP with the height columns added) is trained by
:mod:`fly_g1_policy.rl`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fly_g1_policy.height_scan import HeightScan
from fly_g1_policy.reference import WalkerObservation, onnx_session
from fly_g1_sim.episode import roll_pitch_yaw
from fly_g1_sim.interface import targets_from_action29
from fly_g1_sim.runner import ControllerOutput, Observation
from fly_g1_sim.typed_config import load

GAIT_PERIOD_KEY = "gait_period_s"
"""ONNX metadata key of an R1 export: the period (s) of the walker clock it was trained with."""


class R1ModelError(RuntimeError):
    """The R1 checkpoint is missing or does not fit the configured inputs."""


def r1_inputs(walker: WalkerObservation, scan: HeightScan, obs: Observation) -> np.ndarray:
    """(100 + 187,) float32 R1 input for ``obs``; needs the privileged base pose and ground query."""
    if not np.all(np.isfinite(obs.base_pos)):
        raise R1ModelError("R1 needs the privileged base pose (headless runner or sim odometry)")
    _, _, yaw = roll_pitch_yaw(obs.base_quat)
    return np.concatenate([walker.vector(obs), scan.sample(obs.base_pos, yaw, obs.ground_height)])


class R1Walker:
    """R1 from its ONNX checkpoint (one intra-op thread); state: the walker's clock and previous action."""

    name = "r1"

    def __init__(self, checkpoint: str | Path, config_name: str = "r1") -> None:
        path = Path(checkpoint)
        if not path.is_file():
            raise R1ModelError(f"R1 checkpoint not found: {path} (train it: python -m fly_g1_policy.rl)")
        cfg = load(config_name)
        self.session = onnx_session(path, int(cfg.intra_op_threads))
        self._input = cfg.model.input
        self._output = cfg.model.output
        self.metadata = dict(self.session.get_modelmeta().custom_metadata_map)
        period = self.metadata.get(GAIT_PERIOD_KEY)
        self.walker = WalkerObservation(gait_period_s=None if period is None else float(period))
        """The clock runs at the period the checkpoint was trained with (its metadata; older exports:
        reference.yaml's)."""
        self.scan = HeightScan(config_name)
        expected = self.session.get_inputs()[0].shape[-1]
        if self.walker.size + self.scan.size != expected:
            raise R1ModelError(
                f"{path} expects {expected} inputs; the config gives {self.walker.size} + {self.scan.size}"
            )

    privileged = True
    """Needs the base pose and the terrain (policy_node then also subscribes odometry and episode events)."""

    @property
    def phase(self) -> np.ndarray:
        """(2,) the walker clock's (left, right) phase, rad (phase sync re-sets it in place)."""
        return self.walker.phase

    @property
    def prev_action(self) -> np.ndarray:
        return self.walker.prev_action

    def reset(self) -> None:
        self.walker.reset()

    def act(self, obs: Observation) -> ControllerOutput:
        x = r1_inputs(self.walker, self.scan, obs)
        a = self.session.run([self._output], {self._input: x[None, :]})[0][0].astype(np.float64)
        self.walker.advance(a)
        return ControllerOutput(raw_action=a, targets=targets_from_action29(a, self.walker.action_scale))
