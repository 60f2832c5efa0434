"""ROS throughput: sim_node's lockstep loop and realtime jitter, and the ROS study back end.

Usage: ``source env.sh && python benchmarks/bench_ros.py [--parts loop,study] [--steps 600]
[--realtime-s 10] [--publish-tf true|false|both] [--repeat N] [--record] [--study-only TEXT]
[--domain N]``.
Prints the machine, then (``--parts``, default all) ``loop``:

(a) lockstep: sim_node (``mode:=lockstep``) answered by the trivial responder policy (hold targets, one
    JointTargets per /joint_states, test_support.rosclient.Responder) running in a separate process:
    policy periods per wall second and the real-time factor over ``--steps`` periods (target >= 5x), as
    measured by the responder (observation 0 to observation N), and sim_node's own loop rate; with
    ``--record`` the graph is also recorded by ``ros2 bag record -a`` as in the study (the lockstep floor
    of the study's graph without a controller's work);
(b) realtime: sim_node (``mode:=realtime``) over ``--realtime-s``: achieved rate, period error p50/p99
    and missed deadlines from sim_node's own log line (wall time of each loop tick, the number that
    matters for the deadline; target p99 < 2 ms), and the inter-arrival period error of /joint_states
    at a subscriber in this process (includes DDS delivery and the subscriber's executor).

and ``study``:

(c) the study's planned runs whose id contains ``--study-only`` (default ``flat``: 9 T_graph intact, 3
    of them probed, 9 reference and 3 T_graph reset runs, the shipped checkpoints), first headless in
    one process (``fly-g1 study --workers 0``, the baseline), then through the ROS back end (``fly-g1
    study --backend ros``: one live lockstep graph per group, reset between episodes): per back end
    the episodes, simulated time (policy calls / 50 Hz), wall of the whole command (start-up, graph
    start-up and bag reading included), real-time factor (simulated / wall) and episodes per wall
    second, the ROS back end's factor over its summed episode walls (reset to the end of the episode),
    the ratio ROS / headless, and whether the ROS records agree with the headless ones
    (:func:`fly_g1_study.compare.compare_dirs`: exact keys, derived measures, probe lines).

``--publish-tf`` sets sim_node's ``publish_tf`` (default true, sim_node's own default: /tf every call and
the latched /tf_static, /robot_description and terrain markers); ``both`` runs (a) and (b) with false and
true alternately, ``--repeat`` times each, and prints every run and the change of the medians from false to
true (the cost of the visualisation topics).

(a) and (b) use ``end_on_termination:=false`` so physics runs every period (the hold targets tip the robot
over at ~1.4 s). Every process runs on ROS_DOMAIN_ID ``--domain`` (default a random one) with the
loopback-only Fast DDS profile, like the tests' ``ros_env`` fixture, and is always stopped (the study's
graphs by the back end itself).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "test"))

from test_support.processes import ProcessGroup  # noqa: E402

PERIOD = 0.02
STATS = re.compile(
    r"rate ([\d.]+) Hz, period error p50 ([\d.na]+) ms p99 ([\d.na]+) ms max ([\d.na]+) ms, "
    r"missed deadlines (\d+) of (\d+)"
)


def ros_env(domain: int = 0) -> dict[str, str]:
    """This environment on ROS_DOMAIN_ID ``domain`` (0: a random one) with the loopback-only profile."""
    env = os.environ.copy()
    env["ROS_DOMAIN_ID"] = str(domain or random.randint(1, 101))
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(ROOT / "ros" / "fastdds_loopback.xml")
    env["FASTDDS_DEFAULT_PROFILES_FILE"] = env["FASTRTPS_DEFAULT_PROFILES_FILE"]
    for var in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS"):
        env.pop(var, None)
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = ""
    if hasattr(os, "getloadavg"):
        load = ", load avg " + " ".join(f"{v:.2f}" for v in os.getloadavg())
    return f"{model}, {os.cpu_count()} CPUs ({usable} usable){load}, Python {platform.python_version()}"


def sim_cmd(**params) -> list[str]:
    cmd = ["ros2", "run", "fly_g1_sim", "sim_node", "--ros-args"]
    for key, value in params.items():
        cmd += ["-p", f"{key}:={str(value).lower() if isinstance(value, bool) else value}"]
    return cmd


def last_stats(text: str) -> dict[str, float] | None:
    found = STATS.findall(text)
    if not found:
        return None
    rate, p50, p99, mx, missed, ticks = found[-1]
    return {
        "rate_hz": float(rate),
        "p50_ms": float(p50),
        "p99_ms": float(p99),
        "max_ms": float(mx),
        "missed": int(missed),
        "ticks": int(ticks),
    }


# ---------------------------------------------------------------------------------------------- responder
def run_responder(steps: int, timeout: float) -> int:
    """Child process: answer observations 0..steps-1 until observation ``steps`` arrives; print JSON."""
    from test_support.rosclient import Responder, RosClient, hold_targets, stamp_sec

    hold = hold_targets()
    with RosClient(dict(os.environ)) as ros:
        responder = Responder(ros, lambda step, _obs: None if step >= steps else hold)
        obs = responder.observations

        def reached() -> bool:
            last = obs.last()
            return last is not None and round(stamp_sec(last.header.stamp) / PERIOD) >= steps

        ok = ros.wait_until(reached, timeout=timeout, interval=0.005)
        items = obs.items
    first = min((t for t, m in items if stamp_sec(m.header.stamp) == 0.0), default=None)
    last = min((t for t, m in items if round(stamp_sec(m.header.stamp) / PERIOD) >= steps), default=None)
    out = {"ok": ok, "answered": responder.answered, "observations": len(items)}
    if ok and first is not None and last is not None:
        out["wall_s"] = last - first
    print("RESULT " + json.dumps(out), flush=True)
    return 0 if ok else 1


# ---------------------------------------------------------------------------------------------- benchmarks
def bench_lockstep(
    group: ProcessGroup, env: dict[str, str], steps: int, publish_tf: bool, record: bool = False
) -> dict[str, float]:
    """Prints (a); returns its figures (empty when it failed). ``record``: the graph is also recorded by
    ``ros2 bag record -a`` (the study's recorder), started first; the responder, whose first answer starts
    the loop, starts once the recorder has subscribed to the sim's observation topics."""
    rec, bag_dir = None, None
    if record:
        bag_dir = tempfile.TemporaryDirectory(prefix="fly_g1_bench_loop_")
        rec = group.start(["ros2", "bag", "record", "-a", "-o", str(Path(bag_dir.name) / "bag")], env)
        if not rec.wait_for_output("recording to", timeout=60):
            raise RuntimeError("recorder did not start:\n" + rec.output())
    sim = group.start(
        sim_cmd(
            mode="lockstep",
            lockstep_timeout=1.0,
            end_on_termination=False,
            stats_period=1.0,
            publish_tf=publish_tf,
        ),
        env,
    )
    if not sim.wait_for_output("sim_node ready", timeout=60):
        raise RuntimeError("sim_node did not start:\n" + sim.output())
    if rec is not None:
        from fly_g1_sim.bridge import TOPIC_IMU, TOPIC_JOINT_STATES, TOPIC_ODOM

        for topic in (TOPIC_JOINT_STATES, TOPIC_IMU, "/clock", TOPIC_ODOM):
            if not rec.wait_for_output(f"subscribed to {topic} ", timeout=60):
                raise RuntimeError(f"recorder did not subscribe to {topic}:\n" + rec.output())
    resp = group.start([sys.executable, __file__, "--responder", "--steps", str(steps)], env)
    resp.proc.wait(timeout=120 + steps * 0.1)
    line = next((x for x in resp.output().splitlines() if x.startswith("RESULT ")), None)
    if line is None:
        raise RuntimeError("responder gave no result:\n" + resp.output() + "\n" + sim.output())
    res = json.loads(line[len("RESULT ") :])
    group.stop(sim)
    if rec is not None:
        group.stop(rec)
        bag_dir.cleanup()
    s = last_stats(sim.output())
    recorded = ", recorded by ros2 bag record -a" if record else ""
    print(f"(a) lockstep, publish_tf {str(publish_tf).lower()}, trivial responder in a separate process"
          f"{recorded}, {steps} policy periods:")  # fmt: skip
    if not res.get("ok") or "wall_s" not in res:
        print(f"    FAILED: {res}; sim_node's last timing line: {s}")
        return {}
    wall = res["wall_s"]
    rate = steps / wall
    rtf = steps * PERIOD / wall
    verdict = "meets" if rtf >= 5.0 else "MISSES"
    print(
        f"    {rate:.1f} policy periods per wall second, real-time factor {rtf:.2f}x "
        f"({verdict} the >= 5x target); wall {wall:.2f} s for {steps * PERIOD:.1f} s of sim time"
    )
    print(
        f"    responder answered {res['answered']} observations (received {res['observations']}) "
        f"(measured at the responder: observation 0 -> observation {steps} receipt)"
    )
    if s is not None:
        print(
            f"    sim_node's own log: loop rate {s['rate_hz']:.1f} Hz, missed deadlines {s['missed']} "
            f"of {s['ticks']}"
        )
    return {"lockstep periods/s": rate, "lockstep real-time factor": rtf}


def bench_realtime(
    group: ProcessGroup, env: dict[str, str], seconds: float, publish_tf: bool
) -> dict[str, float]:
    """Prints (b); returns its figures (empty when it failed)."""
    from sensor_msgs.msg import JointState

    from test_support.rosclient import RosClient

    sim = group.start(
        sim_cmd(
            mode="realtime",
            hold_for_policy=False,
            end_on_termination=False,
            stats_period=seconds,
            publish_tf=publish_tf,
        ),
        env,
    )
    if not sim.wait_for_output("sim_node ready", timeout=60):
        raise RuntimeError("sim_node did not start:\n" + sim.output())
    with RosClient(env) as ros:
        states = ros.collect("/joint_states", JointState)
        ros.wait_until(lambda: len(states) > 0, timeout=20)
        states.clear()
        sim.wait_for_output("realtime: step", timeout=seconds + 20)
        arrivals = np.array([t for t, _ in states.items])
    group.stop(sim)
    s = last_stats(sim.output())
    print(f"(b) realtime, publish_tf {str(publish_tf).lower()}, {seconds:.0f} s:")
    if s is None:
        print("    FAILED: no timing line in sim_node's log\n" + sim.output())
        return {}
    verdict = "meets" if s["p99_ms"] < 2.0 else "MISSES"
    print(
        f"    sim_node's own log (loop tick wall times, {s['ticks']} ticks since start): rate "
        f"{s['rate_hz']:.2f} Hz, period error p50 {s['p50_ms']:.3f} ms p99 {s['p99_ms']:.3f} ms "
        f"max {s['max_ms']:.3f} ms ({verdict} the p99 < 2 ms target), missed deadlines {s['missed']}"
    )
    out = {
        "realtime rate Hz": s["rate_hz"],
        "realtime period error p50 ms": s["p50_ms"],
        "realtime period error p99 ms": s["p99_ms"],
        "realtime missed deadlines": float(s["missed"]),
    }
    if arrivals.size > 2:
        periods = np.diff(arrivals)
        err = np.abs(periods - PERIOD) * 1e3
        print(
            f"    at a subscriber in this process (/joint_states arrival, {arrivals.size} messages): rate "
            f"{1.0 / periods.mean():.2f} Hz, period error p50 {np.percentile(err, 50):.3f} ms "
            f"p99 {np.percentile(err, 99):.3f} ms max {err.max():.3f} ms"
        )
        out["subscriber rate Hz"] = 1.0 / periods.mean()
        out["subscriber period error p99 ms"] = float(np.percentile(err, 99))
    return out


def timed_study(out: Path, env: dict[str, str], only: str, *extra: str) -> float:
    """Wall seconds of ``fly-g1 study --out out --only only [extra]`` (no progress bar)."""
    cmd = [sys.executable, "-m", "fly_g1_study.main", "study", "--out", str(out), "--only", only, *extra]
    start = time.perf_counter()
    subprocess.run([*cmd, "--no-progress"], env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def bench_study(env: dict[str, str], only: str) -> None:
    """Prints (c)."""
    from fly_g1_study.compare import compare_dirs, timing
    from fly_g1_study.records import read_jsonl

    study_env = dict(env, FLY_G1_STUDY_DOMAIN=env["ROS_DOMAIN_ID"])
    with tempfile.TemporaryDirectory(prefix="fly_g1_bench_study_") as tmp:
        walls = {
            "headless": timed_study(Path(tmp) / "headless", study_env, only, "--workers", "0"),
            "ros": timed_study(Path(tmp) / "ros", study_env, only, "--backend", "ros"),
        }
        rows = {name: read_jsonl(Path(tmp) / name / "results.jsonl") for name in walls}
        agree = compare_dirs(Path(tmp) / "ros", Path(tmp) / "headless")
        bags = len({r["bag"] for r in rows["ros"]})
    print(f"(c) study runs containing '{only}', headless in one process, then the ROS back end:")
    rtf = {}
    for name, wall in walls.items():
        t = timing(rows[name])
        rtf[name] = t["sim_s"] / wall
        print(
            f"    {name:<8}: {t['runs']} episodes, {t['calls']} calls = {t['sim_s']:.1f} s simulated, wall "
            f"{wall:.1f} s: real-time factor {rtf[name]:.2f}x, {t['runs'] / wall:.3f} episodes/s"
        )
    t = timing(rows["ros"])
    verdict = "meets" if rtf["ros"] >= 5.0 else "MISSES"
    print(
        f"    ros: {bags} graphs (one bag each); over its summed episode walls {t['run_wall_s']:.1f} s "
        f"(reset to end) {t['run_rtf']:.2f}x; whole command {rtf['ros']:.2f}x ({verdict} the >= 5x target), "
        f"{rtf['ros'] / rtf['headless']:.2f} of headless"
    )
    r, p = agree["rows"], agree["probes"]
    print(
        f"    ros vs headless records: {r['matched']} rows matched, exact keys differ in "
        f"{len(r['exact_differ'])}, derived measures in {len(r['close_differ'])}, unmatched "
        f"{len(r['only_a'])} / {len(r['only_b'])}; probe lines {p['lines_a']} vs {p['lines_b']}, "
        f"{p['identical']} identical"
    )


def compare(runs: dict[bool, list[dict[str, float]]]) -> None:
    """The medians over the runs with publish_tf false and true, and the change from false to true."""
    print(f"publish_tf false -> true, medians of {len(runs[False])} and {len(runs[True])} runs:")
    for key in runs[False][0] if runs[False] else []:
        off = [r[key] for r in runs[False] if key in r]
        on = [r[key] for r in runs[True] if key in r]
        if not off or not on:
            continue
        a, b = float(np.median(off)), float(np.median(on))
        change = f"{(b - a) / a * 100.0:+.1f} %" if a else "n/a"
        listed = " ".join(f"{v:.3f}" for v in off) + " | " + " ".join(f"{v:.3f}" for v in on)
        print(f"    {key}: {a:.3f} -> {b:.3f} ({change}); runs off | on: {listed}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--parts", default="loop,study", help="comma-separated: loop ((a) and (b)), study ((c))"
    )
    parser.add_argument("--steps", type=int, default=600, help="lockstep policy periods (default 600)")
    parser.add_argument("--realtime-s", type=float, default=10.0, help="realtime run length (default 10 s)")
    parser.add_argument(
        "--publish-tf", choices=("true", "false", "both"), default="true", help="sim_node's publish_tf"
    )
    parser.add_argument("--repeat", type=int, default=1, help="runs per publish_tf value (default 1)")
    parser.add_argument(
        "--record", action="store_true", help="(a): the graph also recorded by ros2 bag record -a"
    )
    parser.add_argument(
        "--study-only", default="flat", help="(c): the planned runs whose id contains this (default flat)"
    )
    parser.add_argument("--domain", type=int, default=0, help="ROS_DOMAIN_ID (default: a random one)")
    parser.add_argument("--responder", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.responder:
        return run_responder(args.steps, timeout=30 + args.steps * 0.05)
    parts = set(args.parts.split(","))
    if not parts <= {"loop", "study"}:
        parser.error(f"--parts: unknown {sorted(parts - {'loop', 'study'})}")
    print(f"machine: {machine()}")
    env = ros_env(args.domain)
    print(f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, profile {env['FASTRTPS_DEFAULT_PROFILES_FILE']}")
    for var in ("ROS_DOMAIN_ID", "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"):
        os.environ[var] = env[var]  # this process's own participant (b) joins the same domain
    if "loop" in parts:
        values = {"true": [True], "false": [False], "both": [False, True]}[args.publish_tf]
        runs: dict[bool, list[dict[str, float]]] = {False: [], True: []}
        group = ProcessGroup()
        try:
            for _ in range(args.repeat):
                for publish_tf in values:  # alternating, so a change of the machine's load hits both alike
                    figures = bench_lockstep(group, env, args.steps, publish_tf, args.record)
                    figures.update(bench_realtime(group, env, args.realtime_s, publish_tf))
                    runs[publish_tf].append(figures)
        finally:
            group.stop_all()
        if args.publish_tf == "both":
            compare(runs)
    if "study" in parts:
        bench_study(env, args.study_only)
    return 0


if __name__ == "__main__":
    sys.exit(main())
