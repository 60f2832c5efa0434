"""Start child processes in their own process groups and always stop them (SIGINT, SIGTERM, SIGKILL)."""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Started:
    """A started process with its output captured to a file (read with ``output()``)."""

    proc: subprocess.Popen
    log_path: Path

    def output(self) -> str:
        return self.log_path.read_text(errors="replace")

    def wait_for_output(self, text: str, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if text in self.output():
                return True
            if self.proc.poll() is not None:
                return text in self.output()
            time.sleep(0.1)
        return False


@dataclass
class ProcessGroup:
    started: list[Started] = field(default_factory=list)

    def start(self, cmd: list[str], env: dict[str, str], cwd: str | None = None) -> Started:
        fd, name = tempfile.mkstemp(prefix="fly_g1_proc_", suffix=".log")
        with os.fdopen(fd, "wb") as log:
            proc = subprocess.Popen(
                cmd,
                env=env,
                cwd=cwd,
                stdout=log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
        item = Started(proc, Path(name))
        self.started.append(item)
        return item

    def start_node(
        self, exe: str, env: dict[str, str], ready: str, timeout: float = 40.0, **params: object
    ) -> Started:
        """``ros2 run fly_g1_sim <exe> --ros-args -p k:=v ...`` (bools as true/false); waits until its output
        contains ``ready`` (asserting, with the output as message)."""
        cmd = ["ros2", "run", "fly_g1_sim", exe, "--ros-args"]
        for key, value in params.items():
            cmd += ["-p", f"{key}:={str(value).lower() if isinstance(value, bool) else value}"]
        item = self.start(cmd, env)
        assert item.wait_for_output(ready, timeout=timeout), item.output()
        return item

    def stop(self, item: Started, grace: float = 5.0) -> int | None:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if item.proc.poll() is not None:
                break
            try:
                os.killpg(item.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                item.proc.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                continue
        return item.proc.poll()

    def stop_all(self) -> None:
        for item in reversed(self.started):
            self.stop(item)
