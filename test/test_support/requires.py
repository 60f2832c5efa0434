"""Test dependencies outside the Python lock (ROS set-up, OpenGL, Xvfb, Chromium, Node.js, Ray): a test
whose dependency is missing is skipped with the reason, and under ``CI=true`` fails instead (CI must run
every test)."""

from __future__ import annotations

import importlib
import os
import shutil
from types import ModuleType
from typing import NoReturn

import pytest

BROWSERS = ("chromium-headless-shell", "chromium", "chromium-browser", "google-chrome")
"""Headless Chromium builds (requirements-apt.txt installs chromium-headless-shell)."""


def in_ci() -> bool:
    """Whether the tests run in CI (``CI=true``, as CI services set it)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def skip_or_fail(reason: str) -> NoReturn:
    """Skip the calling test for ``reason`` (a missing dependency); under ``CI=true`` fail it instead."""
    if in_ci():
        pytest.fail(f"{reason} (CI=true: a test without its dependency fails)", pytrace=False)
    pytest.skip(reason)


def require_module(name: str) -> ModuleType:
    """The imported module ``name``; skipped (failed under CI) when it cannot be imported."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        skip_or_fail(f"module {name} is not installed: {exc}")


def require_gl() -> ModuleType:
    """:mod:`fly_g1_study.render` with a working headless OpenGL back end; skipped (failed under CI)
    without one."""
    from fly_g1_study import render

    try:
        render.ensure_gl()
    except render.RenderUnavailableError as exc:
        skip_or_fail(f"headless rendering unavailable: {exc}")
    return render


def require_browser() -> str:
    """The first headless Chromium of :data:`BROWSERS` on PATH; skipped (failed under CI) without one."""
    browser = next((b for b in BROWSERS if shutil.which(b)), None)
    if browser is None:
        skip_or_fail("no headless Chromium installed (requirements-apt.txt); screenshot check not possible")
    return browser


def require_xvfb(procs, fb_dir, env):
    """A started :class:`test_support.xvfb.VirtualDisplay`; skipped (failed under CI) when Xvfb cannot
    start."""
    from test_support.xvfb import start_xvfb

    try:
        return start_xvfb(procs, fb_dir, env)
    except RuntimeError as exc:
        skip_or_fail(f"no virtual display: {exc}")
