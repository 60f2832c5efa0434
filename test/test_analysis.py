"""Analysis of a study directory: headline macros, per-episode extras, tables, bad input."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from fly_g1_study import analysis, records, summary
from test_support import study_fixture as sf
from test_support.rosenv import require_ros


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return sf.build_study(tmp_path_factory.mktemp("study") / "study")


@pytest.fixture(scope="module")
def data(study):
    return analysis.load([study])


def test_loads_every_row_and_probe(data):
    assert len(data.rows) == 7 + 6 + 6
    assert len(data.probes) == 6 * 12


def test_success_counts_follow_rows(data):
    h = summary.headline(data)
    assert h["GraphSuccess"] == 6  # 7 intact runs, FAIL_RUN short of progress
    assert h["GraphNominalSuccess"] == 5
    assert h["TeacherSuccess"] == 6
    assert h["ResetSuccess"] == 0
    assert summary.run_counts(data)["GraphSuccess"] == 7


def test_graph_steps_sum_intact_calls(data):
    assert summary.headline(data)["GraphSteps"] == 7 * sf.CALLS


def test_hv_median_excludes_initial_states_but_max_uses_all(data):
    h = summary.headline(data)
    later = [1.0 + s / 100.0 for s in range(50, sf.CALLS, 50)]
    assert h["HVDeltaMedian"] == pytest.approx(float(np.median(later)))
    assert h["HVDeltaMax"] == pytest.approx(max(later))
    assert h["PropDeltaMedian"] == pytest.approx(1.5)
    assert h["ProbeCount"] == 72


def test_reset_fall_times_are_termination_times(data):
    h = summary.headline(data)
    times = [round(t * sf.HZ) / sf.HZ for t in sf.RESET_FALL_S]
    assert h["ResetFallMin"] == pytest.approx(min(times))
    assert h["ResetFallMax"] == pytest.approx(max(times))
    assert h["ResetFallMedian"] == pytest.approx(float(np.median(times)))


def test_cost_of_transport_formula(data):
    row = data.find(run_id="t_graph-intact-flat-0.5-+0.00")
    work = 29 * 2.0 * 0.5 * sf.CALLS / sf.HZ  # |tau qd| summed over joints and calls, times dt
    expected = work / (analysis.robot_mass() * 9.81 * row["forward_displacement"])
    assert row["cost_of_transport"] == pytest.approx(expected)


def test_cost_of_transport_null_without_progress():
    f, qd = np.ones((3, 29)), np.ones((4, 29))
    assert analysis.cost_of_transport(f, qd, 0.0, 34.0, 50.0) is None


def test_action_smoothness_is_mean_squared_change_per_joint(data):
    row = data.find(run_id="reference-intact-rough-0.8-+0.00")
    assert row["action_smoothness"] == pytest.approx(0.01**2)


def test_yaw_drift_wraps_across_pi():
    a, b = math.pi - 0.1, -math.pi + 0.1
    quat = np.array([[math.cos(a / 2), 0, 0, math.sin(a / 2)], [math.cos(b / 2), 0, 0, math.sin(b / 2)]])
    assert analysis.yaw_drift(quat) == pytest.approx(0.2)


def test_z_summary_counts_nonzero_calls():
    z = np.zeros((4, 128))
    z[1, 5] = -0.25
    s = analysis.z_summary(z)
    assert s["z_max_abs"] == 0.25 and s["z_zero_fraction"] == 0.75 and s["z_calls"] == 4


def test_logged_z_over_intact_calls(data):
    z = summary.z_overall(data)
    assert z["z_calls"] == 7 * sf.CALLS and z["z_max_abs"] == 0.0 and z["z_zero_fraction"] == 1.0


def test_condition_table_medians(data):
    table = {(r["terrain"], r["speed"]): r for r in analysis.condition_table(data)}
    flat = table[("flat", 0.5)]
    assert (flat["t_graph_success"], flat["t_graph_n"]) == (2, 2)
    assert flat["median_dx"] == pytest.approx(sf.FORWARD_FRACTION * 0.5 * 12.0)
    assert (flat["reset_success"], flat["reset_n"]) == (0, 1)


def test_tables_written(data, tmp_path):
    paths = analysis.write_tables(data, tmp_path, summary.build_summary(data))
    with (tmp_path / "results.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(data.rows) and "cost_of_transport" in rows[0]
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["headline"]["GraphSuccess"] == 6
    assert {p.name for p in paths} == {"results.csv", "probes.csv", "conditions.csv", "summary.json"}


def test_row_values_of_the_runner_are_kept(tmp_path):
    root = sf.build_study(tmp_path / "s")
    rows = records.read_jsonl(root / "results.jsonl")
    rows[0]["cost_of_transport"] = 123.0
    (root / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    d = analysis.load([root])
    assert d.rows[0]["cost_of_transport"] == 123.0


def test_missing_path_is_a_clear_error(tmp_path):
    with pytest.raises(analysis.AnalysisError, match="does not exist"):
        analysis.load([tmp_path / "nope"])


def test_row_without_required_fields_is_rejected(tmp_path):
    (tmp_path / "results.jsonl").write_text(json.dumps({"run_id": "x"}) + "\n")
    with pytest.raises(analysis.AnalysisError, match="lacks fields"):
        analysis.load([tmp_path])


def test_missing_episode_file_is_named(tmp_path):
    root = sf.build_study(tmp_path / "s")
    (root / "episodes" / "t_graph-intact-flat-0.5-+0.00.npz").unlink()
    d = analysis.load([root])
    with pytest.raises(records.RecordError, match=r"t_graph-intact-flat-0\.5"):
        d.episode("t_graph-intact-flat-0.5-+0.00")


def _write_episode_bag(path, record, hz=50.0, controller="hold"):
    """A bag of one headless episode as the ROS graph records it (states, targets, events)."""
    require_ros()
    from fly_g1_msgs.msg import EpisodeEvent, JointTargets
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from fly_g1_sim import joints
    from fly_g1_sim.bag.writer import BagWriter

    def stamp(msg, t):
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), round((t - int(t)) * 1e9)

    types = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/fly_g1/odom": "nav_msgs/msg/Odometry",
        "/fly_g1/joint_targets": "fly_g1_msgs/msg/JointTargets",
        "/fly_g1/events": "fly_g1_msgs/msg/EpisodeEvent",
    }
    with BagWriter(path, custom_data={"controller": controller}) as bag:
        for topic, type_str in types.items():
            bag.add_topic(topic, type_str)
        ev = EpisodeEvent(kind=0, terrain=record.terrain, speed=record.speed, yaw_offset=record.yaw_offset)
        bag.write("/fly_g1/events", serialize_message(ev), 1)
        for k in range(record.steps + 1):
            t = k / hz
            js = JointState(
                name=list(joints.SDK_JOINT_NAMES),
                position=record.q[k].tolist(),
                velocity=record.qd[k].tolist(),
                effort=(record.actuator_force[k - 1] if k else np.zeros(29)).tolist(),
            )
            stamp(js, t)
            od = Odometry()
            stamp(od, t)
            p, q = od.pose.pose.position, od.pose.pose.orientation
            p.x, p.y, p.z = (float(v) for v in record.base_pos[k])
            q.w, q.x, q.y, q.z = (float(v) for v in record.base_quat[k])
            bag.write("/joint_states", serialize_message(js), 10 + 3 * k)
            bag.write("/fly_g1/odom", serialize_message(od), 11 + 3 * k)
            if k < record.steps:
                tg = JointTargets(step=k, position=record.targets[k].tolist())
                bag.write("/fly_g1/joint_targets", serialize_message(tg), 12 + 3 * k)
        end = EpisodeEvent(kind=3, terrain=record.terrain, step=record.steps, time=record.steps / hz)
        bag.write("/fly_g1/events", serialize_message(end), 10 + 3 * (record.steps + 2))


def test_bag_episode_matches_the_recorded_states(tmp_path):
    from fly_g1_sim.controllers_basic import HoldController
    from fly_g1_sim.runner import run_episode

    record = run_episode(HoldController(), "flat", 0.5, 0.05, max_calls=20)
    _write_episode_bag(tmp_path / "bag", record)
    d = analysis.load([tmp_path / "bag"])
    row, arr = d.rows[0], d.episode(d.rows[0]["run_id"])
    assert (row["controller"], row["terrain"], row["steps"], row["success"]) == ("hold", "flat", 20, False)
    assert np.array_equal(arr["q"], record.q) and np.array_equal(arr["base_pos"], record.base_pos)
    assert row["forward_displacement"] == pytest.approx(record.metrics.forward_displacement)
    assert row["yaw_drift"] == pytest.approx(analysis.yaw_drift(record.base_quat))


def test_replay_check_of_an_episode_longer_than_the_protocol_is_exact(tmp_path):
    """A bag of 650 calls (sim_node max_steps:=650) replays for 650 calls, not the protocol's 600."""
    from dataclasses import replace

    from fly_g1_policy.controllers import make_controller
    from fly_g1_sim.episode import load_protocol
    from fly_g1_sim.runner import run_episode
    from fly_g1_study.exact import check_replay

    longer = replace(load_protocol(), policy_calls=650)
    record = run_episode(make_controller("t_graph"), "flat", 0.5, 0.0, protocol=longer)
    assert record.steps == 650 and not record.metrics.terminated
    _write_episode_bag(tmp_path / "bag", record, controller="t_graph")
    result = check_replay(tmp_path / "bag")
    assert result.mismatches == [] and result.ok
    assert (result.steps_replayed, result.compared_states) == (650, 651)
