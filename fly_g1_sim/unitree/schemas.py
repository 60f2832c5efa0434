"""Schema of ``config/unitree.yaml`` (registered in :data:`fly_g1_sim.schemas.CONFIG_SCHEMAS`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class BridgeParams:
    """unitree_bridge parameters (Hz, s, rad as in the YAML comments)."""

    lowstate_topic: str
    lowcmd_topic: str
    tick_period: float
    rate: float
    stale_periods: int
    state_timeout: float
    ramp_time: float
    tilt_limit: float
    target_fault_margin: float
    damping_kd_scale: float
    kp_cap_scale: float
    kd_cap_scale: float
    peer_wait: float
    peer_check_period: float
    shutdown_damping: float
    wait_for_subscriber: str
    subscriber_settle: float
    lockstep: bool
    frame_id: str
    error_throttle: float


@dataclass(frozen=True)
class BridgeNode:
    ros__parameters: BridgeParams


@dataclass(frozen=True)
class UnitreeSimParams:
    """unitree_sim_node parameters."""

    mode: Literal["realtime", "lockstep"]
    lowstate_topic: str
    lowcmd_topic: str
    terrain: str
    speed: float
    yaw_offset: float
    seed: int
    hoist: bool
    hoist_body: str
    hoist_stiffness: float
    hoist_damping: float
    mode_machine: int
    wait_for_bridge: float
    lockstep_timeout: float
    max_steps: int
    end_on_termination: bool
    exit_when_done: bool
    publish_odometry: bool
    lowcmd_depth: int
    stats_period: float
    error_throttle: float


@dataclass(frozen=True)
class UnitreeSimNode:
    ros__parameters: UnitreeSimParams


@dataclass(frozen=True)
class UnitreeConfig:
    """``config/unitree.yaml``."""

    unitree_bridge: BridgeNode
    unitree_sim_node: UnitreeSimNode
