"""Schemas of the neural side's config files (connectome, core, models, reference walker, R1, PPO,
distillation, validation suites and the ROS parameter files of the policy-side nodes), loaded by
:func:`fly_g1_sim.typed_config.load`. Units are those of the YAML comments."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

# -- connectome.yaml -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SignCounts:
    pos: int
    neg: int
    unspecified: int


@dataclass(frozen=True)
class SyntheticClass:
    """One class of the synthetic generator (soma placement in um-like units)."""

    count: int
    region: str
    signs: SignCounts
    groups: list[str]
    soma_center: list[float]
    soma_spread: list[float]
    group_spread: list[float]
    z_clip: list[float]


@dataclass(frozen=True)
class GroupSize:
    min: int
    dirichlet: float


@dataclass(frozen=True)
class Diagonal:
    class_: str = field(metadata={"key": "class"})
    count: int


@dataclass(frozen=True)
class WeightLaw:
    threshold: int
    lognormal_mu: float
    lognormal_sigma: float


@dataclass(frozen=True)
class Synthetic:
    """The seeded generator's counts and laws."""

    seed: int
    classes: dict[str, SyntheticClass]
    group_size: GroupSize
    blocks: dict[str, dict[str, int]]
    total_nnz: int
    diagonal: Diagonal
    unsigned_rows_nnz: int
    out_propensity_sigma: float
    in_propensity_sigma: float
    locality_length: dict[str, dict[str, float]]
    weight: WeightLaw


@dataclass(frozen=True)
class NeuprintColumns:
    id: str
    class_: str = field(metadata={"key": "class"})
    group: str | None
    x: str | None
    y: str | None
    z: str | None
    soma: str | None
    neuromere: str
    sign: str | None
    transmitter: str | None


@dataclass(frozen=True)
class EdgeColumns:
    pre: str
    post: str
    weight: str


@dataclass(frozen=True)
class Selection:
    neuromeres: list[str] | None = None
    region: str | None = None


@dataclass(frozen=True)
class NeuprintCsv:
    """A neuPrint-style export and its selection rules."""

    neurons_csv: str | None
    edges_csv: str | None
    columns: NeuprintColumns
    edge_columns: EdgeColumns
    class_map: dict[str, str]
    selection: dict[str, Selection]
    weight_threshold: float
    sum_duplicate_edges: bool
    transmitter_sign: dict[str, int]
    missing_group: str


@dataclass(frozen=True)
class ConnectomeConfig:
    """``config/connectome.yaml``: the recurrent core's connectome."""

    source: Literal["synthetic", "neuprint_csv"]
    class_order: list[str]
    unsigned_rule: Literal["excitatory", "inhibitory"]
    synthetic: Synthetic
    neuprint_csv: NeuprintCsv


# -- core.yaml -------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Sizes:
    n_obs: int
    n_proj: int
    n_z: int
    n_beta: int
    depth_shape: list[int]
    n_depth_features: int
    n_actions: int
    n_actuators: int


@dataclass(frozen=True)
class Alpha:
    lo: float
    hi: float
    init_lo: float
    init_hi: float


@dataclass(frozen=True)
class CoreInit:
    seed: int
    recurrent_gain: float
    magnitude_transform: Literal["count", "log1p", "sqrt"]
    projection_std: str
    input_std: str
    core_bias: float
    readout_std: str
    depth_encoder_std: str
    gru_uniform: str
    descending_std: str
    descending_bias: float


@dataclass(frozen=True)
class GainCheck:
    n_calls: int
    seed: int
    p_std: float


@dataclass(frozen=True)
class NumericalCheck:
    n_calls: int
    seed: int
    p_std: float
    tolerance: float


@dataclass(frozen=True)
class OnnxExport:
    opset: int
    ir_version: int
    model_version: int
    sparse_layout: Literal["ell", "scatter"]
    ell_growth: float


@dataclass(frozen=True)
class CoreConfig:
    """``config/core.yaml``: the T_graph core's sizes, parametrisation and initialisation."""

    core_name: str
    sizes: Sizes
    alpha: Alpha
    init: CoreInit
    gain_check: GainCheck
    numerical_check: NumericalCheck
    onnx: OnnxExport


# -- models.yaml -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ModelsConfig:
    """``config/models.yaml``: default checkpoints (paths relative to the checkout)."""

    t_graph: str
    r1: str
    reference: Literal["r1", "fastsac"]


# -- reference.yaml and r1.yaml --------------------------------------------------------------------------


@dataclass(frozen=True)
class OnnxModel:
    input: str
    output: str


@dataclass(frozen=True)
class PackagedModel:
    package: str
    path: str
    input: str
    output: str


@dataclass(frozen=True)
class ObservationTerm:
    name: str
    size: int
    scale: float


