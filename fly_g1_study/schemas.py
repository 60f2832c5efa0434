"""Schemas of the study's config files (study, analysis, paper_values), loaded by
:func:`fly_g1_sim.typed_config.load`. Units are those of the YAML comments."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

# -- study.yaml ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ResetRuns:
    controller: str
    yaw_offsets: list[float]
    """rad."""


@dataclass(frozen=True)
class Runs:
    intact: list[str]
    reset: ResetRuns | None = None


@dataclass(frozen=True)
class Probes:
    controller: str
    yaw_offsets: list[float]
    """rad: the intact runs at these yaw offsets are probed."""
    every: int
    """policy calls between probed steps."""
    depth_value: float
    """normalised depth units: magnitude of the depth substitutions."""


@dataclass(frozen=True)
class RosLimits:
    episode_timeout: float
    """s of wall time for one episode, reset to its end."""
    service_timeout: float
    """s per service call of the study's client (+ 2 s per step)."""
    recorder_node: str
    settle: float
    """s after the recorder has subscribed to every topic, before step 0, and after the last episode."""
    retries: int


@dataclass(frozen=True)
class RayExecutor:
    """``fly-g1 study --executor ray`` (docs/ray.md)."""

    max_retries: int
    """runs of a task whose worker or node died, after the first."""
    object_store_mb: int
    """MiB: object store of the head started for the study."""


@dataclass(frozen=True)
class StudyConfig:
    """``config/study.yaml``: the study's runs, probes and back ends."""

    output: str
    controllers: dict[str, str]
    """controller -> checkpoint ("" = the default of config/models.yaml)."""
    runs: Runs
    probes: Probes
    workers: int
    ros: RosLimits
    ray: RayExecutor


# -- analysis.yaml ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Traces:
    speed: float
    terrains: list[str]


@dataclass(frozen=True)
class Activity:
    terrain: str
    speed: float
    group_times: list[float]
    """s."""
    class_every: float
    """s."""


@dataclass(frozen=True)
class Camera:
    distance: float
    azimuth: float
    elevation: float
    lookat_height: float


@dataclass(frozen=True)
class Atlas:
    speed: float
    time: float


@dataclass(frozen=True)
class FrameSequence:
    terrain: str
    speed: float
    times: list[float]


@dataclass(frozen=True)
class TerrainFrames:
    terrains: list[str]
    speed: float
    times: list[float]


@dataclass(frozen=True)
class Frames:
    width: int
    height: int
    backends: list[str]
    headlight_ambient: float
    headlight_diffuse: float
    camera: Camera
    atlas: Atlas
    rough_sequence: FrameSequence
    reset_matched: FrameSequence
    slope_stair: TerrainFrames


@dataclass(frozen=True)
class Video:
    fps: int
    width: int
    height: int


@dataclass(frozen=True)
class AnalysisConfig:
    """``config/analysis.yaml``: choices of fly-g1 analyze, report and render."""

    display_names: dict[str, str]
    probe_kinds: list[str]
    probe_labels: dict[str, str]
    policy_hz: float
    corridor_half_width: float
    traces: Traces
    trajectory_cases: list[list[str | float]]
    activity: Activity
    frames: Frames
    video: Video


# -- paper_values.yaml -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class PaperValuesConfig:
    """``config/paper_values.yaml``: the study's reported values."""

    source: str
    macros: dict[str, float]
    conditions: list[list[str | float]]


# -- sweep.yaml ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepTerrain:
    """One terrain of a sweep: fixed seeds and/or random ones drawn from the sweep's seed."""

    name: str
    seeds: list[int] = field(default_factory=lambda: [0])
    """Fixed terrain seeds (0 = the evaluation instance of config/terrains.yaml)."""
    random_seeds: int = 0
    """How many further seeds to draw (unseen instances)."""

    def check(self) -> None:
        if self.random_seeds < 0:
            raise ValueError(f"random_seeds must be >= 0, got {self.random_seeds}")
        if not self.seeds and not self.random_seeds:
            raise ValueError(f"terrain '{self.name}' has no seeds and no random_seeds")


@dataclass(frozen=True)
class SweepPush:
    """How the push kind is applied (its sizes are ``perturbations.push_impulse``)."""

    directions: list[float] = field(default_factory=lambda: [0.0])
    """rad in the heading frame (0 forward, pi/2 left); each push size runs in each direction."""
    time: float = 3.0
    """s after the start."""
    duration: float = 0.1
    """s the force acts."""


