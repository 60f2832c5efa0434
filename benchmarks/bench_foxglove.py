"""Does the live Foxglove bridge drop messages under a lockstep episode driven as fast as it goes?

Usage: ``source env.sh && python benchmarks/bench_foxglove.py [--steps 1500] [--backlog N]``. Prints the
machine, then for one lockstep episode of ``--steps`` policy calls on flat (sim_node ``mode:=lockstep``,
answered by bench_ros.py's trivial responder in a separate process, as fast as the loop goes) with
foxglove_bridge running and one client of the protocol (test_support.foxglove_client) subscribed to /tf
and /joint_states:

- per topic, the messages sim_node published (one per observation stamp k = 0..steps; observation 0 may be
  re-sent until answered) against those the client received: frames, distinct stamps, missing stamps;
- the real-time factor of the episode as the client saw it (first to last stamp received);
- any line of the bridge's log that mentions dropping.

The client only stores each frame's stamp while it runs (decoding waits until the end), so it keeps up.
``--stall-s S`` makes it a slow client instead: it stops reading for S s once a third of the episode has
arrived, so the bridge's queue must absorb or drop what is published meanwhile. ``--backlog`` sets the
bridge's ``message_backlog`` (foxglove-sdk's per-client queue; the oldest message is dropped when it is
full). Every process runs on a random ROS_DOMAIN_ID with the loopback-only Fast DDS profile and is always
stopped.
"""

from __future__ import annotations

import argparse
import json
import re
import struct
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "test"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_ros import PERIOD, machine, ros_env, sim_cmd  # noqa: E402

from test_support.foxglove_client import FoxgloveClient  # noqa: E402
from test_support.processes import ProcessGroup  # noqa: E402

TOPICS = ("/tf", "/joint_states")
STAMP_OFFSET = {"/joint_states": 4, "/tf": 8}
"""Byte offset of the stamp (int32 sec, uint32 nanosec) in the CDR payload: after the 4-byte encapsulation
header; /tf's first transform's header follows the uint32 sequence length."""
QUIET_S = 3.0
"""(s) after the responder is done, collection ends once no frame arrived for this long."""


def stamp_step(topic: str, payload: bytes) -> int:
    sec, nsec = struct.unpack_from("<iI", payload, STAMP_OFFSET[topic])
    return round((sec + nsec * 1e-9) / PERIOD)


def bridge_cmd(backlog: int | None, qos_depth: int | None) -> list[str]:
    cmd = ["ros2", "run", "fly_g1_sim", "foxglove_bridge", "--ros-args", "-p", "port:=0"]
    if backlog is not None:
        cmd += ["-p", f"message_backlog:={backlog}"]
    if qos_depth is not None:
        cmd += ["-p", f"qos_depth:={qos_depth}"]
    return cmd


