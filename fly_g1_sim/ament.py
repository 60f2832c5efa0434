"""Minimal ament resource-index lookups (what `ros2 run` / `ros2 launch` need), without ros2cli.

The ament index lives under ``<prefix>/share/ament_index/resource_index/packages/<pkg>`` for every prefix
on ``AMENT_PREFIX_PATH``; executables of ament_python packages are in ``<prefix>/lib/<pkg>/``.
"""

from __future__ import annotations

import os
from pathlib import Path


class PackageNotFoundError(LookupError):
    """The package is not in the ament index of any prefix on AMENT_PREFIX_PATH."""


def prefixes() -> list[Path]:
    """The prefixes of AMENT_PREFIX_PATH, in order."""
    return [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]


def package_prefix(package: str) -> Path:
    """Return the install prefix that registers ``package`` in the ament index."""
    for prefix in prefixes():
        if (prefix / "share" / "ament_index" / "resource_index" / "packages" / package).is_file():
            return prefix
    raise PackageNotFoundError(
        f"package '{package}' not found (AMENT_PREFIX_PATH: {len(prefixes())} prefixes)"
    )


def package_share(package: str) -> Path:
    """``<prefix>/share/<package>`` of an installed package."""
    return package_prefix(package) / "share" / package


def executables(package: str) -> list[str]:
    """Names of the executables in ``<prefix>/lib/<package>``."""
    libdir = package_prefix(package) / "lib" / package
    if not libdir.is_dir():
        return []
    return sorted(p.name for p in libdir.iterdir() if p.is_file() and os.access(p, os.X_OK))


def executable_path(package: str, executable: str) -> Path:
    """Path of ``executable`` of ``package``; LookupError naming the available ones when absent."""
    path = package_prefix(package) / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        found = ", ".join(executables(package)) or "none"
        raise LookupError(f"no executable '{executable}' in package '{package}' (available: {found})")
    return path
