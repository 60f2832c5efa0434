"""A small synthetic study directory in the records format (no simulation), with known values for tests.

Runs: t_graph intact and reference on ``TERRAINS`` x ``SPEEDS`` at yaw 0 (plus t_graph at yaw +0.05 on flat),
t_graph reset at yaw 0 terminating at ``RESET_FALL_S``. Pelvis moves at ``FORWARD_FRACTION`` of the command
along x in the default pose; probes every 50th step of the intact yaw-0 t_graph runs with known deltas.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from fly_g1_sim import joints
from fly_g1_sim.robot import robot_params
from fly_g1_study import records

TERRAINS = ("flat", "rough", "upstairs")
SPEEDS = (0.5, 0.8)
CALLS = 600
HZ = 50.0
FORWARD_FRACTION = 0.9
RESET_FALL_S = (1.14, 1.28, 1.30, 1.20, 1.26, 1.22)
KINDS = ("depth_neg", "depth_pos", "depth_alt", "zero_upstream", "zero_motor_state", "zero_input")
FAIL_RUN = "t_graph-intact-upstairs-0.8-+0.00"
"""The one intact t_graph run that falls short of the required progress."""


def episode_arrays(speed: float, calls: int, yaw: float = 0.0, core: bool = True, seed: int = 0) -> dict:
    """Arrays of a straight walk at FORWARD_FRACTION * speed for ``calls`` policy calls."""
    rng = np.random.default_rng(seed)
    s = calls
    t = np.arange(s + 1) / HZ
    pos = np.zeros((s + 1, 3))
    pos[:, 0] = FORWARD_FRACTION * speed * t
    pos[:, 2] = 0.78
    quat = np.tile([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)], (s + 1, 1))
    lin = np.zeros((s + 1, 3))
    lin[:, 0] = FORWARD_FRACTION * speed
    q = np.tile(robot_params().default_pose, (s + 1, 1))
    qd = np.full((s + 1, joints.NUM_JOINTS), 0.5)
    arr = {
        "time": t,
        "base_pos": pos,
        "base_quat": quat,
        "base_lin_vel": lin,
        "base_ang_vel": np.zeros((s + 1, 3)),
        "q": q,
        "qd": qd,
        "height_above_ground": pos[:, 2].copy(),
        "observation": rng.normal(size=(s, 82)),
        "raw_action": rng.normal(size=(s, 15)),
        "targets": np.tile(robot_params().default_pose, (s, 1)) + 0.01 * (np.arange(s) % 2)[:, None],
        "actuator_force": np.full((s, joints.NUM_JOINTS), 2.0),
    }
    if core:
        arr["z"] = np.zeros((s, 128))
        arr["class_means"] = np.stack([np.sin(t[1:] * k) for k in (1, 2, 3)], axis=1)
        arr["group_means"] = rng.normal(size=(s, 37))
    return arr


def _row(controller: str, intervention: str, terrain: str, speed: float, yaw: float, arr: dict) -> dict:
    steps = arr["targets"].shape[0]
    dx = float(arr["base_pos"][-1, 0] - arr["base_pos"][0, 0])
    terminated = steps < CALLS
    rid = records.run_id(controller, intervention, terrain, speed, yaw)
    success = not terminated and dx >= 0.7 * speed * 12.0 and rid != FAIL_RUN
    return {
        "run_id": rid,
        "controller": controller,
        "intervention": intervention,
        "terrain": terrain,
        "terrain_seed": 7 if terrain == "rough" else None,
        "speed": speed,
        "yaw_offset": yaw,
        "success": success,
        "terminated": terminated,
        "termination_type": "height" if terminated else "",
        "termination_time": float(arr["time"][-1]) if terminated else None,
        "steps": steps,
        "forward_displacement": dx,
        "lateral_displacement": 0.0,
        "velocity_rmse": 0.1 * speed,
        "required_displacement": 0.7 * speed * 12.0,
        "backend": "headless",
        "wall_s": 0.5,
    }


def build_study(root: Path) -> Path:
    """Write the synthetic study under ``root`` and return it."""
    root.mkdir(parents=True, exist_ok=True)
    runs = []
    plan = [("t_graph", "intact", t, v, 0.0) for t in TERRAINS for v in SPEEDS]
    plan += [("t_graph", "intact", "flat", 0.5, 0.05)]
    plan += [("reference", "intact", t, v, 0.0) for t in TERRAINS for v in SPEEDS]
    plan += [("t_graph", "reset", t, v, 0.0) for t in TERRAINS for v in SPEEDS]
    n_reset = 0
    for k, (c, i, t, v, y) in enumerate(plan):
        calls = CALLS
        if i == "reset":
            calls = round(RESET_FALL_S[n_reset] * HZ)
            n_reset += 1
        arr = episode_arrays(v, calls, y, core=c == "t_graph", seed=k)
        row = _row(c, i, t, v, y, arr)
        records.save_episode(root / "episodes" / f"{row['run_id']}.npz", arr)
        records.append_jsonl(root / "results.jsonl", row)
        runs.append(
            {
                "run_id": row["run_id"],
                "controller": c,
                "intervention": i,
                "terrain": t,
                "speed": v,
                "yaw_offset": y,
                "probe_every": 50 if (c, i, y) == ("t_graph", "intact", 0.0) else 0,
            }
        )
        if (c, i, y) == ("t_graph", "intact", 0.0):
            for step in range(0, CALLS, 50):
                delta = [0.0, 0.0, 0.0, 0.0, 1.0 + step / 100.0 if step else 0.5, 1.5]
                records.append_jsonl(
                    root / "probes.jsonl",
                    {"run_id": row["run_id"], "step": step, "kinds": list(KINDS), "delta": delta},
                )
    protocol = {"runs": runs, "checkpoints": {}, "commit": "synthetic", "config": {}, "created": "now"}
    (root / "protocol.json").write_text(json.dumps(protocol))
    return root
