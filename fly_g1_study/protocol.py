"""The study's planned runs and its protocol file (written before any run)."""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import platform
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from fly_g1_sim.config import ConfigError, git_commit
from fly_g1_sim.episode import load_protocol
from fly_g1_sim.terrain import terrain_names
from fly_g1_sim.typed_config import to_dict
from fly_g1_study.records import run_id
from fly_g1_study.schemas import StudyConfig


@dataclass(frozen=True)
class PlannedRun:
    """One planned episode of the study."""

    run_id: str
    controller: str  # t_graph | reference
    intervention: str  # intact | reset
    terrain: str
    speed: float
    yaw_offset: float
    probe_every: int  # 0 = no probes


def plan_runs(cfg: StudyConfig) -> list[PlannedRun]:
    """All planned runs, in a fixed order (controller, intervention, terrain, speed, yaw)."""
    proto = load_protocol()
    speeds, yaws = list(proto.speeds), list(proto.yaw_offsets)
    probes = cfg.probes
    runs: list[PlannedRun] = []

    def add(controller: str, intervention: str, yaw_list: list[float]) -> None:
        for terrain in terrain_names():
            for speed in speeds:
                for yaw in yaw_list:
                    probe = (
                        int(probes.every)
                        if intervention == "intact"
                        and controller == probes.controller
                        and any(abs(yaw - y) < 1e-12 for y in probes.yaw_offsets)
                        else 0
                    )
                    runs.append(
                        PlannedRun(
                            run_id(controller, intervention, terrain, speed, yaw),
                            controller,
                            intervention,
                            terrain,
                            float(speed),
                            float(yaw),
                            probe,
                        )
                    )

    for controller in cfg.runs.intact:
        if controller not in cfg.controllers:
            raise ConfigError(f"study.yaml runs.intact names '{controller}', not under controllers")
        add(controller, "intact", yaws)
    reset = cfg.runs.reset
    if reset:
        add(str(reset.controller), "reset", [float(y) for y in reset.yaw_offsets])
    return runs


def checkpoint_identity(controller: str, path: str) -> dict[str, Any]:
    """Kind, path and sha256 of a controller's model file (``reference`` resolved through models.yaml)."""
    from fly_g1_policy.controllers import model_file, reference_kind

    file = model_file(controller, path)
    kind = reference_kind() if controller == "reference" else controller
    if file is None:
        return {"kind": kind, "path": "", "sha256": ""}
    return {"kind": kind, "path": str(file), "sha256": hashlib.sha256(Path(file).read_bytes()).hexdigest()}


def check_controllers(cfg: StudyConfig, runs: list[PlannedRun]) -> None:
    """Build every controller ``runs`` use from its checkpoint once, before the protocol file is written:
    a missing, truncated or wrong checkpoint is an error naming the controller and file, and leaves no
    protocol.json behind to block the corrected rerun."""
    from fly_g1_policy.controllers import make_controller

    for kind in sorted({r.controller for r in runs}):
        path = cfg.controllers.get(kind, "")
        try:
            make_controller(kind, path)
        except (OSError, ValueError, RuntimeError, KeyError) as exc:
            where = path or "the default checkpoint"
            raise ConfigError(f"controller '{kind}' ({where}) cannot be loaded: {exc}") from exc


def build_protocol(cfg: StudyConfig, runs: list[PlannedRun], backend: str) -> dict[str, Any]:
    """The protocol document: planned runs, conditions, checkpoint hashes, commit, config, machine."""
    proto = load_protocol()
    return {
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "backend": backend,
        "commit": git_commit(),
        "config": to_dict(cfg),
        "protocol": {
            "speeds": list(proto.speeds),
            "yaw_offsets": list(proto.yaw_offsets),
            "policy_calls": proto.policy_calls,
            "success_factor": proto.success_factor,
            "terrains": list(terrain_names()),
            "terrain_seeds": "evaluation instances of config/terrains.yaml",
        },
        "checkpoints": {c: checkpoint_identity(c, p) for c, p in cfg.controllers.items()},
        "machine": {
            "node": platform.node(),
            "processor": platform.processor(),
            "python": platform.python_version(),
        },
        "runs": [asdict(r) for r in runs],
    }


def write_protocol(out: Path, document: dict[str, Any]) -> Path:
    """Write ``protocol.json``; an existing one must describe the same runs and checkpoints (resume)."""
    path = out / "protocol.json"
    if path.exists():
        old = json.loads(path.read_text())
        same = old.get("runs") == document["runs"] and old.get("checkpoints") == document["checkpoints"]
        if not same:
            raise ConfigError(
                f"{path} describes other runs or checkpoints; use another output directory or --fresh"
            )
        return path
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=1) + "\n")
    return path
