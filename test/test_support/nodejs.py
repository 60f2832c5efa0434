"""Node.js for the tests that read bags with Foxglove's own JavaScript libraries (test/js).

The packages are pinned by ``test/js/package-lock.json`` and installed with ``npm ci`` from the npm registry
into ``test/js/node_modules`` (git-ignored) on first use; the installation is redone when the lock file
changes (its SHA-256 is kept in ``node_modules/.fly_g1_lock``).
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
from pathlib import Path

from test_support.requires import skip_or_fail

JS_DIR = Path(__file__).resolve().parents[1] / "js"
STAMP = JS_DIR / "node_modules" / ".fly_g1_lock"
NO_NODE = "Node.js and npm are needed (Debian: nodejs npm; node >= 18)"


def require_node_packages(timeout: float = 300.0) -> str:
    """The ``node`` executable, with test/js's locked packages installed (``npm ci`` when the stamp does
    not match the lock). Skips (fails under CI) when node or npm is missing or the install fails."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        skip_or_fail(NO_NODE)
    lock = hashlib.sha256((JS_DIR / "package-lock.json").read_bytes()).hexdigest()
    if STAMP.is_file() and STAMP.read_text().strip() == lock:
        return node
    try:
        done = subprocess.run(
            [npm, "ci", "--no-audit", "--no-fund", "--ignore-scripts"],
            cwd=JS_DIR,
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        skip_or_fail(f"npm ci in {JS_DIR} took over {timeout:.0f} s")
    if done.returncode != 0:
        skip_or_fail(f"npm ci in {JS_DIR} failed: {(done.stdout + done.stderr)[-1500:]}")
    STAMP.write_text(lock + "\n")
    return node
