"""The ROS-graph back end of the study: each planned run as a live lockstep graph, one bag per episode.

Per run: ``ros2 bag record -a`` (controller and reset flag in the bag's custom_data) -> ``sim_node``
(lockstep, paused, the run's condition, exits when the episode ends) -> ``policy_node`` (the run's controller;
the motor-state reset on from the first call for reset runs; substitution depth = the study's probe depth)
and, for probed runs (``probe_every`` > 0), ``intervention_node``. Once the recorder has subscribed to every
topic of the graph, the study's own client (:mod:`fly_g1_study.ros_client`, no ``ros2`` CLI per call) has
the paused sim send observation 0 once the recorder's subscriptions are matched (sim_node
``wait_for_subscriber``), waits for call 0 and advances the sim, never un-paused, with ``~/step_simulation``:
all calls in one block, or for a probed run in blocks of ``probe_every`` calls, calling
``/fly_g1/intervention/probe`` right after each call t = 0, probe_every, ... (the inputs of call t, as the
headless probe at step t). policy_node starts with the run's command (``command_vx``), so no call depends on
when the latched /cmd_vel arrives. When the sim exits, the policy, intervention node and recorder are stopped
with SIGINT (every started process is stopped, also on failure); the bag is converted into the study's row and
episode arrays (:mod:`fly_g1_study.bag_episode`), the probe lines are appended to ``probes.jsonl`` and
then the row to ``results.jsonl`` (the headless order; a resumed study first drops the probe lines of runs
without a row). Every process runs in this environment (source env.sh: loopback-only DDS profile) with
``ROS_DOMAIN_ID`` from ``FLY_G1_STUDY_DOMAIN`` (default: the current one). Time limits, the settle time before
step 0 and the retries of a run whose bag came out incomplete: study.yaml ``ros``.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from fly_g1_sim.bridge import TOPIC_CORE_STATE, TOPIC_EVENTS, TOPIC_JOINT_STATES, TOPIC_ODOM, TOPIC_TARGETS
from fly_g1_sim.episode import load_protocol
from fly_g1_sim.robot import robot_params
from fly_g1_study.metrics import extra_measures, robot_mass
from fly_g1_study.protocol import PlannedRun, checkpoint_identity
from fly_g1_study.records import RecordError, append_jsonl, drop_partial_probes, read_jsonl, save_episode
from fly_g1_study.schemas import StudyConfig

REQUIRED_TOPICS = (TOPIC_EVENTS, TOPIC_JOINT_STATES, TOPIC_ODOM, TOPIC_TARGETS)


class GraphProcess:
    """A started ROS process with its log file; :meth:`stop` is idempotent and always reaps it."""

    def __init__(self, cmd: list[str], env: dict[str, str], log_dir: Path, name: str) -> None:
        self.name = name
        self.log = log_dir / f"{name}.log"
        self._file = self.log.open("w")
        self.proc = subprocess.Popen(
            cmd, env=env, stdout=self._file, stderr=subprocess.STDOUT, start_new_session=True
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
    ``finally`` stops it) and never leaves it running."""
    held = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        process = GraphProcess(cmd, env, log_dir, name)
        started.append(process)
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, held)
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