@dataclass(frozen=True)
class ReferenceConfig:
    """``config/reference.yaml``: the pretrained walker (phases in rad, period in s)."""

    model: PackagedModel
    intra_op_threads: int
    observation: list[ObservationTerm]
    actions_clip: float
    action_scale: float
    phase_init: list[float]
    gait_period_s: float


@dataclass(frozen=True)
class HeightScanConfig:
    """Height-scan grid: x, y = [start, stop, count] (m); offset and clip in m."""

    x: list[float]
    y: list[float]
    offset: float
    clip: float
    scale: float


@dataclass(frozen=True)
class R1Config:
    """``config/r1.yaml``: the privileged reference R1."""

    height_scan: HeightScanConfig
    model: OnnxModel
    intra_op_threads: int
    checkpoint: str


# -- rl.yaml (and its variants) --------------------------------------------------------------------------


@dataclass(frozen=True)
class StepPhysics:
    timestep: float
    """s."""
    substeps: int


@dataclass(frozen=True)
class RLPhysics:
    timestep: float
    """s."""
    substeps: int
    max_cached_models: int
    contract_envs: int = 0
    per_terrain: dict[str, StepPhysics] | None = None


@dataclass(frozen=True)
class RLEpisode:
    duration_s: float
    speed: list[float]
    """m/s, [low, high]."""
    yaw_offset: list[float]
    """rad, [low, high]."""
    terrain_seeds: list[int]
    seeds_per_terrain: int


@dataclass(frozen=True)
class DistanceLevels:
    promote_distance: float
    demote_fraction: float


@dataclass(frozen=True)
class RLCurriculum:
    terrains: list[str]
    levels: list[float]
    start_level: int
    window: int
    promote: float
    demote: float
    weight_floor: float
    mode: Literal["success", "distance"] = "success"
    weights: dict[str, float] | None = None
    distance: DistanceLevels | None = None
    fixed_levels: dict[str, int] | None = None
    """{terrain type: level index} held fixed in both modes."""


@dataclass(frozen=True)
class RLFeet:
    """How the foot quantities of the foot reward terms are found."""

    lookahead: float
    """m along the heading: where the next riser is looked for."""
    max_normal_z: float
    """a foot contact with |n_z| below this is a stumble."""
    swing_phase_offset: float | None = None
    """rad added to the gait phase of the swing weight (``swing_clearance``, ``feet_swing_height``)."""
    shin_geoms: list[str] | None = None
    """collision geoms (by name) whose contact with anything outside the robot ``shin_contact`` counts."""


@dataclass(frozen=True)
class RewardTerm:
    """One reward term of ``rewards``: its weight and the parameters of its function
    (:mod:`fly_g1_policy.rl.rewards`)."""

    weight: float
    params: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class PPOConfig:
    gamma: float
    lam: float
    clip: float
    epochs: int
    minibatches: int
    learning_rate: float
    desired_kl: float
    lr_bounds: list[float]
    value_coef: float
    entropy_coef: float
    max_grad_norm: float
    init_noise_std: float
    min_noise_std: float
    value_warmup: int
    critic_learning_rate: float | None = None
    min_noise_std_joints: dict[str, float] | None = None


@dataclass(frozen=True)
class RLResidualGate:
    """The residual's weight from the height scan's largest rise between x-adjacent points."""

    step_low: float
    """m: at or below, weight 0 (the base's action exactly)."""
    step_high: float
    """m: at or above, weight 1."""
    rises_only: bool = False
    """read only ground that rises along +x (a riser ahead); drops keep the base's action."""


@dataclass(frozen=True)
class RLResidual:
    """A residual policy on the frozen actor (:mod:`fly_g1_policy.rl.residual`)."""

    hidden: list[int]
    """widths of the residual MLP."""
    scale: float
    """raw action units: the residual's bound."""
    activation: Literal["elu", "silu"] = "elu"
    gate: RLResidualGate | None = None
    blind: bool = False
    """the actor reads no terrain: base and residual see flat ground in place of the height scan."""


@dataclass(frozen=True)
class RLConfig:
    """``config/rl.yaml`` and its variants: PPO training of R1."""

    seed: int
    iterations: int
    workers: int
    envs_per_worker: int
    steps_per_iteration: int
    physics: RLPhysics
    episode: RLEpisode
    curriculum: RLCurriculum
    rewards: dict[str, RewardTerm]
    ppo: PPOConfig
    save_every: int
    threads: int
    snapshot_every: int = 0
    """Iterations between copies of state.pt as snapshots/state-<iteration>.pt (0: none), at saves."""
    feet: RLFeet | None = None
    residual: RLResidual | None = None
    gait_period_s: float | None = None
    """s: the walker clock's period in training and in the export's metadata (None: reference.yaml's)."""


# -- train.yaml (and the other distillation stages) ------------------------------------------------------


