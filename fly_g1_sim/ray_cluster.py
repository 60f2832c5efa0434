"""A Ray cluster on this machine with every socket on 127.0.0.1: head and worker nodes as ``ray start
--block`` processes (through :mod:`fly_g1_sim.ray_node`), each in a process group of its own, and the
driver's connection to a cluster (:func:`connect`, or :class:`RaySession`: a connection to a given cluster
or to a head started for it). The study (:mod:`fly_g1_study.ray_executor`) and both trainers
(:mod:`fly_g1_policy.train.ray_rollout`, :mod:`fly_g1_policy.rl.ray_workers`) use this one module.

Every node starts with ``--node-ip-address=127.0.0.1``, no dashboard, no log monitor, and the settings of
:data:`BATCH_ENV` (no usage stats, none of the metrics and task events only observability uses); drivers
connect with the same settings. Stopping a node ends its ``ray start`` process (which stops the node's GCS,
raylet, agents and workers), then whatever is left of its process group.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from fly_g1_sim.config import repo_root

LOOPBACK = "127.0.0.1"
OBJECT_STORE_MB = 256
"""Object store of a head a session starts when no value is given (MiB): the trainers' heads."""
BATCH_ENV = {
    "RAY_USAGE_STATS_ENABLED": "0",
    "RAY_enable_metrics_collection": "0",
    "RAY_task_events_report_interval_ms": "0",
    "RAY_GRACEFUL_SHUTDOWN_POLL_INTERVAL_S": "0.05",
    "RAY_worker_niceness": "0",
}
"""Ray settings of every node and driver here: no usage stats, no metrics, no task events (the state API
and dashboard's records, which no one reads here), a 50 ms poll while a stopping node drains, and workers
at the niceness of their node (Ray's default adds 15), as the local pool's workers have the study's."""
READY = "Ray runtime started"
"""What ``ray start`` prints once its node is up."""


def ray_env() -> dict[str, str]:
    """This process's environment for a node: :data:`BATCH_ENV`, the checkout importable by Ray workers."""
    env = {**os.environ, **BATCH_ENV}
    path = env.get("PYTHONPATH", "")
    env["PYTHONPATH"] = str(repo_root()) + (os.pathsep + path if path else "")
    return env


