"""``ros2 bag record | play | info | reindex`` with rosbag2's options (the subset fly_g1 implements).

    ros2 bag record (-a | TOPIC ... | -e REGEX) [-o DIR] [-x REGEX] [--include-hidden-topics]
                    [-b BYTES] [-d SECONDS] [--storage-preset-profile none|zstd_fast|zstd_small|fastwrite]
                    [--custom-data KEY=VALUE ...] [-s mcap]
    ros2 bag play BAG [-r RATE] [--topics TOPIC ...] [-l] [--delay S]   (-r 0: as fast as possible)
    ros2 bag info BAG
    ros2 bag reindex BAG      (finish a bag whose recorder was killed; BAG: directory or .mcap file)

``record`` and ``play`` run recorder_node / replay_node in this process. Options of rosbag2 that are not
implemented are refused with a message naming them.
"""

from __future__ import annotations

import argparse
import sys

from fly_g1_sim.bag import BagError

PRESETS = {"none": "none", "fastwrite": "none", "zstd_fast": "zstd", "zstd_small": "zstd"}
_FILE_COMPRESSION = "file/message compression is not implemented; use --storage-preset-profile zstd_fast"
UNSUPPORTED = {
    "--compression-mode": _FILE_COMPRESSION,
    "--compression-format": _FILE_COMPRESSION,
    "--qos-profile-overrides-path": "QoS overrides are not implemented (the recorder matches the publishers)",
    "--use-sim-time": "sim-time log times are not implemented (log time = receive time, rosbag2's default)",
    "--snapshot-mode": "snapshot mode is not implemented",
    "--start-paused": "starting paused is not implemented",
    "--services": "service recording is not implemented",
    "--all-services": "service recording is not implemented",
    "--max-cache-size": "the cache is the recorder's queue_size parameter (config/recorder.yaml)",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        raise BagError(f"{self.prog}: {message}")


def _refuse_unsupported(argv: list[str]) -> None:
    for arg in argv:
        key = arg.split("=", 1)[0]
        if key in UNSUPPORTED:
            raise BagError(f"'{key}' is not supported by fly_g1's ros2 bag: {UNSUPPORTED[key]}")


def _quoted(value: str) -> str:
    """A YAML single-quoted string for ``-p name:=value`` (empty strings and regexes survive)."""
    return "'" + value.replace("'", "''") + "'"


def _param_list(values: list[str]) -> str:
    return "[" + ",".join(_quoted(v) for v in values) + "]" if values else "['']"


def record(argv: list[str]) -> int:
    from fly_g1_sim.nodes import recorder_node

    _refuse_unsupported(argv)
    p = _Parser(prog="ros2 bag record", description="record topics to a rosbag2 (MCAP) bag")
    p.add_argument("topics", nargs="*", help="topics to record")
    p.add_argument("-a", "--all", action="store_true", help="record all topics (new ones too)")
    p.add_argument("-e", "--regex", default="", help="record topics matching this regex")
    p.add_argument("-x", "--exclude-regex", "--exclude", dest="exclude", default="")
    p.add_argument("--include-hidden-topics", action="store_true")
    p.add_argument("-o", "--output", default="", help="bag directory (must not exist)")
    p.add_argument("-s", "--storage", default="mcap", help="storage plugin (only mcap)")
    p.add_argument("-b", "--max-bag-size", type=int, default=0, help="split size [bytes] (0 = never)")
    p.add_argument("-d", "--max-bag-duration", type=float, default=0.0, help="split after [s] (0 = never)")
    p.add_argument("--storage-preset-profile", choices=sorted(PRESETS), default="none")
    p.add_argument("--custom-data", nargs="+", default=[], metavar="KEY=VALUE")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[])
    args = p.parse_args(argv)
    if args.storage != "mcap":
        raise BagError(f"storage '{args.storage}' is not supported (only mcap)")
    if not (args.all or args.topics or args.regex):
        raise BagError("ros2 bag record: give -a, topics, or -e REGEX")
    if args.all and args.topics:
        raise BagError("ros2 bag record: -a and explicit topics exclude each other")
    params = {
        "all_topics": str(args.all).lower(),
        "topics": _param_list(args.topics),
        "regex": _quoted(args.regex),
        "exclude": _quoted(args.exclude),
        "include_hidden": str(args.include_hidden_topics).lower(),
        "max_bag_size": str(args.max_bag_size),
        "max_bag_duration": str(float(args.max_bag_duration)),
        "compression": PRESETS[args.storage_preset_profile],
        "custom_data": _param_list(args.custom_data),
    }
    if args.output:
        params["output"] = _quoted(args.output)
    ros = ["--ros-args", *[x for k, v in params.items() for x in ("-p", f"{k}:={v}")], *args.ros_args]
    return recorder_node.main([recorder_node.NAME, *ros])