@dataclass(frozen=True)
class SweepPerturbations:
    """Levels per perturbation kind (fly_g1_sim.perturbation.Perturbation fields); one kind is varied at
    a time, the others at their defaults. A kind left out (or empty) is not swept."""

    push_impulse: list[float] = field(default_factory=list)
    """N s."""
    payload_mass: list[float] = field(default_factory=list)
    """kg on the torso."""
    friction_scale: list[float] = field(default_factory=list)
    """factor on the terrain friction."""
    motor_strength: list[float] = field(default_factory=list)
    """factor on kp, kd and torque limits."""
    obs_noise_std: list[float] = field(default_factory=list)
    """std in units of the observation p."""
    obs_latency: list[int] = field(default_factory=list)
    """policy calls (0 or 1)."""
    push: SweepPush = field(default_factory=SweepPush)


@dataclass(frozen=True)
class SweepConfig:
    """``config/sweep.yaml``: ``fly-g1 sweep`` (docs/sweep.md)."""

    output: str
    """sweep directory (relative to the checkout)."""
    controllers: dict[str, str]
    """controller kind -> checkpoint ("" = config/models.yaml)."""
    terrains: list[SweepTerrain]
    speeds: list[float]
    """m/s."""
    yaw_offsets: list[float]
    """rad."""
    perturbations: SweepPerturbations
    repeats: int = 1
    """episodes per condition and level, each with its own episode seed (observation noise)."""
    seed: int = 0
    """draws the random terrain seeds and the episode seeds."""
    policy_calls: int | None = None
    """calls per episode (None: config/protocol.yaml's); success needs this many without termination and
    success_factor x speed x duration of forward progress."""
    baseline: bool = True
    """also run every condition unperturbed (the baseline of every kind's curve)."""
    workers: int = 2
    """local process pool (0 = in-process); --executor ray: CPUs of the head started for the sweep."""
    ray: RayExecutor = field(default_factory=lambda: RayExecutor(max_retries=3, object_store_mb=256))
    bootstrap: int = 2000
    """bootstrap resamples of the E_v confidence interval."""
    confidence: float = 0.95

    def check(self) -> None:
        if self.repeats < 1:
            raise ValueError(f"repeats must be >= 1, got {self.repeats}")
        if self.policy_calls is not None and self.policy_calls < 1:
            raise ValueError(f"policy_calls must be >= 1, got {self.policy_calls}")
        if not 0.0 < self.confidence < 1.0:
            raise ValueError(f"confidence must be in (0, 1), got {self.confidence}")
        if not (self.controllers and self.terrains and self.speeds and self.yaw_offsets):
            raise ValueError("controllers, terrains, speeds and yaw_offsets must not be empty")


# -- controls.yaml ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ControlArm:
    """One arm of the resource-matched controls: its name, its figure label and its differences from the
    shared training config (merged over it, e.g. ``{control: {name: random_ei}}``)."""

    name: str
    label: str
    changes: dict[str, Any]


@dataclass(frozen=True)
class ControlsConfig:
    """``config/controls.yaml``: ``fly-g1 controls`` (docs/controls.md)."""

    train_config: str
    """the distillation every arm runs (config/<name>.yaml)."""
    study_config: str
    """the study's protocol for one student (config/<name>.yaml)."""
    validation_config: str
    """the suite of the learning curves and of the pick (never the study's instances)."""
    seeds: list[int]
    """training seeds k of every arm: seed + k, core_init_seed + k and the control's seed k."""
    arms: list[ControlArm]
    runs_dir: str
    """training runs (relative to the checkout): <runs_dir>/<arm>_s<k>/."""
    models_dir: str
    """the arms' picked checkpoints, provenance and evaluation summaries."""
    output: str
    """evaluations and the controls report."""
    unseen: int = 3
    """unseen seeds per random terrain (python -m fly_g1_policy.rl.evaluate)."""
    study_only: str = ""
    """evaluate only the study's planned runs whose id contains this text ("" = all)."""
    workers: int = 2
    confidence: float = 0.95
    bootstrap: int = 2000
    """bootstrap resamples of the intervals over seeds."""

    def check(self) -> None:
        names = [a.name for a in self.arms]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"arms must be non-empty with unique names, got {names}")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds) or min(self.seeds) < 0:
            raise ValueError(f"seeds must be distinct non-negative integers, got {self.seeds}")
        if not 0.0 < self.confidence < 1.0:
            raise ValueError("confidence must be in (0, 1)")


CONFIG_SCHEMAS: dict[str, type] = {
    "sweep": SweepConfig,
    "sweep_smoke": SweepConfig,
    "study": StudyConfig,
    "study_controls": StudyConfig,
    "controls": ControlsConfig,
    "controls_smoke": ControlsConfig,
    "analysis": AnalysisConfig,
    "paper_values": PaperValuesConfig,
}
"""Config file name -> schema (read by :func:`fly_g1_sim.typed_config.schemas`)."""
