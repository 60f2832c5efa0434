"""The ROS-graph back end of the study: one live lockstep graph per group of runs, reset between episodes.

Groups: the planned runs without a row, grouped (in plan order) by what a graph fixes when it starts: the
controller (and its checkpoint) and the motor-state reset flag (:func:`plan_graphs`; the study's groups:
T_graph intact, the reference, T_graph reset). Per group one graph:
``ros2 bag record -a`` (controller and reset flag in the bag's custom_data), ``sim_node`` (lockstep,
paused, the first run's condition, ``publish_tf`` false: the records need no /tf), ``policy_node``
(the group's controller, ``command_vx`` of the first run, the motor-state reset on from the first call
for reset runs, substitution depth = the study's probe depth) and, where a run of the group is probed,
``intervention_node`` (idle during the other runs: probes are counterfactual and change no state), all
started at once: the sim sends nothing before the first step, and that waits until the recorder has
subscribed to every topic of the graph. Then the study's own client
(:mod:`fly_g1_study.ros_client`, no ``ros2`` CLI per call) drives the episodes one after another:
for every run after the first, ``/policy_node/set_condition`` (the run's command and, for a privileged
controller, terrain: in force before the sim publishes anything of the new episode, so no call depends on
the order in which /cmd_vel, /fly_g1/events and observation 0 arrive) and then ``/sim_node/reset``; each
episode is advanced, never un-paused, with ``~/step_simulation`` (all calls in one block, or for a
probed run in blocks of ``probe_every`` calls with ``/fly_g1/intervention/probe`` right after each call
t = 0, probe_every, ...: the headless probes) until the sim reports it over.

No message of one episode reaches the next: policy_node starts a new episode (controller state, previous
action, half-paired observations) on every t = 0 observation; sim_node's lockstep core drops targets that
do not answer the current observation (:class:`fly_g1_sim.lockstep.TargetsVerdict` STALE: the answer to
the previous episode's last observation arriving after the reset) and after ``~/reset`` holds the spawn
targets until call 0 of the new episode is answered (an answer to the previous episode's observation 0,
which carries the same step and stamp, cannot arrive then: the policy's answers reach the sim in the order
sent, and its answer to observation 1 came after them); the bag is cut into episodes per topic
(:func:`fly_g1_study.bag_episode.split_episodes`), and every episode's condition must match its run.

Bags and records: one bag per graph, ``bags/<group>-<NN>`` (NN: the next free number; a bag that no row
refers to is left by a graph that did not finish and is removed when the study resumes). When the graph
has stopped (every process with SIGINT, also on failure and on SIGINT/SIGTERM of the study) the bag is
read and per finished episode, in plan order, the episode arrays go to ``episodes/<run>.npz``, the probe
lines to ``probes.jsonl`` and then the row (``bag``, ``bag_episode``: its index in the bag) to
``results.jsonl`` (the headless order; a resumed study first drops the probe lines of runs without a
row). A graph that fails or is interrupted still writes its finished episodes before the error goes on,
so a resumed study reruns only the runs without a row. A run whose episode came out incomplete in the
bag (a recorder subscription matched late under heavy CPU load; the lockstep episode is deterministic,
so a redo records the same episode) is redone in a new graph, up to study.yaml ``ros.retries`` times.
Every process runs in this environment (source env.sh: loopback-only DDS profile) with
``ROS_DOMAIN_ID`` from ``FLY_G1_STUDY_DOMAIN`` (default: the current one). Time limits and the settle
time before the first step: study.yaml ``ros``.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fly_g1_sim.bridge import TOPIC_CORE_STATE, TOPIC_EVENTS, TOPIC_JOINT_STATES, TOPIC_ODOM, TOPIC_TARGETS
from fly_g1_sim.episode import load_protocol
from fly_g1_sim.robot import robot_params
from fly_g1_study.metrics import extra_measures, robot_mass
from fly_g1_study.protocol import PlannedRun, checkpoint_identity
from fly_g1_study.records import RecordError, append_jsonl, drop_partial_probes, resume_rows, save_episode
from fly_g1_study.schemas import StudyConfig

REQUIRED_TOPICS = (TOPIC_EVENTS, TOPIC_JOINT_STATES, TOPIC_ODOM, TOPIC_TARGETS)


HELD_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})
"""Held back in the study process while a graph process starts (:func:`start_process`)."""


def _unblock_held_signals() -> None:
    """In the child between fork and exec: the signal mask and ignored dispositions are inherited across
    exec, so a process started with SIGINT held back, or from a study that ignores SIGINT (one started in
    the background by a non-interactive shell, where Python then keeps SIGINT ignored), would ignore the
    SIGINT that :meth:`GraphProcess.stop` sends. The child gets the default action of both signals."""
    for sig in HELD_SIGNALS:
        signal.signal(sig, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, HELD_SIGNALS)


class GraphProcess:
    """A started ROS process with its log file; :meth:`stop` is idempotent and always reaps it."""

    def __init__(self, cmd: list[str], env: dict[str, str], log_dir: Path, name: str) -> None:
        self.name = name
        self.log = log_dir / f"{name}.log"
        self._file = self.log.open("w")
        self.proc = subprocess.Popen(
            cmd,
            env=env,
            stdout=self._file,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=_unblock_held_signals,
        )

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def wait_text(self, needles: tuple[str, ...], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            out = self.text()
            if all(n in out for n in needles):
                return True
            if self.proc.poll() is not None:
                return False
            time.sleep(0.1)
        return False

    def stop(self, grace: float = 10.0) -> int | None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(grace)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._file.close()
        return self.proc.returncode


def start_process(
    started: list[GraphProcess], cmd: list[str], env: dict[str, str], log_dir: Path, name: str
) -> GraphProcess:
    """Start ``cmd`` and append it to ``started`` with SIGINT and SIGTERM held back in between, so a stop
    signal arriving while the process starts is raised only once the process is in ``started`` (whose
    ``finally`` stops it) and never leaves it running; the process itself starts with them unblocked."""
    signal.pthread_sigmask(signal.SIG_BLOCK, HELD_SIGNALS)
    try:
        process = GraphProcess(cmd, env, log_dir, name)
        started.append(process)
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, HELD_SIGNALS)
    return process


def _ros_env() -> dict[str, str]:
    env = os.environ.copy()
    if "FASTRTPS_DEFAULT_PROFILES_FILE" not in env:
        raise RuntimeError("the ROS back end needs the project environment: source env.sh first")
    env["ROS_DOMAIN_ID"] = env.get("FLY_G1_STUDY_DOMAIN", env.get("ROS_DOMAIN_ID", "42"))
    env["PYTHONUNBUFFERED"] = "1"
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    return env


def _params(**kw: Any) -> list[str]:
    out = ["--ros-args"]
    for k, v in kw.items():
        out += ["-p", f"{k}:={str(v).lower() if isinstance(v, bool) else v}"]
    return out


SRV_SIM_RESET = "/sim_node/reset"
SRV_POLICY_CONDITION = "/policy_node/set_condition"


def group_name(run: PlannedRun) -> str:
    """The graph group of ``run``: its controller and intervention (motor-state reset or intact)."""
    return f"{run.controller}-{run.intervention}"


def plan_graphs(runs: list[PlannedRun]) -> list[list[PlannedRun]]:
    """``runs`` grouped by :func:`group_name`, groups in order of their first run, runs in plan order."""
    groups: dict[str, list[PlannedRun]] = {}
    for run in runs:
        groups.setdefault(group_name(run), []).append(run)
    return list(groups.values())


def next_bag(bags: Path, group: str) -> Path:
    """``bags/<group>-<NN>`` with NN one more than the highest number in use (01 for the first)."""
    used = [int(p.name.rsplit("-", 1)[1]) for p in bags.glob(f"{group}-[0-9][0-9]*") if p.is_dir()]
    return bags / f"{group}-{max(used, default=0) + 1:02d}"


def remove_unreferenced_bags(out: Path, rows: list[dict[str, Any]]) -> None:
    """Remove the bags under ``out/bags`` that no row of ``rows`` refers to (left by a graph that did not
    finish; its runs have no row and are redone)."""
    bags = out / "bags"
    if not bags.is_dir():
        return
    used = {str(r.get("bag", "")) for r in rows}
    for bag in bags.iterdir():
        if bag.is_dir() and str(bag.relative_to(out)) not in used:
            shutil.rmtree(bag)


@dataclass(frozen=True)
class Finished:
    """A driven episode of a graph."""

    run: PlannedRun
    probes: list[dict[str, Any]]
    """Probe lines ``{"step", "kinds", "delta"}`` in step order."""
    probe_s: float
    """Wall seconds of the probe calls."""
    wall_s: float
    """Wall seconds from the reset (the graph's start-up for the first episode excluded) to the end."""


def _drive(runs: list[PlannedRun], bag: Path, cfg: StudyConfig, logs: Path, finished: list[Finished]) -> None:
    """Start the group's graph recording to ``bag``, drive ``runs`` through it (appending each to
    ``finished`` once its episode is over) and stop every process, also on failure."""
    from fly_g1_msgs.srv import Reset

    from fly_g1_study.ros_client import GraphClient, drive_episode

    env = _ros_env()
    limits = cfg.ros
    call_timeout = float(limits.service_timeout)
    first = runs[0]
    reset = first.intervention == "reset"
    calls = load_protocol().policy_calls
    checkpoint = str(cfg.controllers.get(first.controller, ""))
    ckpt = checkpoint_identity(first.controller, checkpoint)["path"] if first.controller == "t_graph" else ""
    custom = [f"controller={first.controller}", f"reset_h={str(reset).lower()}"] + (
        [f"checkpoint={ckpt}"] if ckpt else []
    )
    started: list[GraphProcess] = []
    client: GraphClient | None = None
    try:
        rec = start_process(
            started,
            ["ros2", "bag", "record", "-a", "-o", str(bag), "--custom-data", *custom],
            env,
            logs,
            "recorder",
        )
        sim_args = _params(
            mode="lockstep",
            terrain=first.terrain,
            speed=first.speed,
            yaw_offset=first.yaw_offset,
            max_steps=calls,
            start_paused=True,
            publish_tf=False,
            wait_for_policy=60.0,
            wait_for_subscriber=str(limits.recorder_node),
        )
        start_process(started, ["ros2", "run", "fly_g1_sim", "sim_node", *sim_args], env, logs, "sim_node")
        pol_args = _params(
            controller=first.controller,
            command_vx=first.speed,  # the first episode's command from call 0 on (later ones: set_condition)
            motor_state_reset=reset,
            substitution_depth=float(cfg.probes.depth_value),
            **({"checkpoint": ckpt} if ckpt else {}),
        )
        start_process(
            started, ["ros2", "run", "fly_g1_sim", "policy_node", *pol_args], env, logs, "policy_node"
        )
        if any(r.probe_every > 0 for r in runs):
            start_process(
                started, ["ros2", "run", "fly_g1_sim", "intervention_node"], env, logs, "intervention_node"
            )
        client = GraphClient(int(env["ROS_DOMAIN_ID"]))
        if not rec.wait_text(("recording to",), 30):
            raise RuntimeError(f"recorder did not start: {rec.text()[-2000:]}")
        topics = REQUIRED_TOPICS + ((TOPIC_CORE_STATE,) if first.controller == "t_graph" else ())
        if not rec.wait_text(tuple(f"subscribed to {t} " for t in topics), 60):
            raise RuntimeError(f"recorder did not subscribe to {topics}: {rec.text()[-2000:]}")
        time.sleep(float(limits.settle))  # margin for the policy's publishers to match the recorder
        for k, run in enumerate(runs):
            t0 = time.perf_counter()
            if k > 0:
                req = Reset.Request(terrain=run.terrain, speed=run.speed, yaw_offset=run.yaw_offset, seed=0)
                for srv in (SRV_POLICY_CONDITION, SRV_SIM_RESET):  # the policy first: see the module rules
                    res = client.call(Reset, srv, req, call_timeout)
                    if not res.success:
                        raise RuntimeError(f"{run.run_id}: {srv} refused: {res.message}")
            probes, probe_s = drive_episode(
                client, calls, call_timeout, run.probe_every, float(limits.episode_timeout)
            )
            finished.append(Finished(run, probes, probe_s, time.perf_counter() - t0))
        time.sleep(float(limits.settle))  # the recorder takes the last episode's final messages
    except (RuntimeError, TimeoutError) as exc:
        exc.add_note(f"logs of the graph's processes: {logs}")
        raise
    finally:
        if client is not None:
            client.close()
        for p in reversed(started):
            p.stop()


def _record(out: Path, bag: Path, finished: list[Finished], write: Callable[..., None]) -> list[PlannedRun]:
    """Read ``bag`` and ``write`` (run, row, arrays, probe lines) every finished episode, in order; the
    runs whose episode could not be read (RecordError), for a redo."""
    from fly_g1_study.bag_episode import read_bag_episodes

    if not finished:
        return []
    try:
        episodes = read_bag_episodes(bag)
    except RecordError as exc:
        print(f"{bag.name}: {exc}", file=sys.stderr)
        return [f.run for f in finished]
    failed = []
    for k, f in enumerate(finished):
        got = episodes[k] if k < len(episodes) else RecordError(f"bag {bag}: no episode {k}")
        if not isinstance(got, RecordError) and got[0]["run_id"] != f.run.run_id:
            got = RecordError(f"bag {bag}: episode {k} is {got[0]['run_id']}, expected {f.run.run_id}")
        if isinstance(got, RecordError):
            print(f"{f.run.run_id}: {got}", file=sys.stderr)
            failed.append(f.run)
            continue
        row, arrays = got
        row.update(
            extra_measures(arrays, row["forward_displacement"], robot_mass(), robot_params().policy_hz)
        )
        row.update(
            run_id=f.run.run_id,
            controller=f.run.controller,
            intervention=f.run.intervention,
            backend="ros",
            wall_s=f.wall_s,  # reset to the end of the episode (the graph's start-up is not in it)
            probe_s=f.probe_s,  # wall of the probe service calls (inside wall_s)
            probes=len(f.probes),
            bag=str(bag.relative_to(out)),
            bag_episode=k,
            terrain_seed=row.get("terrain_seed") or None,  # 0 in the reset event = the evaluation instance
        )
        write(f.run, row, arrays, [{"run_id": f.run.run_id, **p} for p in f.probes])
    return failed


def run_graph(
    runs: list[PlannedRun], out: Path, cfg: StudyConfig, write: Callable[..., None]
) -> list[PlannedRun]:
    """Run ``runs`` (one group of :func:`plan_graphs`) through one live graph and one bag, then ``write``
    (run, row, arrays, probe lines) each finished episode; returns the runs to redo (episode incomplete in
    the bag). A failure or interrupt of the graph still writes the episodes finished before it, then goes
    on."""
    bag = next_bag(out / "bags", group_name(runs[0]))
    bag.parent.mkdir(parents=True, exist_ok=True)
    logs = Path(tempfile.mkdtemp(prefix=f"fly_g1_{bag.name}_"))
    finished: list[Finished] = []
    try:
        _drive(runs, bag, cfg, logs, finished)
    except BaseException:
        try:
            _record(out, bag, finished, write)
        except Exception as exc:  # the graph's own error is the one to report
            print(f"{bag.name}: finished episodes not recorded: {exc}", file=sys.stderr)
        raise
    failed = _record(out, bag, finished, write)
    if not failed:
        shutil.rmtree(logs, ignore_errors=True)
    else:
        print(f"logs of the graph's processes: {logs}", file=sys.stderr)
    return failed


def run_ros(
    runs: list[PlannedRun], out: Path, cfg: StudyConfig, progress: bool = True
) -> list[dict[str, Any]]:
    """Run every planned run without a row in ``results.jsonl``, a live graph per group of
    :func:`plan_graphs`; per run its episode file, then its probe lines (``probes.jsonl``), then its row
    (``results.jsonl``). Returns the new rows."""
    from tqdm import tqdm

    old = resume_rows(out)  # a torn last line set aside
    done = {r["run_id"] for r in old}
    todo = [r for r in runs if r.run_id not in done]
    if todo:
        drop_partial_probes(out, {r.run_id for r in todo})
    remove_unreferenced_bags(out, old)
    rows: list[dict[str, Any]] = []
    retries = int(cfg.ros.retries)
    with tqdm(
        total=len(runs), initial=len(runs) - len(todo), desc="study (ros)", unit="run", disable=not progress
    ) as bar:
        attempt = 1

        def write(run: PlannedRun, row: dict[str, Any], arrays: dict, probe_lines: list[dict]) -> None:
            save_episode(out / "episodes" / f"{run.run_id}.npz", arrays)
            for line in probe_lines:
                append_jsonl(out / "probes.jsonl", line)
            row["attempts"] = attempt
            append_jsonl(out / "results.jsonl", row)
            rows.append(row)
            bar.update(1)

        for group in plan_graphs(todo):
            for attempt in range(1, retries + 2):
                group = run_graph(group, out, cfg, write)
                if not group:
                    break
                if attempt > retries:
                    raise RecordError(
                        f"{[r.run_id for r in group]}: episodes incomplete after {retries} retries"
                    )
                print(
                    f"{len(group)} runs incomplete in the bag; redoing them ({attempt} of {retries} retries)",
                    file=sys.stderr,
                )
    return rows