def run_one(run: PlannedRun, out: Path, cfg: StudyConfig) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Run one planned run through the live graph; writes its bag and episode file.

    Args:
        run: the planned run (``probe_every`` > 0: probed through intervention_node).
        out: the study directory.
        cfg: the study config (controllers, probes.depth_value, ros.episode_timeout / service_timeout).

    Returns:
        The run's row and its probe lines (``{"run_id", "step", "kinds", "delta"}``, step order).
    """
    from fly_g1_study.bag_episode import read_bag_episode
    from fly_g1_study.ros_client import GraphClient, drive_episode

    env = _ros_env()
    limits = cfg.ros
    episode_timeout, call_timeout = float(limits.episode_timeout), float(limits.service_timeout)
    checkpoint = str(cfg.controllers.get(run.controller, ""))
    bag = out / "bags" / run.run_id
    if bag.exists():
        shutil.rmtree(bag)  # a run that did not finish is redone
    bag.parent.mkdir(parents=True, exist_ok=True)
    reset = run.intervention == "reset"
    probed = run.probe_every > 0
    calls = load_protocol().policy_calls
    ckpt = checkpoint_identity(run.controller, checkpoint)["path"] if run.controller == "t_graph" else ""
    logs = Path(tempfile.mkdtemp(prefix=f"fly_g1_{run.run_id}_"))
    custom = [f"controller={run.controller}", f"reset_h={str(reset).lower()}"] + (
        [f"checkpoint={ckpt}"] if ckpt else []
    )
    started: list[GraphProcess] = []
    client: GraphClient | None = None
    probes: list[dict[str, Any]] = []
    probe_s = 0.0
    start = time.perf_counter()
    try:
        rec = start_process(
            started,
            ["ros2", "bag", "record", "-a", "-o", str(bag), "--custom-data", *custom],
            env,
            logs,
            "recorder",
        )
        if not rec.wait_text(("recording to",), 30):
            raise RuntimeError(f"recorder did not start: {rec.text()[-2000:]}")
        sim_args = _params(
            mode="lockstep",
            terrain=run.terrain,
            speed=run.speed,
            yaw_offset=run.yaw_offset,
            max_steps=calls,
            exit_when_done=True,
            start_paused=True,
            wait_for_policy=60.0,
            wait_for_subscriber=str(limits.recorder_node),
        )
        sim = start_process(
            started, ["ros2", "run", "fly_g1_sim", "sim_node", *sim_args], env, logs, "sim_node"
        )
        pol_args = _params(
            controller=run.controller,
            command_vx=run.speed,  # the command from call 0 on, also before the latched /cmd_vel arrives
            motor_state_reset=reset,
            substitution_depth=float(cfg.probes.depth_value),
            **({"checkpoint": ckpt} if ckpt else {}),
        )
        start_process(
            started, ["ros2", "run", "fly_g1_sim", "policy_node", *pol_args], env, logs, "policy_node"
        )
        if probed:
            start_process(
                started, ["ros2", "run", "fly_g1_sim", "intervention_node"], env, logs, "intervention_node"
            )
        client = GraphClient(int(env["ROS_DOMAIN_ID"]))
        topics = REQUIRED_TOPICS + ((TOPIC_CORE_STATE,) if run.controller == "t_graph" else ())
        if not rec.wait_text(tuple(f"subscribed to {t} " for t in topics), 60):
            raise RuntimeError(f"recorder did not subscribe to {topics}: {rec.text()[-2000:]}")
        time.sleep(float(limits.settle))  # margin for the policy's publishers to match the recorder
        probes, probe_s = drive_episode(client, calls, call_timeout, run.probe_every)
        try:
            sim.proc.wait(episode_timeout)
        except subprocess.TimeoutExpired as exc:
            raise RuntimeError(f"{run.run_id}: episode did not end within {episode_timeout:g} s") from exc
    except (RuntimeError, TimeoutError) as exc:
        exc.add_note(f"logs of the graph's processes: {logs}")
        raise
    finally:
        if client is not None:
            client.close()
        for p in reversed(started):
            p.stop()
    wall = time.perf_counter() - start
    try:
        row, arrays = read_bag_episode(bag)
    except RecordError as exc:
        raise RecordError(f"{run.run_id}: {exc} (logs in {logs})") from exc
    shutil.rmtree(logs, ignore_errors=True)
    save_episode(out / "episodes" / f"{run.run_id}.npz", arrays)
    row.update(extra_measures(arrays, row["forward_displacement"], robot_mass(), robot_params().policy_hz))
    row.update(
        run_id=run.run_id,
        controller=run.controller,
        intervention=run.intervention,
        backend="ros",
        wall_s=wall,
        probe_s=probe_s,  # wall of the probe service calls (inside wall_s)
        probes=len(probes),
        bag=str(bag.relative_to(out)),
        terrain_seed=row.get("terrain_seed") or None,  # 0 in the reset event = the evaluation instance
    )
    return row, [{"run_id": run.run_id, **p} for p in probes]


def _run_with_retries(run: PlannedRun, out: Path, cfg: StudyConfig) -> tuple[dict[str, Any], list[dict]]:
    """:func:`run_one`, redone up to study.yaml ``ros.retries`` times when its bag is incomplete (a recorder
    subscription that matched its publisher only after the first messages, seen under heavy CPU load; the
    lockstep episode is deterministic, so a redo records the same episode). The row counts ``attempts``."""
    retries = int(cfg.ros.retries)
    for attempt in range(1, retries + 2):
        try:
            row, probe_lines = run_one(run, out, cfg)
        except RecordError as exc:
            if attempt > retries:
                raise
            print(f"{run.run_id}: {exc}; redoing the run ({attempt} of {retries} retries)", file=sys.stderr)
            continue
        row["attempts"] = attempt
        return row, probe_lines
    raise AssertionError("unreachable")


def run_ros(
    runs: list[PlannedRun], out: Path, cfg: StudyConfig, progress: bool = True
) -> list[dict[str, Any]]:
    """Run every planned run without a row in ``results.jsonl``, one after another; per run its probe
    lines go to ``probes.jsonl`` before its row goes to ``results.jsonl``."""
    from tqdm import tqdm

    done = {r["run_id"] for r in read_jsonl(out / "results.jsonl")}
    todo = [r for r in runs if r.run_id not in done]
    if todo:
        drop_partial_probes(out, {r.run_id for r in todo})
    rows = []
    with tqdm(
        total=len(runs), initial=len(runs) - len(todo), desc="study (ros)", unit="run", disable=not progress
    ) as bar:
        for run in todo:
            row, probe_lines = _run_with_retries(run, out, cfg)
            for line in probe_lines:
                append_jsonl(out / "probes.jsonl", line)
            append_jsonl(out / "results.jsonl", row)
            rows.append(row)
            bar.update(1)
    return rows