@dataclass(frozen=True)
class TrainRollout:
    episodes: int
    max_calls: int
    speed_range: list[float]
    yaw_range: list[float]
    terrains: dict[str, float]
    terrain_seeds: list[int]
    action_noise_std: float
    takeover_threshold: float = 0.0
    takeover_calls: int = 0
    phase_sync: bool = False


@dataclass(frozen=True)
class Mixing:
    beta_start: float
    beta_end: float
    decay_iterations: int


@dataclass(frozen=True)
class Learner:
    batch_episodes: int
    recent_fraction: float
    passes: int
    bptt: int
    lr: float
    grad_clip: float
    buffer_episodes: int
    threads: int


@dataclass(frozen=True)
class TrainEval:
    every: int
    conditions: list[list[str | float]]
    """[terrain, speed (m/s), yaw (rad)(, seed of a random terrain)]."""


@dataclass(frozen=True)
class ControlCore:
    name: str
    seed: int = 0
    options: dict[str, Any] | None = None


@dataclass(frozen=True)
class TrainConfig:
    """``config/train*.yaml``: a distillation stage of T_graph."""

    seed: int
    teacher: str
    iterations: int
    workers: int
    rollout: TrainRollout
    mixing: Mixing
    learner: Learner
    eval: TrainEval
    checkpoint_every: int
    core_init_seed: int
    connectome: dict[str, Any] = field(default_factory=dict)
    """Overrides merged over config/connectome.yaml."""
    max_wall_hours: float = 1e9
    teacher_checkpoint: str = ""
    init_from: str | None = None
    lineage: list[str] = field(default_factory=list)
    snapshot_every: int = 0
    control: ControlCore | None = None
    core_kind: Literal["ei_graph", "gru"] = "ei_graph"
    """The recurrent core (fly_g1_policy.cores.CORE_KINDS): the connectome-shaped graph, or the dense GRU
    of the same trainable parameter count (issue 22); left out of the config digest at its default."""

    def check(self) -> None:
        if not (0.0 <= self.mixing.beta_end <= self.mixing.beta_start <= 1.0):
            raise ValueError("mixing needs 0 <= beta_end <= beta_start <= 1")
        if self.learner.bptt < 1 or self.rollout.episodes < 1:
            raise ValueError("learner.bptt and rollout.episodes must be >= 1")


# -- validation.yaml -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ValidationConfig:
    """``config/validation*.yaml``: a checkpoint-selection suite (yaw in rad)."""

    yaw_offsets: list[float]
    seeds: list[int]
    terrains: list[str] | None = None


# -- ROS parameter files of the policy-side nodes ---------------------------------------------------------


@dataclass(frozen=True)
class PolicyParams:
    """policy_node parameters (m/s, rad/s, s as noted in the YAML)."""

    controller: str
    checkpoint: str
    command_vx: float
    command_vy: float
    command_yaw_rate: float
    publish_full_state: bool
    substitution_depth: float
    error_throttle: float
    publisher_check_period: float
    motor_state_reset: bool


@dataclass(frozen=True)
class PolicyNode:
    ros__parameters: PolicyParams


@dataclass(frozen=True)
class PolicyConfig:
    """``config/policy.yaml``."""

    policy_node: PolicyNode


@dataclass(frozen=True)
class InterventionParams:
    publish_events: bool
    policy_timeout: float
    """s."""


@dataclass(frozen=True)
class InterventionNode:
    ros__parameters: InterventionParams


@dataclass(frozen=True)
class InterventionConfig:
    """``config/intervention.yaml``."""

    intervention_node: InterventionNode


_TRAIN_FILES = (
    "train", "train_controls", "train_controls_smoke", "train_phase", "train_r1", "train_r1_focus",
    "train_r1_refine", "train_r1_stairs", "train_refine", "train_smoke", "train_takeover",
)  # fmt: skip

CONFIG_SCHEMAS: dict[str, type] = {
    "connectome": ConnectomeConfig,
    "core": CoreConfig,
    "models": ModelsConfig,
    "reference": ReferenceConfig,
    "r1": R1Config,
    "rl": RLConfig,
    "rl_smoke": RLConfig,
    "rl_stairs": RLConfig,
    "rl_blind": RLConfig,
    "rl_blind_high": RLConfig,
    "rl_stairs_gait": RLConfig,
    "rl_stairs_residual": RLConfig,
    "rl_stairs_residual_mixed": RLConfig,
    "rl_stairs_residual_open": RLConfig,
    **dict.fromkeys(_TRAIN_FILES, TrainConfig),
    "validation": ValidationConfig,
    "validation_stairs": ValidationConfig,
    "validation_smoke": ValidationConfig,
    "policy": PolicyConfig,
    "intervention": InterventionConfig,
}
"""Config file name -> schema (read by :func:`fly_g1_sim.typed_config.schemas`)."""
