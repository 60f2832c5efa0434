"""Schemas of the body side's config files (robot, terrains, protocol and the ROS parameter files of the
sim-side nodes), loaded by :func:`fly_g1_sim.typed_config.load`. Units are those of the YAML comments."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from fly_g1_sim.unitree.schemas import UnitreeConfig

# -- robot.yaml ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RobotModel:
    """Where the MJCF lies and the names the contract reads from it."""

    package: str
    path: str
    pelvis_body: str
    base_joint: str
    imu_site: str
    quat_sensor: str
    gyro_sensor: str
    foot_geom_prefixes: list[str]


@dataclass(frozen=True)
class Contract:
    """The deployment contract: collision filtering, contact parameters, timestep (s) and call rate (Hz)."""

    pelvis_mass_adjustment_kg: float
    integrator: str
    self_collisions: bool
    robot_contype: int
    robot_conaffinity: int
    terrain_contype: int
    terrain_conaffinity: int
    solref: list[float]
    solimp: list[float]
    remove_contact_pairs: bool
    terrain_friction: list[float]
    terrain_priority: int
    timestep: float
    substeps: int
    policy_hz: int


@dataclass(frozen=True)
class Spawn:
    clearance: float
    """m between the lowest foot point and the ground at spawn."""


@dataclass(frozen=True)
class Interface:
    """Observation-action interface scales and clips."""

    action_clip: float
    action_scale: float
    observation_clip: float
    ang_vel_scale: float
    joint_vel_scale: float


@dataclass(frozen=True)
class CmdVelRanges:
    linear_x: list[float]
    linear_y: list[float]
    angular_z: list[float]


@dataclass(frozen=True)
class JointTargetRanges:
    position_margin: float
    kp: list[float]
    kd: list[float]


@dataclass(frozen=True)
class JointStateRanges:
    position: list[float]
    velocity: list[float]


@dataclass(frozen=True)
class ImuRanges:
    angular_velocity: list[float]
    quaternion_norm_tolerance: float


@dataclass(frozen=True)
class OdometryRanges:
    position: list[float]


@dataclass(frozen=True)
class ResetRanges:
    speed: list[float]
    yaw_offset: list[float]


@dataclass(frozen=True)
class StepRanges:
    steps: list[int]


@dataclass(frozen=True)
class SubstituteRanges:
    calls: list[int]


@dataclass(frozen=True)
class InputRangesConfig:
    """Accepted [low, high] range of every input the nodes take (docs/input_ranges.md)."""

    cmd_vel: CmdVelRanges
    joint_targets: JointTargetRanges
    joint_state: JointStateRanges
    imu: ImuRanges
    odometry: OdometryRanges
    reset: ResetRanges
    step_simulation: StepRanges
    substitute: SubstituteRanges
    parameters: dict[str, list[float]]


@dataclass(frozen=True)
class RobotConfig:
    """``config/robot.yaml``: the simulated G1 and the deployment contract (joint lists in SDK order)."""

    model: RobotModel
    contract: Contract
    spawn: Spawn
    kp: list[float]
    kd: list[float]
    tau_max: list[float]
    default_pose: dict[str, float]
    interface: Interface
    input_ranges: InputRangesConfig


# -- terrains.yaml ---------------------------------------------------------------------------------------

TERRAIN_KEYS = {
    "flat": (),
    "slope": ("angle_deg",),
    "stairs": ("step_height", "tread"),
    "blocks": ("height_min", "height_max", "block_size", "half_width", "seed"),
    "heightfield": (
        "height_min", "height_max", "resolution", "x_min", "x_max", "half_width", "base_thickness",
        "floor_z", "seed",
    ),
}  # fmt: skip
"""Per terrain kind, the instance keys it needs (the others must be absent)."""


@dataclass(frozen=True)
class Ground:
    x_min: float
    x_max: float
    half_width: float
    box_depth: float


@dataclass(frozen=True)
class TerrainInstanceConfig:
    """One terrain instance; which keys it holds depends on ``kind`` (:data:`TERRAIN_KEYS`). Heights and
    lengths in m, angles in degrees."""

    kind: Literal["flat", "slope", "stairs", "blocks", "heightfield"]
    angle_deg: float | None = None
    step_height: float | None = None
    tread: float | None = None
    height_min: float | None = None
    height_max: float | None = None
    block_size: float | None = None
    half_width: float | None = None
    resolution: float | None = None
    x_min: float | None = None
    x_max: float | None = None
    base_thickness: float | None = None
    floor_z: float | None = None
    seed: int | None = None

    def check(self) -> None:
        need = TERRAIN_KEYS[self.kind]
        names = [f for f in self.__dataclass_fields__ if f != "kind"]
        missing = [k for k in need if getattr(self, k) is None]
        extra = [k for k in names if k not in need and getattr(self, k) is not None]
        if missing:
            raise ValueError(f"kind {self.kind} needs {missing}")
        if extra:
            raise ValueError(f"kind {self.kind} takes no {extra}")


@dataclass(frozen=True)
class TerrainsConfig:
    """``config/terrains.yaml``: the common layout and the study's terrain instances (config order)."""

    ground: Ground
    corridor_half_width: float
    spawn_xy: list[float]
    feature_start: float
    feature_length: float
    instances: dict[str, TerrainInstanceConfig]