def play(argv: list[str]) -> int:
    from fly_g1_sim.nodes import replay_node

    p = _Parser(prog="ros2 bag play", description="play a bag back onto its topics")
    p.add_argument("bag")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="rate factor (0 = as fast as possible)")
    p.add_argument("--topics", nargs="+", default=[])
    p.add_argument("-l", "--loop", action="store_true")
    p.add_argument("--delay", type=float, default=None, help="[s] wait before the first message")
    p.add_argument("--clock", type=float, default=None, metavar="HZ", help="synthesized /clock rate")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[])
    args = p.parse_args(argv)
    from fly_g1_sim.bag.playback import check_rate
    from fly_g1_sim.bag.reader import open_bag

    check_rate(args.rate)
    open_bag(args.bag)  # a clear error before any DDS starts
    params = {
        "bag": _quoted(args.bag),
        "rate": str(float(args.rate)),
        "topics": _param_list(args.topics),
        "loop": str(args.loop).lower(),
    }
    if args.delay is not None:
        params["start_delay"] = str(float(args.delay))
    if args.clock is not None:
        params["clock_hz"] = str(float(args.clock))
    ros = ["--ros-args", *[x for k, v in params.items() for x in ("-p", f"{k}:={v}")], *args.ros_args]
    return replay_node.main([replay_node.NAME, *ros])


def info(argv: list[str]) -> int:
    from fly_g1_sim.bag.info import info_text

    p = _Parser(prog="ros2 bag info", description="print a bag's contents")
    p.add_argument("bag")
    args = p.parse_args(argv)
    text, problems = info_text(args.bag)
    print(text)
    for problem in problems:
        sys.stderr.write(f"ros2 bag info: warning: bag '{args.bag}': {problem}\n")
    if problems:
        sys.stderr.write(f"ros2 bag info: run 'ros2 bag reindex {args.bag}' to finish the bag\n")
    return 0


def reindex(argv: list[str]) -> int:
    from fly_g1_sim.bag.recover import reindex as do_reindex

    p = _Parser(prog="ros2 bag reindex", description="finish a bag whose recorder was killed")
    p.add_argument("bag", help="bag directory, or one .mcap file (of a bag directory, or a lone file)")
    p.add_argument("-s", "--storage", default="mcap")
    args = p.parse_args(argv)
    for line in do_reindex(args.bag):
        print(line)
    return 0


VERBS = {"record": record, "play": play, "info": info, "reindex": reindex}


def main(argv: list[str]) -> int:
    """``[verb, *args]`` -> exit status; errors are one line on stderr (exit 1)."""
    if not argv or argv[0] not in VERBS:
        sys.stderr.write(f"ros2 bag: error: verb must be one of {', '.join(VERBS)}\n")
        return 2
    try:
        return int(VERBS[argv[0]](argv[1:]) or 0)
    except BagError as exc:
        sys.stderr.write(f"ros2 bag {argv[0]}: error: {exc}\n")
        return 1
    except OSError as exc:  # a file system error no verb turned into a BagError: one line, not a traceback
        where = f" ({exc.filename})" if exc.filename else ""
        sys.stderr.write(f"ros2 bag {argv[0]}: error: {exc.strerror or exc}{where}\n")
        return 1
