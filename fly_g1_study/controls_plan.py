"""The resource-matched controls' plan (``config/controls.yaml``): one training unit per arm and seed.

A unit ``<arm>_s<k>`` trains the shared distillation config (``train_config``) with the arm's ``changes``
merged over it and the seed ``k`` applied the same way to every arm: training seed ``seed + k``,
``core_init_seed + k`` and, for a graph control, the control's graph seed ``k``. So two arms of one seed
see the same episode draws and start from the same initialisation rule; they differ only by their core.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from fly_g1_sim.config import load_config, merge_config, repo_root
from fly_g1_study.schemas import ControlArm, ControlsConfig


@dataclass(frozen=True)
class Unit:
    """One arm trained with one seed."""

    arm: ControlArm
    seed: int

    @property
    def unit_id(self) -> str:
        return f"{self.arm.name}_s{self.seed}"


def plan_units(cfg: ControlsConfig) -> list[Unit]:
    """Every (arm, seed), arms in table order, then seeds."""
    return [Unit(arm, int(k)) for arm in cfg.arms for k in cfg.seeds]


def unit_changes(cfg: ControlsConfig, unit: Unit) -> dict[str, Any]:
    """The unit's differences from ``train_config``: the arm's changes and the seed ``k``'s offsets."""
    base = load_config(cfg.train_config)
    k = unit.seed
    seeded: dict[str, Any] = {
        "seed": int(base["seed"]) + k,
        "core_init_seed": int(base["core_init_seed"]) + k,
    }
    changes = merge_config(dict(unit.arm.changes), seeded)
    if changes.get("control") is not None:
        changes["control"] = {**changes["control"], "seed": k}
    return changes


def variant_text(cfg: ControlsConfig, unit: Unit) -> str:
    """The unit's training config as a variant YAML (``base: <train_config>`` plus its differences)."""
    head = (
        f"# {unit.unit_id} of config/controls.yaml ({unit.arm.label}, seed {unit.seed}): fly-g1 controls.\n"
    )
    body = yaml.safe_dump({"base": cfg.train_config, **unit_changes(cfg, unit)}, sort_keys=False)
    return head + body


def resolve(path: str) -> Path:
    """A config path relative to the checkout (or absolute)."""
    p = Path(path)
    return p if p.is_absolute() else repo_root() / p


def run_dir(cfg: ControlsConfig, unit: Unit) -> Path:
    return resolve(cfg.runs_dir) / unit.unit_id


def write_variant(cfg: ControlsConfig, unit: Unit) -> Path:
    """Write ``<run dir>/config.yaml`` (kept if it already holds the same text) and return its path."""
    path = run_dir(cfg, unit) / "config.yaml"
    text = variant_text(cfg, unit)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.is_file() or path.read_text() != text:
        path.write_text(text)
    return path