# -- protocol.yaml ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Termination:
    min_height: float
    """m, pelvis height above the ground under it."""
    max_tilt: float
    """rad, |roll| or |pitch|."""


@dataclass(frozen=True)
class ProtocolConfig:
    """``config/protocol.yaml``: the evaluation protocol."""

    speeds: list[float]
    yaw_offsets: list[float]
    duration_s: float
    policy_calls: int
    success_factor: float
    termination: Termination


# -- ROS parameter files of the sim-side nodes ------------------------------------------------------------


@dataclass(frozen=True)
class SimParams:
    """sim_node parameters (seconds for times, m/s and rad for the condition)."""

    mode: Literal["realtime", "lockstep"]
    terrain: str
    speed: float
    yaw_offset: float
    seed: int
    hold_for_policy: bool
    wait_for_policy: float
    resend_period: float
    policy_wait_warn: float
    missed_deadlines_warn: int
    wait_for_subscriber: str
    lockstep_timeout: float
    max_steps: int
    end_on_termination: bool
    exit_when_done: bool
    start_paused: bool
    publish_odometry: bool
    stats_period: float
    publisher_check_period: float
    service_depth: int
    targets_depth: int
    policy_lost_periods: int
    frame_id: str
    error_throttle: float
    publish_tf: bool
    viewer: bool
    push_impulse: float = 0.0
    """N s; this and the following: :class:`fly_g1_sim.perturbation.Perturbation`."""
    push_direction: float = 0.0
    push_time: float = 2.0
    push_duration: float = 0.1
    payload_mass: float = 0.0
    friction_scale: float = 1.0
    motor_strength: float = 1.0
    obs_noise_std: float = 0.0
    obs_latency: int = 0


@dataclass(frozen=True)
class SimNode:
    ros__parameters: SimParams


@dataclass(frozen=True)
class SimConfig:
    """``config/sim.yaml``."""

    sim_node: SimNode


@dataclass(frozen=True)
class RecorderParams:
    """recorder_node parameters (bytes, seconds, messages as noted in the YAML)."""

    output: str
    all_topics: bool
    topics: list[str]
    regex: str
    exclude: str
    include_hidden: bool
    discovery_period: float
    qos_depth: int
    queue_size: int
    chunk_size: int
    flush_period: float
    compression: Literal["none", "zstd", "lz4"]
    max_bag_size: int
    max_bag_duration: float
    fsync: bool
    custom_data: list[str]
    mmap_threshold: int
    stats_period: float


@dataclass(frozen=True)
class RecorderNode:
    ros__parameters: RecorderParams


@dataclass(frozen=True)
class RecorderConfig:
    """``config/recorder.yaml``."""

    recorder_node: RecorderNode


@dataclass(frozen=True)
class ReplayParams:
    """replay_node parameters (seconds, Hz, messages as noted in the YAML)."""

    bag: str
    rate: float
    topics: list[str]
    start_delay: float
    wait_for_topics: list[str]
    wait_timeout: float
    clock_hz: float
    qos_depth: int
    loop: bool
    exit_when_done: bool


@dataclass(frozen=True)
class ReplayNode:
    ros__parameters: ReplayParams


@dataclass(frozen=True)
class ReplayConfig:
    """``config/replay.yaml``."""

    replay_node: ReplayNode


@dataclass(frozen=True)
class FoxgloveParams:
    port: int
    discovery_period: float
    include_hidden: bool
    qos_depth: int
    message_backlog: int


@dataclass(frozen=True)
class FoxgloveNode:
    ros__parameters: FoxgloveParams


@dataclass(frozen=True)
class FoxgloveConfig:
    """``config/foxglove_bridge.yaml``."""

    foxglove_bridge: FoxgloveNode


CONFIG_SCHEMAS: dict[str, type] = {
    "robot": RobotConfig,
    "terrains": TerrainsConfig,
    "protocol": ProtocolConfig,
    "sim": SimConfig,
    "recorder": RecorderConfig,
    "replay": ReplayConfig,
    "foxglove_bridge": FoxgloveConfig,
    "unitree": UnitreeConfig,
}
"""Config file name -> schema (read by :func:`fly_g1_sim.typed_config.schemas`)."""
