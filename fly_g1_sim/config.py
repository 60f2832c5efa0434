"""Locate and read the project's YAML configuration (one source of truth for every number); the typed
loader over it is :mod:`fly_g1_sim.typed_config`.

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


def merge_config(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``base`` with ``changes`` laid over it: mappings merge key by key, any other value
    replaces (neither input is changed or shared with the result)."""
    import copy

    out = copy.deepcopy(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_config(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def resolve_base(data: dict[str, Any], origin: str, seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """A variant (``base: <name>`` plus its differences) resolved over ``config/<name>.yaml``; a mapping
    without ``base`` as it is. ``origin`` names the file for errors."""
    if "base" not in data:
        return data
    name = data["base"]
    if not isinstance(name, str):
        raise ConfigError(f"{origin}: 'base' must name a config file, got {name!r}")
    if name in seen:
        raise ConfigError(f"{origin}: config bases form a cycle: {' -> '.join((*seen, name))}")
    base = _load_one(name, (*seen, name))
    return merge_config(base, {k: v for k, v in data.items() if k != "base"})


def load_config(name: str) -> dict[str, Any]:
    """Load ``config/<name>.yaml`` (a variant resolved over its ``base``) as a fresh plain mapping, not
    validated: code reads configs through :func:`fly_g1_sim.typed_config.load` (the file's schema); this is
    the raw mapping it validates.

    Raises ConfigError naming the file when it is missing or not a mapping.
    """
    import copy

    return copy.deepcopy(_load_one(name, (name,)))


def _load_one(name: str, seen: tuple[str, ...]) -> dict[str, Any]:
    path = config_dir() / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    try:
        data = _load_cached(str(path))
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {path} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must hold a mapping at top level")
    return resolve_base(data, str(path), seen)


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
