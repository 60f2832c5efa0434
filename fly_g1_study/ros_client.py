"""The study process's own ROS client, and the probed-episode driver of the ROS back end.

:class:`GraphClient` is one hidden rclpy node in its own Context (so it never touches a global rclpy
state of the caller) on a given ROS_DOMAIN_ID, spun by a SingleThreadedExecutor in a background thread
(rclpy 7.1's MultiThreadedExecutor costs ~10x more per callback, rclpy issue #1452); :meth:`GraphClient.call`
is a blocking service call with a timeout. The DDS profile comes from the environment (source env.sh).

:func:`drive_episode` runs one episode of a paused lockstep ``sim_node`` with ``~/step_simulation``, for
a probed run in blocks of ``every`` policy calls, probing right after each call t = 0, every, 2 every, ...
(before the sim steps past it), as the headless back end does: the probe at step t is eq. 5 at the inputs
of call t. :func:`probe_blocks` is its pure schedule.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any

SRV_STEP = "/sim_node/step_simulation"


class GraphClient:
    """One hidden rclpy node in its own Context on ``domain_id``, spun in a background thread.

    Always :meth:`close` it (or use ``with``), also after a failure.
    """

    def __init__(self, domain_id: int, name: str = "", hidden: bool = True) -> None:
        """``hidden``: no parameter services and no /rosout (a tool's node, not part of the graph)."""
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        rclpy.init(args=[], context=self.context, domain_id=int(domain_id))  # not sys.argv
        self.node: Any = None
        self.executor: Any = None
        self._thread: threading.Thread | None = None
        self._clients: dict[str, Any] = {}
        try:
            options = {"start_parameter_services": False, "enable_rosout": False} if hidden else {}
            self.node = rclpy.create_node(
                name or f"_fly_g1_study_client_{os.getpid()}", context=self.context, **options
            )
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
            self._thread = threading.Thread(target=self._spin, name="study_client_spin", daemon=True)
            self._thread.start()
        except BaseException:
            self.close()
            raise

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except (ExternalShutdownException, RuntimeError):
            pass  # the context was shut down under us: close() is running

    def call(self, srv_type: Any, name: str, request: Any, timeout: float) -> Any:
        """The answer of service ``name`` to ``request``; waits for the service and the answer (each within
        ``timeout`` seconds, together at most ``timeout``), else raises TimeoutError."""
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        end = time.monotonic() + timeout
        if not client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f"service {name} not available within {timeout:g} s")
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(max(0.0, end - time.monotonic())):
            future.cancel()
            raise TimeoutError(f"no answer from {name} within {timeout:g} s")
        return future.result()

    def close(self) -> None:
        if self.context.ok():
            self.context.try_shutdown()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self.executor is not None:
            self.executor.shutdown(timeout_sec=1.0)
        if self.node is not None:
            self.node.destroy_node()
        self.context.try_shutdown()

    def __enter__(self) -> GraphClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def probe_blocks(every: int, calls: int) -> list[tuple[int, int]]:
    """(probe step t, calls to advance after it) for an episode of ``calls`` policy calls probed at every
    ``every``-th call: [(0, every), (every, every), ..., (t_last, calls - t_last)] (every >= 1)."""
    if every < 1:
        raise ValueError(f"probe interval must be >= 1 call, got {every}")
    return [(t, min(every, calls - t)) for t in range(0, calls, every)]


def drive_episode(
    client: GraphClient, calls: int, timeout: float, probe_every: int = 0, episode_timeout: float = 0.0
) -> tuple[list[dict[str, Any]], float]:
    """Run a paused lockstep sim_node's episode through its ``calls`` policy calls with
    ``~/step_simulation``; with ``probe_every`` > 0, probe right after each call t = 0, probe_every, ...
    through ``/fly_g1/intervention/probe``.

    Per block (one block of ``calls`` without probes): ``~/step_simulation`` with 0 steps (answers once the
    policy has made call t; at t = 0 the sim first re-sends observation 0, after its ``wait_for_subscriber``
    has matched), the probe (must report step t), then ``~/step_simulation`` with the block's calls. The
    sim is never un-paused, so call 0 is made once per observation 0 sent (un-pausing would re-send it). A
    call that ends the episode (termination) ends the driving; the probe of a step the episode did not
    reach is not made (headless makes no call there either). At the end the sim must report the episode
    over (RuntimeError otherwise); every call waits at most ``timeout`` seconds (a block of n calls
    ``timeout`` + 2 s per call), all of them together at most ``episode_timeout`` seconds (0: no bound),
    else TimeoutError.

    Returns:
        The probe lines ``{"step", "kinds", "delta"}`` in step order (kinds in KINDS order, delta = raw
        action inf-norm per kind) and the wall seconds spent in the probe calls.
    """
    from fly_g1_msgs.srv import Probe, StepSimulation

    from fly_g1_policy.intervention_names import SRV_PROBE

    end = time.monotonic() + episode_timeout if episode_timeout > 0 else float("inf")

    def call(srv_type: Any, name: str, request: Any, wait: float) -> Any:
        left = end - time.monotonic()
        if left <= 0:
            raise TimeoutError(f"episode did not end within {episode_timeout:g} s")
        return client.call(srv_type, name, request, min(wait, left))

    lines: list[dict[str, Any]] = []
    probe_s = 0.0
    for t, n in probe_blocks(probe_every or calls, calls):
        res = call(StepSimulation, SRV_STEP, StepSimulation.Request(steps=0), timeout)
        if not res.success:
            if "episode is over" in res.message:
                break  # terminated at the end of the previous block
            raise RuntimeError(f"sim_node at step {t}: {res.message}")
        if probe_every:
            t0 = time.perf_counter()
            pr = call(Probe, SRV_PROBE, Probe.Request(), timeout)
            probe_s += time.perf_counter() - t0
            if not pr.success or int(pr.step) != t:
                raise RuntimeError(f"probe at step {t} failed or misaligned: step {pr.step}, {pr.message}")
            lines.append({"step": t, "kinds": list(pr.kinds), "delta": [float(d) for d in pr.delta]})
        res = call(StepSimulation, SRV_STEP, StepSimulation.Request(steps=n), timeout + 2.0 * n)
        if not res.success:
            break  # the episode ended inside the block
    res = call(StepSimulation, SRV_STEP, StepSimulation.Request(steps=0), timeout)
    if res.success or "episode is over" not in res.message:
        raise RuntimeError(f"the episode is not over after {calls} calls: {res.message}")
    return lines, probe_s
