"""R1's rollout workers as Ray actors (``python -m fly_g1_policy.rl --executor ray [--address HOST:PORT]``).

:class:`RayWorkerPool` has the interface of :class:`~fly_g1_policy.rl.workers.WorkerPool`. Worker ``w`` is
a Ray actor (1 CPU) holding a :class:`~fly_g1_policy.rl.workers.RolloutWorker` built with the pipe
worker's arguments (``cfg``, ``w``), so with its seeds; ``rollout(job)`` is its remote method, and the
samples are gathered in worker order: a run gives the iterations of the local pool for the same config and
seed. An actor lost with its node is restarted (Ray's ``max_restarts``) from its constructor, on a node
with a free CPU, and its rollout in flight is run again there (``max_task_retries=-1``: retried while the
actor is unavailable, until it is back or lost for good). The run goes on, but that worker's episodes
restart (new first episodes from its seeds), so from that iteration on the run is no longer identical to
the local one. Without ``address`` a head on 127.0.0.1 with ``cfg.workers`` CPUs is started for the run
and stopped after it.
"""

from __future__ import annotations

from typing import Any

from fly_g1_policy.rl.workers import RolloutWorker
from fly_g1_policy.schemas import RLConfig
from fly_g1_sim.ray_cluster import OBJECT_STORE_MB, RaySession

MAX_RESTARTS = 3
"""Restarts of an actor whose process or node died; past them the run fails (ActorDiedError)."""


class RayWorkerPool:
    """``cfg.workers`` rollout actors on the cluster at ``address``, or on a loopback head of
    ``cfg.workers`` CPUs started here; :meth:`close` ends the actors and stops that head."""

    def __init__(
        self,
        cfg: RLConfig,
        address: str = "",
        max_restarts: int = MAX_RESTARTS,
        object_store_mb: int = OBJECT_STORE_MB,
    ) -> None:
        workers = int(cfg.workers)
        self._session: RaySession | None = RaySession(address, max(workers, 1), object_store_mb)
        import ray

        self._ray = ray
        actor = ray.remote(num_cpus=1, max_restarts=int(max_restarts), max_task_retries=-1)(RolloutWorker)
        self.actors = [actor.remote(cfg, w) for w in range(workers)]

    def rollout(self, job: dict[str, Any]) -> list[dict[str, Any]]:
        """Every worker's samples of ``job`` (:meth:`RolloutWorker.rollout`), in worker order;
        RuntimeError naming the worker where its rollout raised."""
        ray = self._ray
        ref = ray.put(job)  # the actor's weights go to the object store once, not once per worker
        refs = [a.rollout.remote(ref) for a in self.actors]
        out = []
        for w, r in enumerate(refs):
            try:
                out.append(ray.get(r))
            except ray.exceptions.RayTaskError as exc:
                raise RuntimeError(f"rollout worker {w} failed:\n{exc}") from exc
        return out

    def close(self) -> None:
        """Disconnect (which ends this driver's actors) and stop the head started for the run (if any);
        safe to call twice."""
        self.actors = []
        if self._session is not None:
            self._session.close()
            self._session = None
