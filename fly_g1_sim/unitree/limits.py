"""The bridge's limits and gains from the robot model and config/robot.yaml (one source of truth)."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from fly_g1_sim.interface import targets_from_action15
from fly_g1_sim.joints import SDK_JOINT_NAMES
from fly_g1_sim.robot import build_model, robot_params
from fly_g1_sim.unitree.safety import SafetySettings


@functools.lru_cache(maxsize=1)
def joint_limits() -> tuple[np.ndarray, np.ndarray]:
    """(low, high) (29,) [rad], SDK order: the robot model's joint ranges (the MJCF's, as the URDF's)."""
    model, _ = build_model(None)
    jr = model.jnt_range[[model.joint(n).id for n in SDK_JOINT_NAMES]].copy()
    return jr[:, 0], jr[:, 1]


def spawn_pose() -> np.ndarray:
    """(29,) [rad] the targets a reset holds until a policy answers (zero action)."""
    return targets_from_action15(np.zeros(15))


def bridge_settings(cfg: dict[str, Any]) -> SafetySettings:
    """:class:`SafetySettings` from unitree_bridge's parameters ``cfg`` (config/unitree.yaml)."""
    prm = robot_params()
    low, high = joint_limits()
    for key in ("rate", "ramp_time", "state_timeout", "kp_cap_scale", "kd_cap_scale", "damping_kd_scale"):
        if not float(cfg[key]) > 0:
            raise ValueError(f"parameter {key} must be > 0, got {cfg[key]}")
    if float(cfg["target_fault_margin"]) < 0:
        raise ValueError(f"parameter target_fault_margin must be >= 0, got {cfg['target_fault_margin']}")
    if int(cfg["stale_periods"]) < 1:
        raise ValueError(f"parameter stale_periods must be >= 1, got {cfg['stale_periods']}")
    if not 0 < float(cfg["tilt_limit"]) < np.pi / 2:
        raise ValueError(f"parameter tilt_limit must be in (0, pi/2) rad, got {cfg['tilt_limit']}")
    return SafetySettings(
        state_timeout=float(cfg["state_timeout"]),
        stale_after=int(cfg["stale_periods"]) / prm.policy_hz,
        ramp_time=float(cfg["ramp_time"]),
        tilt_limit=float(cfg["tilt_limit"]),
        q_low=low,
        q_high=high,
        margin=float(cfg["target_fault_margin"]),
        kp=prm.kp.copy(),
        kd=prm.kd.copy(),
        kp_cap=prm.kp * float(cfg["kp_cap_scale"]),
        kd_cap=prm.kd * float(cfg["kd_cap_scale"]),
        damping_kd=prm.kd * float(cfg["damping_kd_scale"]),
        spawn_q=spawn_pose(),
        lockstep=bool(cfg["lockstep"]),
    )
