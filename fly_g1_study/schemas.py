"""Schemas of the study's config files (study, analysis, paper_values), loaded by
:func:`fly_g1_sim.typed_config.load`. Units are those of the YAML comments."""

from __future__ import annotations

from dataclasses import dataclass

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


CONFIG_SCHEMAS: dict[str, type] = {
    "study": StudyConfig,
    "analysis": AnalysisConfig,
    "paper_values": PaperValuesConfig,
}
"""Config file name -> schema (read by :func:`fly_g1_sim.typed_config.schemas`)."""