def run(
    group: ProcessGroup,
    env: dict[str, str],
    steps: int,
    backlog: int | None,
    qos_depth: int | None,
    stall_s: float,
) -> dict:
    sim = group.start(
        sim_cmd(
            mode="lockstep",
            terrain="flat",
            lockstep_timeout=1.0,
            end_on_termination=False,
            max_steps=steps,
            wait_for_policy=120.0,
            stats_period=5.0,
        ),
        env,
    )
    if not sim.wait_for_output("sim_node ready", timeout=60):
        raise RuntimeError("sim_node did not start:\n" + sim.output())
    bridge = group.start(bridge_cmd(backlog, qos_depth), env)
    if not bridge.wait_for_output("foxglove_bridge ready", timeout=60):
        raise RuntimeError("foxglove_bridge did not start:\n" + bridge.output())
    port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", bridge.output()).group(1))
    client = FoxgloveClient(f"ws://127.0.0.1:{port}")
    received: dict[str, list[tuple[float, int]]] = {t: [] for t in TOPICS}
    try:
        for topic in TOPICS:
            if not client.wait_for_channel(topic, timeout=30):
                raise RuntimeError(f"{topic} not advertised: {sorted(client.channels)}")
            client.subscribe(topic)
        # Observation 0 (and its /tf) is re-sent every 0.5 s until answered: once both arrived here, the
        # bridge's ROS subscriptions are matched and the episode can start.
        seen: set[str] = set()
        deadline = time.monotonic() + 60
        while seen != set(TOPICS):
            item = client.poll(max(0.1, deadline - time.monotonic()))
            if item is None:
                raise RuntimeError(f"no observation 0 through the bridge on {set(TOPICS) - seen}")
            topic, _, payload = item
            received[topic].append((time.monotonic(), stamp_step(topic, payload)))
            seen.add(topic)
        resp = group.start([sys.executable, str(ROOT / "benchmarks" / "bench_ros.py"), "--responder",
                            "--steps", str(steps)], env)  # fmt: skip
        raw: list[tuple[float, str, bytes]] = []
        last = time.monotonic()
        stall_at = len(TOPICS) * steps // 3 if stall_s > 0 else -1
        while resp.proc.poll() is None or time.monotonic() - last < QUIET_S:
            item = client.poll(0.2)
            if item is not None:
                last = time.monotonic()
                raw.append((last, item[0], item[2][:16]))
                if len(raw) == stall_at:
                    time.sleep(stall_s)  # the slow-client scenario (--stall-s)
        for t, topic, head in raw:
            received[topic].append((t, stamp_step(topic, head)))
    finally:
        client.close()
    line = next((x for x in resp.output().splitlines() if x.startswith("RESULT ")), None)
    result = json.loads(line[len("RESULT ") :]) if line else {"ok": False, "output": resp.output()}
    alive = bridge.proc.poll() is None
    group.stop(bridge)
    group.stop(sim)
    drops = [x for x in bridge.output().splitlines() if re.search(r"drop|lagg|slow", x, re.I)]
    return {"responder": result, "received": received, "bridge_alive": alive, "drop_lines": drops}


def report(steps: int, out: dict) -> None:
    res = out["responder"]
    print(
        f"responder: ok={res.get('ok')}, answered {res.get('answered')}, "
        f"wall {res.get('wall_s', float('nan')):.2f} s for {steps * PERIOD:.1f} s of sim time "
        f"(real-time factor {steps * PERIOD / res['wall_s'] if 'wall_s' in res else float('nan'):.2f}x, "
        "at the responder)"
    )
    expected = set(range(steps + 1))
    for topic in TOPICS:
        rec = out["received"][topic]
        stamps = {k for _, k in rec}
        missing = sorted(expected - stamps)
        first = min((t for t, k in rec if k == 1), default=None)
        end = min((t for t, k in rec if k == steps), default=None)
        rtf = (steps - 1) * PERIOD / (end - first) if first is not None and end is not None else float("nan")
        print(
            f"{topic}: published {steps + 1} distinct stamps (0..{steps}); received {len(rec)} frames, "
            f"{len(stamps & expected)} distinct stamps, missing {len(missing)}"
            + (f" (first missing: {missing[:10]})" if missing else "")
            + f"; real-time factor at the client (stamp 1 -> {steps}) {rtf:.2f}x"
        )
    print(f"bridge alive at the end: {out['bridge_alive']}")
    for line in out["drop_lines"][:10]:
        print(f"bridge log: {line}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500, help="lockstep policy calls (default 1500)")
    parser.add_argument("--backlog", type=int, default=None, help="bridge message_backlog (default: its own)")
    parser.add_argument("--qos-depth", type=int, default=None, help="bridge qos_depth (default: its own)")
    parser.add_argument("--stall-s", type=float, default=0.0, help="slow client: stop reading this long (s)")
    args = parser.parse_args()
    print(f"machine: {machine()}")
    print(
        f"steps {args.steps}, bridge message_backlog {args.backlog or 'default'}, "
        f"qos_depth {args.qos_depth or 'default'}, "
        f"client stall {args.stall_s} s"
    )
    env = ros_env()
    print(f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, profile {env['FASTRTPS_DEFAULT_PROFILES_FILE']}")
    group = ProcessGroup()
    try:
        out = run(group, env, args.steps, args.backlog, args.qos_depth, args.stall_s)
    finally:
        group.stop_all()
    report(args.steps, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
