"""Locate and load the project's YAML configuration (one source of truth for every number).

Search order for the configuration directory:
1. ``$FLY_G1_CONFIG_DIR`` if set;
2. ``<repo>/config`` next to this package (source checkout, ``pip install -e``);
3. ``<ament prefix>/share/fly_g1_sim/config`` (``colcon build`` install).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import yaml

PACKAGE_NAME = "fly_g1_sim"


class ConfigError(RuntimeError):
    """A configuration file is missing or malformed."""


def config_dir() -> Path:
    """Return the directory holding the project's YAML files."""
    env = os.environ.get("FLY_G1_CONFIG_DIR")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent.parent / "config"
    if here.is_dir():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        share = Path(get_package_share_directory(PACKAGE_NAME)) / "config"
        if share.is_dir():
            return share
    except Exception:
        pass
    raise ConfigError("cannot find the fly_g1 config directory; set FLY_G1_CONFIG_DIR or run from a checkout")


@functools.cache
def _load_cached(path: str) -> Any:
    with open(path, encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def load_config(name: str) -> dict[str, Any]:
    """Load ``config/<name>.yaml`` and return a fresh copy of its mapping.

    Raises ConfigError naming the file when it is missing or not a mapping.
    """
    import copy

    path = config_dir() / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    try:
        data = _load_cached(str(path))
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {path} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must hold a mapping at top level")
    return copy.deepcopy(data)


def repo_root() -> Path:
    """The source checkout root (parent of this package)."""
    return Path(__file__).resolve().parent.parent


def git_commit() -> str:
    """The checkout's HEAD commit, or "unknown" outside a git checkout (provenance of runs and studies)."""
    import subprocess

    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=repo_root(), capture_output=True, text=True, timeout=10
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"
