"""The Ray executor of the headless back end (``fly-g1 study --executor ray [--address HOST:PORT]``).

Each planned run without a row is one Ray task that plays the episode with the local pool's
:func:`fly_g1_study.headless.play_planned` and returns its row, arrays and probe lines; the driver alone
writes them, with the local executor's :func:`fly_g1_study.headless.write_episode` (episode file, probe
lines) and then the row, as each task finishes. A task whose worker or node dies is run again (Ray's
``max_retries``); since nothing is written before its result reaches the driver, a retried run is written
once. Without ``address`` a head node on 127.0.0.1 is started for the study and stopped after it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from fly_g1_sim.ray_cluster import RaySession, worker_path
from fly_g1_study.headless import (
    PlayedEpisode,
    ensure_worker,
    pending_runs,
    play_planned,
    progress_bar,
    write_episode,
)
from fly_g1_study.protocol import PlannedRun
from fly_g1_study.records import append_jsonl


def play_task(run: PlannedRun, depth_value: float, controllers: dict[str, str]) -> PlayedEpisode:
    """The Ray task: set this worker up for ``controllers`` once, then play ``run`` (writes nothing)."""
    ensure_worker(controllers)
    return play_planned(run, depth_value)


def absolute_checkpoints(controllers: dict[str, str]) -> dict[str, str]:
    """The controllers' checkpoint paths for Ray workers (:func:`fly_g1_sim.ray_cluster.worker_path`)."""
    return {k: worker_path(v) for k, v in controllers.items()}


def run_ray(
    runs: list[PlannedRun],
    out: Path,
    controllers: dict[str, str],
    depth_value: float,
    address: str = "",
    num_cpus: int = 2,
    object_store_mb: int = 256,
    max_retries: int = 3,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run every planned run without a row in ``results.jsonl`` as a Ray task (1 CPU each) on the
    cluster at ``address``, or on a head node of ``num_cpus`` CPUs and ``object_store_mb`` MiB of object
    store started for this call; append the rows as the tasks finish and return them."""
    todo = pending_runs(runs, out)
    if not todo:
        return []
    checkpoints = absolute_checkpoints(controllers)
    rows: list[dict[str, Any]] = []
    bar = progress_bar(len(runs), len(todo), progress)

    def done(played: PlayedEpisode) -> None:
        row = write_episode(out, played)
        append_jsonl(out / "results.jsonl", row)
        rows.append(row)
        bar.update(1)

    try:
        map_ray(
            play_task,
            [(r, depth_value, checkpoints) for r in todo],
            done,
            address=address,
            num_cpus=num_cpus,
            object_store_mb=object_store_mb,
            max_retries=max_retries,
        )
    finally:
        bar.close()
    return rows


def map_ray(
    task: Callable[..., Any],
    calls: list[tuple[Any, ...]],
    on_result: Callable[[Any], None],
    address: str = "",
    num_cpus: int = 2,
    object_store_mb: int = 256,
    max_retries: int = 3,
) -> None:
    """Run ``task(*args)`` for each ``args`` of ``calls`` as a Ray task (1 CPU, ``max_retries`` reruns
    when its worker or node dies) on the cluster at ``address``, or on a head node of ``num_cpus`` CPUs and
    ``object_store_mb`` MiB started for this call and stopped after it; ``on_result`` gets each task's
    result in the driver as it finishes (any order). On an error the pending tasks are cancelled."""
    pending: dict[Any, tuple[Any, ...]] = {}
    with RaySession(address, num_cpus, object_store_mb):  # the head's logs are kept when the run failed
        import ray

        try:
            remote = ray.remote(num_cpus=1, max_retries=int(max_retries))(task)
            pending = {remote.remote(*args): args for args in calls}
            while pending:
                (ref,), _ = ray.wait(list(pending), num_returns=1)
                pending.pop(ref)
                on_result(ray.get(ref))
        finally:
            for ref in pending:  # cancelled before the session disconnects
                ray.cancel(ref, force=True)