def worker_path(path: str) -> str:
    """A checkpoint path for Ray workers, which run in other directories: one that exists relative to this
    process's directory made absolute; others (empty, or resolved against the checkout later) as given."""
    return str(Path(path).resolve()) if path and Path(path).exists() else path


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (the head's GCS port)."""
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        return int(s.getsockname()[1])


def node_command(num_cpus: int, object_store_mb: int, head_port: int = 0, address: str = "") -> list[str]:
    """``ray start --block`` of a head (``head_port`` > 0) or of a worker node joining ``address``."""
    cmd = [
        sys.executable,
        "-m",
        "fly_g1_sim.ray_node",
        "start",
        "--block",
        f"--node-ip-address={LOOPBACK}",
        "--disable-usage-stats",
        f"--num-cpus={int(num_cpus)}",
        f"--object-store-memory={int(object_store_mb) * 2**20}",
        "--include-log-monitor=false",  # drivers here connect with log_to_driver=False
    ]
    if head_port:
        return [*cmd, "--head", f"--port={int(head_port)}", "--include-dashboard=false"]
    return [*cmd, f"--address={address}"]


class RayNode:
    """One ``ray start --block`` process (a head or a worker node) in its own process group."""

    def __init__(self, cmd: list[str], log: Path) -> None:
        log.parent.mkdir(parents=True, exist_ok=True)
        self.log = log
        with log.open("ab") as f:
            self.proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=f,
                stderr=subprocess.STDOUT,
                env=ray_env(),
                cwd=repo_root(),
                start_new_session=True,
            )

    def wait_ready(self, timeout: float = 120.0) -> None:
        """Block until the node is up (``READY`` in its log); RuntimeError naming the log otherwise."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if READY in self.log.read_text(errors="replace"):
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.2)
        self.stop()
        raise RuntimeError(f"ray node did not start within {timeout:.0f} s; log: {self.log}")

    def pids(self) -> list[int]:
        """The node's processes now: the ``ray start`` process and its descendants."""
        import psutil

        try:
            root = psutil.Process(self.proc.pid)
            return [root.pid, *(p.pid for p in root.children(recursive=True))]
        except psutil.NoSuchProcess:
            return []

    def kill(self) -> None:
        """SIGKILL the node's process group at once (a node dying)."""
        self._signal_group(signal.SIGKILL)
        self.proc.wait()

    def stop(self, timeout: float = 30.0) -> None:
        """SIGTERM the ``ray start`` process, wait up to ``timeout`` s, then SIGKILL the group's rest."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                pass
        self._signal_group(signal.SIGKILL)
        self.proc.wait()

    def _signal_group(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)  # the group of this node only (start_new_session)
        except ProcessLookupError:
            pass


def start_head(num_cpus: int, object_store_mb: int, log_dir: Path) -> tuple[RayNode, str]:
    """Start a head node on a free loopback port; returns it and its address ``127.0.0.1:PORT``."""
    port = free_port()
    node = RayNode(node_command(num_cpus, object_store_mb, head_port=port), log_dir / "head.log")
    node.wait_ready()
    return node, f"{LOOPBACK}:{port}"


def start_worker(address: str, num_cpus: int, object_store_mb: int, log_dir: Path, name: str) -> RayNode:
    """Start a worker node joining the cluster at ``address``."""
    node = RayNode(node_command(num_cpus, object_store_mb, address=address), log_dir / f"{name}.log")
    node.wait_ready()
    return node


def prepare_driver() -> None:
    """Give this process :data:`BATCH_ENV` and import ray with loopback addresses kept as given."""
    from fly_g1_sim.ray_node import keep_loopback

    os.environ.update(BATCH_ENV)
    keep_loopback()


def connect(address: str) -> Any:
    """Connect this process to the cluster at ``address`` as its driver (loopback kept as given)."""
    prepare_driver()
    import ray

    return ray.init(address=address, log_to_driver=False, configure_logging=False)


class RaySession:
    """This process as the driver of a Ray cluster: the one at ``address`` ("HOST:PORT"), or, without one,
    a head on 127.0.0.1 of ``num_cpus`` CPUs and ``object_store_mb`` MiB of object store started for the
    session. :meth:`close` disconnects and stops that head; the head's log folder (a ``fly_g1_ray_*`` temp
    folder) is removed unless the session failed. Also a context manager (failed = left by an exception)."""

    def __init__(self, address: str = "", num_cpus: int = 1, object_store_mb: int = OBJECT_STORE_MB) -> None:
        self.logs = Path(tempfile.mkdtemp(prefix="fly_g1_ray_"))
        self.head: RayNode | None = None
        try:
            if not address:
                preload = threading.Thread(target=prepare_driver, daemon=True)
                preload.start()  # the driver imports ray while the head starts
                self.head, address = start_head(max(int(num_cpus), 1), object_store_mb, self.logs)
                preload.join()
            self.address = address
            """The cluster's ``HOST:PORT``."""
            connect(address)
        except BaseException:
            self.close(failed=True)
            raise

    def close(self, failed: bool = False) -> None:
        """Disconnect this driver (if connected), stop the head started for the session (if any) and
        remove its logs unless ``failed``. Safe to call twice."""
        ray = sys.modules.get("ray")
        if ray is not None and ray.is_initialized():
            ray.shutdown()
        if self.head is not None:
            self.head.stop()
            self.head = None
        if not failed:
            shutil.rmtree(self.logs, ignore_errors=True)

    def __enter__(self) -> RaySession:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        self.close(failed=exc_type is not None)
