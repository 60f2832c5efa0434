"""Both trainers with ``--executor ray`` on a real Ray cluster on 127.0.0.1 (a head and a worker node, each a
``ray start`` process, always stopped): a distillation run and an R1 PPO run give the local pool's
iterations (log.csv and final parameters), a distillation run whose worker node is killed still gives
them, an R1 run whose worker node is killed (its actor restarted on a node that joins) completes, and the
local path never imports ray."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil
import pytest
import torch

pytestmark = [pytest.mark.ray, pytest.mark.slow]

ROOT = Path(__file__).resolve().parent.parent
DISTIL = "train_smoke"  # 170-entry core, 2 episodes of <= 30 calls per iteration
RL = "rl_smoke"  # 1 worker, 2 envs, 16 calls per iteration
ITERATIONS = 2
WALL_COLUMNS = {"rollout_s", "learn_s", "samples_per_s", "wall_total_s", "steps_per_s", "wall_s"}
"""log.csv columns of wall-clock times: the only ones an executor may change."""


@pytest.fixture(scope="module")
def cluster(ray_cluster) -> dict:
    """The shared two-node loopback cluster (conftest ``ray_cluster``)."""
    return ray_cluster


def log_rows(run: Path) -> list[dict[str, str]]:
    """The rows of ``run/log.csv`` as written (exact float text), wall-clock columns left out."""
    with (run / "log.csv").open(newline="") as f:
        return [{k: v for k, v in row.items() if k not in WALL_COLUMNS} for row in csv.DictReader(f)]


def tensors(run: Path, keys: tuple[str, ...]) -> dict[str, torch.Tensor]:
    """The tensors under ``keys`` of ``run/state.pt`` (state dicts flattened to ``key.name``)."""
    blob = torch.load(run / "state.pt", map_location="cpu", weights_only=False)
    out: dict[str, torch.Tensor] = {}
    for key in keys:
        value = blob[key]
        out.update({f"{key}.{k}": v for k, v in value.items()} if isinstance(value, dict) else {key: value})
    return out


def assert_same_run(a: Path, b: Path, keys: tuple[str, ...]) -> None:
    rows = log_rows(a)
    assert len(rows) == ITERATIONS and log_rows(b) == rows
    ta, tb = tensors(a, keys), tensors(b, keys)
    assert ta.keys() == tb.keys() and all(torch.equal(ta[k], tb[k]) for k in ta), "parameters differ"


def cli(module: str, config: str, out: Path, *extra: str) -> None:
    """``python -m <module> --config <config> --out <out> --iterations 2 --no-progress <extra>``."""
    cmd = [sys.executable, "-m", module, "--config", config, "--out", str(out)]
    cmd += ["--iterations", str(ITERATIONS), "--no-progress", *extra]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-4000:]


@pytest.fixture(scope="module")
def local_distil(tmp_path_factory) -> Path:
    from fly_g1_policy.train.run import Trainer

    out = tmp_path_factory.mktemp("distil_local")
    Trainer(DISTIL, out, iterations=ITERATIONS).train(progress=False)
    return out


def test_a_distillation_on_ray_has_the_local_iterations(cluster, local_distil, tmp_path) -> None:
    cli("fly_g1_policy.train", DISTIL, tmp_path, "--executor", "ray", "--address", cluster["address"])
    assert_same_run(local_distil, tmp_path, ("model",))


def test_an_rl_run_on_ray_has_the_local_iterations(cluster, tmp_path) -> None:
    from fly_g1_policy.rl.run import RLTrainer

    RLTrainer(RL, tmp_path / "local", iterations=ITERATIONS).train(progress=False)
    cli("fly_g1_policy.rl", RL, tmp_path / "ray", "--executor", "ray", "--address", cluster["address"])
    assert_same_run(tmp_path / "local", tmp_path / "ray", ("actor", "critic", "log_std"))


def kill_when_busy(node, title: str, killed: dict, then=None) -> threading.Thread:
    """A thread that SIGKILLs ``node`` as soon as one of its processes has ``title`` (a Ray worker running
    that task or method), notes it in ``killed`` and calls ``then()``."""

    def run() -> None:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            for pid in node.pids():
                try:
                    busy = title in " ".join(psutil.Process(pid).cmdline())
                except psutil.NoSuchProcess:
                    continue
                if busy:
                    node.kill()
                    killed["at"] = time.monotonic()
                    if then is not None:
                        then()
                    return
            time.sleep(0.05)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def resubmitted(function: str, since: float) -> int:
    """Retries of tasks of ``function`` by this process's Ray drivers since ``since`` (time.time(), s): the
    "Will resubmit task" lines naming the function in Ray's core-driver logs of this process id (one per
    retry; the log text of the pinned ray 2.60)."""
    from ray._common.utils import get_default_ray_temp_dir

    count = 0
    logs = Path(get_default_ray_temp_dir()).glob(f"session_*/logs/python-core-driver-*_{os.getpid()}.log")
    for log in {p.resolve() for p in logs}:  # session_latest links to a session folder
        if log.stat().st_mtime < since:
            continue
        for line in log.read_text(errors="replace").splitlines():
            count += "Will resubmit task" in line and f"function_name={function}," in line
    return count


def test_a_distillation_whose_worker_node_dies_is_retried_to_the_same_run(cluster, local_distil, tmp_path):
    from fly_g1_policy.train.run import Trainer

    killed: dict = {}
    start = time.time()
    killer = kill_when_busy(cluster["worker"], "ray::collect_task", killed)
    trainer = Trainer(DISTIL, tmp_path, iterations=ITERATIONS)
    trainer.train(progress=False, executor="ray", address=cluster["address"])
    killer.join(5)
    assert killed, "the worker node never ran a task"
    assert resubmitted("collect_task", start) >= 1, "no collect task was retried after the kill"
    assert trainer.state.iteration == ITERATIONS
    assert_same_run(local_distil, tmp_path, ("model",))  # retried tasks are pure: the same iterations


def test_an_rl_run_whose_worker_node_dies_goes_on_with_a_restarted_actor(cluster, tmp_path) -> None:
    from fly_g1_policy.rl.run import RLTrainer

    config = tmp_path / "rl_two.yaml"
    config.write_text(f"base: {RL}\nworkers: 2\niterations: 3\n")  # one actor per node (1 CPU each)
    cluster["worker"].stop()  # (if the test above left it) head + doomed node: one actor on each
    doomed = cluster["join"]("doomed")
    killed: dict = {}
    joined: list = []
    killer = kill_when_busy(  # a node with a free CPU joins: the lost actor is restarted there
        doomed, "ray::RolloutWorker.rollout", killed, then=lambda: joined.append(cluster["join"]("spare"))
    )
    trainer = RLTrainer(str(config), tmp_path / "run")
    trainer.train(progress=False, executor="ray", address=cluster["address"])
    killer.join(60)
    assert killed and joined, "no actor ran on the doomed node"
    assert trainer.iteration == 3 and [r["iteration"] for r in trainer.log] == [0, 1, 2]
    assert trainer.counters["samples"] == 3 * 2 * 2 * 16  # iterations x workers x envs x calls


def test_the_local_trainers_do_not_import_ray(tmp_path) -> None:
    code = (
        "import sys\n"
        "from fly_g1_policy.train.__main__ import main as distil\n"
        "from fly_g1_policy.rl.__main__ import main as rl\n"
        f"assert distil(['--config', {DISTIL!r}, '--out', {str(tmp_path / 'd')!r}, '--iterations', '1',\n"
        "               '--no-progress']) == 0\n"
        f"assert rl(['--config', {RL!r}, '--out', {str(tmp_path / 'r')!r}, '--iterations', '1',\n"
        "           '--no-progress']) == 0\n"
        "print(sorted(m for m in sys.modules if m == 'ray' or m.startswith('ray.')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-4000:]
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout
