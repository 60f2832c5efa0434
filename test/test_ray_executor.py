"""``fly-g1 study --executor ray`` on a real Ray cluster on 127.0.0.1 (a head and a worker node, each a
``ray start`` process, always stopped): its records are bit-identical to the local executor's, a worker
node killed mid-study costs only a retry, every socket of the cluster is on loopback, and a local study
never imports ray."""

from __future__ import annotations

import ipaddress
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil
import pytest

from fly_g1_sim.typed_config import load, replace
from fly_g1_study.digest import study_digests
from fly_g1_study.headless import run_headless
from fly_g1_study.protocol import plan_runs
from fly_g1_study.records import read_jsonl

pytestmark = [pytest.mark.ray, pytest.mark.slow]

ROOT = Path(__file__).resolve().parent.parent
INIT = "models/t_graph_init.onnx"  # falls in ~1.3 s: short, fast episodes
SMALL = "flat-0.5-+0.00"  # t_graph intact (probed), reference, t_graph reset
EXTRA = ("t_graph-reset-rough-0.5-+0.00", "t_graph-reset-upstairs-0.5-+0.00")
TASK_TITLE = "ray::play_task"
"""Process title of a Ray worker while it runs a study task."""


@pytest.fixture(scope="module")
def controllers() -> dict[str, str]:
    return {**load("study").controllers, "t_graph": INIT}


@pytest.fixture(scope="module")
def runs(controllers) -> list:
    return plan_runs(replace(load("study"), controllers=controllers))


@pytest.fixture(scope="module")
def cluster(ray_cluster) -> dict:
    """The shared two-node loopback cluster (conftest ``ray_cluster``)."""
    return ray_cluster


def digest(study: Path) -> str:
    """The ``all`` digest of ``study`` (:func:`fly_g1_study.digest.study_digests`), 16 hex digits."""
    return study_digests(study)["all"][:16]


@pytest.fixture(scope="module")
def local_study(runs, controllers, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("local")
    run_headless([r for r in runs if SMALL in r.run_id], out, controllers, 0.5, workers=0, progress=False)
    return out


def test_a_ray_study_is_bit_identical_to_the_local_one(cluster, local_study, runs, controllers, tmp_path):
    from fly_g1_study.ray_executor import run_ray

    small = [r for r in runs if SMALL in r.run_id]
    rows = run_ray(small, tmp_path, controllers, 0.5, address=cluster["address"], progress=False)
    assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in small)
    assert digest(tmp_path) == digest(local_study)
    # resumed: every run has a row, nothing runs or is written again
    before = {f.name: f.read_bytes() for f in tmp_path.glob("*.jsonl")}
    assert run_ray(small, tmp_path, controllers, 0.5, address=cluster["address"], progress=False) == []
    assert {f.name: f.read_bytes() for f in tmp_path.glob("*.jsonl")} == before


def _off_loopback(pids: list[int]) -> list:
    def loopback(ip: str) -> bool:
        addr = ipaddress.ip_address(ip)
        addr = getattr(addr, "ipv4_mapped", None) or addr
        return str(addr) == "127.0.0.1"

    bad, seen = [], 0
    for pid in pids:
        try:
            sockets = psutil.Process(pid).net_connections(kind="inet")
        except psutil.NoSuchProcess:
            continue
        seen += len(sockets)
        bad += [(pid, s.laddr, s.raddr) for s in sockets if not loopback(s.laddr.ip)]
        bad += [(pid, s.laddr, s.raddr) for s in sockets if s.raddr and not loopback(s.raddr.ip)]
    assert seen, "the cluster's processes have no sockets"
    return bad


def test_every_socket_of_the_cluster_and_the_driver_is_on_loopback(cluster) -> None:
    import os

    import ray

    from fly_g1_sim.ray_cluster import connect

    connect(cluster["address"])
    try:
        pids = [*cluster["head"].pids(), *cluster["worker"].pids(), os.getpid()]
        assert len(ray.nodes()) == 2 and all(n["NodeManagerAddress"] == "127.0.0.1" for n in ray.nodes())
        bad = _off_loopback(pids)
    finally:
        ray.shutdown()
    assert not bad, f"sockets off 127.0.0.1: {bad}"


def test_ray_workers_run_at_the_niceness_of_their_node(cluster) -> None:
    import os

    import psutil
    import ray

    from fly_g1_sim.ray_cluster import connect

    def niceness() -> int:
        return os.nice(0)

    nodes = {n: psutil.Process(cluster[n].proc.pid).nice() for n in ("head", "worker")}
    connect(cluster["address"])
    try:
        task = ray.remote(num_cpus=1, scheduling_strategy="SPREAD")(niceness)
        seen = ray.get([task.remote() for _ in range(4)])
    finally:
        ray.shutdown()
    assert set(seen) <= set(nodes.values()), f"workers at niceness {seen}, their nodes at {nodes}"


def test_a_worker_node_killed_mid_study_costs_a_retry_only(cluster, local_study, runs, controllers, tmp_path):
    from fly_g1_study.ray_executor import run_ray

    chosen = [r for r in runs if SMALL in r.run_id or r.run_id in EXTRA]
    worker = cluster["worker"]
    killed: dict = {}

    def kill_when_busy() -> None:  # the worker node dies while one of its workers runs a study task
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            for pid in worker.pids():
                try:
                    busy = TASK_TITLE in " ".join(psutil.Process(pid).cmdline())
                except psutil.NoSuchProcess:
                    continue
                if busy:
                    killed["rows_before"] = len(read_jsonl(tmp_path / "results.jsonl"))
                    worker.kill()
                    return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_when_busy, daemon=True)
    killer.start()
    rows = run_ray(chosen, tmp_path, controllers, 0.5, address=cluster["address"], progress=False)
    killer.join(5)
    assert killed and killed["rows_before"] < len(chosen), "the worker node never ran a task"
    lines = read_jsonl(tmp_path / "results.jsonl")
    assert sorted(r["run_id"] for r in lines) == sorted(r.run_id for r in chosen)  # each run once
    assert len(rows) == len(chosen)
    probes = read_jsonl(tmp_path / "probes.jsonl")
    assert len({(p["run_id"], p["step"]) for p in probes}) == len(probes)  # no probe line twice
    assert sorted(f.name for f in (tmp_path / "episodes").glob("*")) == sorted(
        f"{r.run_id}.npz" for r in chosen
    )
    # the runs the local study has are bit-identical to it
    for f in (tmp_path / "episodes").glob("*.npz"):
        if SMALL not in f.name:
            f.unlink()
    (tmp_path / "results.jsonl").write_text(
        "".join(line for line in (tmp_path / "results.jsonl").read_text().splitlines(True) if SMALL in line)
    )
    assert digest(tmp_path) == digest(local_study)


def test_a_local_study_does_not_import_ray(tmp_path) -> None:
    code = (
        "import sys\n"
        "from fly_g1_study.cli import main\n"
        f"assert main(['--out', {str(tmp_path)!r}, '--checkpoint', {INIT!r}, '--workers', '0',\n"
        "             '--only', 't_graph-reset-flat-0.5-+0.00', '--no-progress']) == 0\n"
        "print('ray' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "False", out.stdout
