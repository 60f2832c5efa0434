"""A burst of concurrent ~/reset calls to a lockstep sim_node: every call is answered within a bounded
time and counted on ~/input_stats."""

from __future__ import annotations

import json
import time

import pytest

pytestmark = pytest.mark.ros

CALLS = 50
BOUND = 60.0  # s for all answers: generous for a loaded 2-core machine (a reset takes ~30 ms)


def test_every_call_of_a_reset_burst_is_answered_and_counted(ros_env, procs, ros):
    from fly_g1_msgs.srv import Reset
    from std_srvs.srv import Trigger

    from test_support.rosclient import Responder

    sim = procs.start_node(
        "sim_node", ros_env, "sim_node ready", mode="lockstep", lockstep_timeout=1.0,
        end_on_termination=False,
    )  # fmt: skip
    responder = Responder(ros)
    assert ros.wait_until(lambda: responder.answered > 0, timeout=30), sim.output()
    clients = [ros.node.create_client(Reset, "/sim_node/reset") for _ in range(CALLS)]
    assert all(c.wait_for_service(timeout_sec=30) for c in clients), sim.output()
    start = time.monotonic()
    futures = [
        c.call_async(Reset.Request(terrain="flat", speed=(0.3, 0.5)[k % 2])) for k, c in enumerate(clients)
    ]
    done = ros.wait_until(lambda: all(f.done() for f in futures), timeout=BOUND)
    answered = sum(f.done() for f in futures)
    assert done, f"{answered} of {CALLS} reset calls answered in {BOUND:g} s\n{sim.output()[-3000:]}"
    results = [f.result() for f in futures]
    refused = [r.message for r in results if not r.success]
    assert all("busy" in m for m in refused), refused
    stats = json.loads(ros.call(Trigger, "/sim_node/input_stats", Trigger.Request(), 20).message)
    assert stats["~/reset"]["received"] == CALLS and stats["~/reset"]["rejected"] == len(refused), stats
    print(f"{CALLS} calls answered in {time.monotonic() - start:.1f} s, {len(refused)} refused as busy")
