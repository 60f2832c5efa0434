"""The distillation's rollouts as Ray tasks (``fly-g1 train --executor ray [--address HOST:PORT]``).

:class:`RayRolloutPool` has the interface of :class:`~fly_g1_policy.train.rollout.RolloutPool`. Each
episode to collect and each evaluation condition is one Ray task (1 CPU) running the local pool's own
functions (:func:`~fly_g1_policy.train.rollout.collect_episode`,
:func:`~fly_g1_policy.train.rollout.evaluate_condition`) in a Ray worker set up for the teacher once
(:func:`~fly_g1_policy.train.rollout.ensure_worker`). The tasks are pure functions of their arguments and
their results are gathered in task order, so a run gives the iterations of the local pool (losses,
parameters) for the same config and seed. A task whose worker or node dies is run again (Ray's
``max_retries``) with the same result. Without ``address`` a head on 127.0.0.1 with the run's worker
count of CPUs is started for the run and stopped after it.
"""

from __future__ import annotations

from typing import Any

from fly_g1_policy.core import Params
from fly_g1_policy.train.rollout import (
    Episode,
    EpisodeSpec,
    collect_episode,
    ensure_worker,
    evaluate_condition,
)
from fly_g1_sim.ray_cluster import OBJECT_STORE_MB, RaySession, worker_path

MAX_RETRIES = 3
"""Reruns of a task whose worker process or node died."""


def collect_task(teacher: tuple[str, str], params: Params, spec: EpisodeSpec) -> Episode:
    """The Ray task of one collected episode: ``teacher`` = (kind, checkpoint) of this worker's teacher."""
    ensure_worker(*teacher)
    return collect_episode(params, spec)


def evaluate_task(teacher: tuple[str, str], params: Params, condition: tuple[Any, ...]) -> dict[str, Any]:
    """The Ray task of one evaluation condition (the student alone; the worker's simulator)."""
    ensure_worker(*teacher)
    return evaluate_condition(params, condition)


class RayRolloutPool:
    """Collection and evaluation as Ray tasks on the cluster at ``address``, or on a loopback head of
    ``workers`` CPUs (at least 1) started here and stopped by :meth:`close`."""

    def __init__(
        self,
        workers: int,
        teacher_kind: str,
        teacher_checkpoint: str = "",
        address: str = "",
        max_retries: int = MAX_RETRIES,
        object_store_mb: int = OBJECT_STORE_MB,
    ) -> None:
        self.workers = int(workers)
        self._teacher = (teacher_kind, worker_path(teacher_checkpoint))
        self._session: RaySession | None = RaySession(address, max(self.workers, 1), object_store_mb)
        import ray

        self._ray = ray
        options = {"num_cpus": 1, "max_retries": int(max_retries)}
        self._collect = ray.remote(**options)(collect_task)
        self._evaluate = ray.remote(**options)(evaluate_task)

    def collect(self, params: Params, specs: list[EpisodeSpec]) -> list[Episode]:
        """One episode per spec, in the order of ``specs``."""
        ref = self._ray.put(params)  # sent once to the object store, not once per task
        return self._ray.get([self._collect.remote(self._teacher, ref, s) for s in specs])

    def evaluate(self, params: Params, conditions: list[tuple[Any, ...]]) -> list[dict[str, Any]]:
        """One metrics dict per condition, in the order of ``conditions``."""
        ref = self._ray.put(params)
        return self._ray.get([self._evaluate.remote(self._teacher, ref, tuple(c)) for c in conditions])

    def close(self) -> None:
        """Disconnect and stop the head started for the run (if any); safe to call twice."""
        if self._session is not None:
            self._session.close()
            self._session = None

    def __enter__(self) -> RayRolloutPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
