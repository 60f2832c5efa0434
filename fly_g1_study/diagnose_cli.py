"""``fly-g1 diagnose``: stair diagnostics of headless episodes, one row per episode.

Runs each controller on one terrain at the given speeds and yaw offsets (the study's protocol, 1 ms x 20)
and prints, per episode, the swing-foot clearance over risers (p10, median), the calls with a stumble, the
pelvis x of the first stumble and the largest heading excursion (:mod:`fly_g1_study.diagnose`), as a
Markdown table; ``--json`` also writes the rows.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    from fly_g1_policy.controllers import CONTROLLERS
    from fly_g1_sim.terrain import terrain_names

    p.add_argument("--terrain", choices=terrain_names(), default="upstairs")
    p.add_argument(
        "--controller", choices=CONTROLLERS, nargs="+", default=["reference", "t_graph"],
        help="controllers to run (default: reference t_graph)",
    )  # fmt: skip
    p.add_argument(
        "--checkpoint", default="",
        help="ONNX checkpoint for a single --controller (default: config/models.yaml's)",
    )  # fmt: skip
    p.add_argument("--speeds", type=float, nargs="+", default=[0.3, 0.5, 0.8], help="m/s")
    p.add_argument("--yaws", type=float, nargs="+", default=[0.0], help="initial yaw offsets (rad)")
    p.add_argument("--json", type=Path, default=None, help="also write the rows to this JSON file")


def run(args: argparse.Namespace) -> int:
    from fly_g1_policy.controllers import make_controller
    from fly_g1_sim.runner import Simulator, run_episode
    from fly_g1_sim.terrain import make_terrain
    from fly_g1_study.diagnose import HEADER, diagnose, table_row

    if args.checkpoint and len(args.controller) != 1:
        raise ValueError("--checkpoint needs exactly one --controller")
    terrain = make_terrain(args.terrain)
    sim = Simulator(terrain)
    n = len(args.controller) * len(args.speeds) * len(args.yaws)
    print(f"{n} episodes on {args.terrain}")
    print(HEADER)
    print("|" + "---|" * HEADER.count(" | ") + "---|")
    rows = []
    for kind in args.controller:
        controller = make_controller(kind, args.checkpoint)
        for v in args.speeds:
            for yaw in args.yaws:
                record = run_episode(controller, terrain, v, yaw, simulator=sim)
                d = diagnose(record, terrain, sim)
                rows.append(d.as_dict())
                print(table_row(d), flush=True)
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0
