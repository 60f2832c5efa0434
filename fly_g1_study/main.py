"""`fly-g1`: the project's command line (no ROS needed).

fly-g1 episode [--controller t_graph|reference|hold] [--terrain T] [--speed V] [--yaw Y] [--reset-h]
fly-g1 components [--checkpoint FILE]
fly-g1 terrains
fly-g1 sweep CONFIG [--executor local|ray] [--address HOST:PORT] ...                    (see --help)
fly-g1 controls [--arms A,B] [--seeds 0,1] [--report-only] ...                        (see --help)
fly-g1 diagnose [--terrain upstairs] [--controller reference t_graph] [--speeds ...]  (see --help)
fly-g1 train [--config train] [--out runs/t_graph] [--export models/t_graph.onnx] ...   (see --help)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict


def _episode(args) -> int:
    from fly_g1_policy.controllers import make_controller
    from fly_g1_sim.runner import run_episode

    controller = make_controller(args.controller, args.checkpoint, reset_state_every_call=args.reset_h)
    viewer, simulator = _open_episode_viewer(args.terrain) if args.viewer else (None, None)
    if viewer is not None:
        from fly_g1_sim.viewer import ViewedController

        controller = ViewedController(controller, simulator, viewer)
    start = time.perf_counter()
    try:
        record = run_episode(controller, args.terrain, args.speed, args.yaw, simulator=simulator)
    finally:
        if viewer is not None:
            viewer.close()
    wall = time.perf_counter() - start
    m = record.metrics
    result = {
        "controller": record.controller,
        "terrain": record.terrain,
        "speed": record.speed,
        "yaw_offset": record.yaw_offset,
        **asdict(m),
        "wall_s": round(wall, 3),
    }
    if args.json:
        print(json.dumps(result))
    else:
        outcome = (
            "success"
            if m.success
            else (
                f"terminated ({m.termination_type} at {m.termination_time:.2f} s)"
                if m.terminated
                else "insufficient progress"
            )
        )
        print(
            f"{record.controller} on {record.terrain} at {record.speed} m/s, "
            f"yaw {record.yaw_offset:+.2f} rad: "
            f"{outcome}; dx {m.forward_displacement:.2f} m (required {m.required_displacement:.2f}), "
            f"dy {m.lateral_displacement:+.2f} m, E_v {m.velocity_rmse:.3f} m/s, {m.steps} calls, "
            f"{wall:.2f} s wall"
        )
    return 0


def _components(args) -> int:
    from fly_g1_policy.checkpoint import component_counts, format_component_counts, load_checkpoint
    from fly_g1_policy.controllers import default_checkpoint, resolve_checkpoint

    path = resolve_checkpoint(args.checkpoint) if args.checkpoint else default_checkpoint()
    print(f"checkpoint: {path}")
    print(format_component_counts(component_counts(load_checkpoint(path))))
    return 0


def _terrains(args) -> int:
    from fly_g1_sim.terrain import make_terrain, terrain_names

    for name in terrain_names():
        t = make_terrain(name)
        print(f"{name:<16} kind={t.kind:<16} seed={t.seed} domain={t.domain}")
    return 0


def _study(args) -> int:
    from fly_g1_study.cli import run

    return run(args)


def _sweep(args) -> int:
    from fly_g1_study.sweep_cli import run

    return run(args)


def _controls(args) -> int:
    from fly_g1_study.controls_cli import run

    return run(args)


def _diagnose(args) -> int:
    from fly_g1_study.diagnose_cli import run

    return run(args)


def _train(args) -> int:
    from fly_g1_policy.train.__main__ import main as train_main

    return train_main(args.rest)


def _replay_check(args) -> int:
    from fly_g1_sim.bag import BagError
    from fly_g1_sim.bag.episode_events import ENDINGS
    from fly_g1_study.exact import check_replay

    try:
        result = check_replay(args.bag)
    except BagError as exc:
        raise ValueError(str(exc)) from None
    ep = result.episode
    ending = f"{ENDINGS[ep.ending]} at step {ep.steps}" if ep.complete else f"INCOMPLETE at step {ep.steps}"
    print(
        f"{args.bag}: {ep.controller} on {ep.terrain} at {ep.speed} m/s, yaw {ep.yaw_offset:+.2f} rad: "
        f"{ending}; replayed {result.steps_replayed} steps, "
        f"compared {result.compared_states} states: {'EXACT' if result.ok else 'MISMATCH'}"
    )
    if not ep.complete:
        print(f"  incomplete episode: {ep.incomplete}; compared up to step {ep.steps}, ending not checked")
    for line in result.mismatches:
        print(f"  {line}")
    return 0 if result.ok else 3


def _open_episode_viewer(terrain_name: str):
    """(viewer, simulator) for ``fly-g1 episode --viewer``; (None, None) without a display (on stderr)."""
    from fly_g1_sim.runner import Simulator
    from fly_g1_sim.terrain import make_terrain
    from fly_g1_sim.viewer import open_viewer

    terrain = make_terrain(terrain_name)
    viewer, message = open_viewer(terrain)
    print(message, file=sys.stderr)
    return (viewer, Simulator(terrain)) if viewer is not None else (None, None)


def build_parser() -> argparse.ArgumentParser:
    from fly_g1_policy.controllers import CONTROLLERS
    from fly_g1_sim.terrain import terrain_names

    parser = argparse.ArgumentParser(prog="fly-g1", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", metavar="command")
    ep = sub.add_parser("episode", help="run one study condition headless and print its outcome")
    ep.add_argument("--controller", choices=CONTROLLERS, default="t_graph")
    ep.add_argument(
        "--checkpoint", default="", help="ONNX checkpoint for t_graph (default: config/models.yaml)"
    )
    ep.add_argument("--terrain", choices=terrain_names(), default="flat")
    ep.add_argument("--speed", type=float, default=0.5, help="forward command [m/s]")
    ep.add_argument("--yaw", type=float, default=0.0, help="initial yaw offset [rad]")
    ep.add_argument("--reset-h", action="store_true", help="motor-state reset: h = 0 before every call")
    ep.add_argument("--json", action="store_true", help="print the outcome as one JSON line")
    ep.add_argument("--viewer", action="store_true", help="watch it in MuJoCo's viewer, at realtime")
    ep.set_defaults(func=_episode)
    cp = sub.add_parser("components", help="component counts read from a checkpoint")
    cp.add_argument("--checkpoint", default="")
    cp.set_defaults(func=_components)
    tp = sub.add_parser("terrains", help="list the terrain instances")
    tp.set_defaults(func=_terrains)
    rc = sub.add_parser("replay-check", help="re-simulate a recorded episode bag and compare it exactly")
    rc.add_argument("bag", help="bag directory of one episode (ros2 bag record --custom-data controller=...)")
    rc.set_defaults(func=_replay_check)
    st = sub.add_parser("study", help="run the study's planned runs (headless or ROS graph)")
    from fly_g1_study.cli import add_arguments as study_arguments

    study_arguments(st)
    st.set_defaults(func=_study)
    from fly_g1_study.sweep_cli import __doc__ as sweep_doc
    from fly_g1_study.sweep_cli import add_arguments as sweep_arguments

    sw = sub.add_parser(
        "sweep",
        help="perturbation sweep: success and E_v against push, payload, friction, strength, noise, latency",
        description=sweep_doc.split("\n\n")[1],
    )
    sweep_arguments(sw)
    sw.set_defaults(func=_sweep)
    from fly_g1_study.controls_cli import __doc__ as controls_doc
    from fly_g1_study.controls_cli import add_arguments as controls_arguments

    ct = sub.add_parser(
        "controls",
        help="resource-matched controls: train, pick and evaluate every arm x seed, then the table",
        description=controls_doc.split("\n\n")[1],
    )
    controls_arguments(ct)
    ct.set_defaults(func=_controls)
    from fly_g1_study.diagnose_cli import add_arguments as diagnose_arguments

    dg = sub.add_parser("diagnose", help="stair diagnostics: swing clearance over risers, stumbles, heading")
    diagnose_arguments(dg)
    dg.set_defaults(func=_diagnose)
    tr = sub.add_parser(
        "train",
        help="distil T_graph from the reference walker (python -m fly_g1_policy.train)",
        add_help=False,
    )
    tr.add_argument(
        "rest", nargs=argparse.REMAINDER, help="arguments of the trainer (see fly-g1 train --help)"
    )
    tr.set_defaults(func=_train)
    from fly_g1_study.analysis_cli import add_commands as analysis_commands

    analysis_commands(sub)  # analyze, report, render
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["train"]:  # the trainer has its own parser (and --help)
        return _train(argparse.Namespace(rest=argv[1:]))
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except (OSError, ValueError, RuntimeError, KeyError) as exc:
        sys.stderr.write(f"fly-g1: error: {exc}\n")
        return 1


if __name__ == "__main__":
    sys.exit(main())
