"""`ros2 launch <package> <file> [name:=value ...]` for the project's launch files.

ros2 launch / launch_ros are not on PyPI. The project's launch files therefore describe the graph as data
(``GRAPH``: a list of node entries and ``ARGUMENTS``: launch arguments with defaults) and build their
``generate_launch_description()`` from it, so the real ``ros2 launch`` runs them too. This verb starts
every node of ``GRAPH`` as a child process (output prefixed by node name), forwards Ctrl-C, and ends the
whole graph (:func:`exit_ends_graph`) when a node marked ``required`` exits or any node exits with an
error; the launch then exits with status 1 if a node failed.
"""

from __future__ import annotations

import importlib.util
import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

from fly_g1_sim import ament


def add_parser(sub) -> None:
    p = sub.add_parser("launch", help="start a graph described by a launch file")
    p.add_argument("package")
    p.add_argument("launch_file", help="file name in <share>/<package>/launch, or a path")
    p.add_argument("launch_arguments", nargs="*", help="name:=value")
    p.add_argument("-s", "--show-args", action="store_true", help="list the launch arguments and exit")
    p.set_defaults(func=main)


def _load(package: str, launch_file: str) -> Any:
    path = Path(launch_file)
    if not path.is_file():
        path = ament.package_share(package) / "launch" / launch_file
    if not path.is_file():
        raise LookupError(f"launch file '{launch_file}' not found in package '{package}'")
    spec = importlib.util.spec_from_file_location(f"_launch_{path.stem.replace('.', '_')}", path)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    if not hasattr(module, "GRAPH"):
        raise LookupError(f"{path} has no GRAPH description; it needs the real 'ros2 launch' (launch_ros)")
    return module


def _substitute(value: str, arguments: dict[str, str]) -> str:
    def repl(m: re.Match) -> str:
        key = m.group(1)
        if key not in arguments:
            raise LookupError(f"launch file uses unknown argument '{key}'")
        return arguments[key]

    return re.sub(r"\$\(var (\w+)\)", repl, value)


def resolve_graph(module: Any, overrides: dict[str, str]) -> list[dict[str, Any]]:
    """The node entries of ``module.GRAPH`` with launch arguments substituted into every string."""
    defaults = {name: str(spec["default"]) for name, spec in getattr(module, "ARGUMENTS", {}).items()}
    unknown = set(overrides) - set(defaults)
    if unknown:
        raise LookupError(
            f"unknown launch argument(s) {', '.join(sorted(unknown))}; "
            f"known: {', '.join(sorted(defaults)) or 'none'}"
        )
    arguments = {**defaults, **overrides}
    entries = []
    for entry in module.GRAPH:
        if "condition" in entry and _substitute(str(entry["condition"]), arguments).lower() not in (
            "true",
            "1",
            "yes",
        ):
            continue
        resolved = dict(entry)
        resolved["arguments"] = [_substitute(str(a), arguments) for a in entry.get("arguments", [])]
        resolved["parameters"] = [_substitute(str(p), arguments) for p in entry.get("parameters", [])]
        resolved["overrides"] = {
            k: _substitute(str(v), arguments) for k, v in entry.get("overrides", {}).items()
        }
        entries.append(resolved)
    return entries


def command_for(entry: dict[str, Any]) -> list[str]:
    """The command line starting one node entry (`--ros-args` with name, params files and overrides)."""
    exe = str(ament.executable_path(entry["package"], entry["executable"]))
    cmd = [exe, *entry["arguments"], "--ros-args"]
    if entry.get("name"):
        cmd += ["-r", f"__node:={entry['name']}"]
    for params in entry["parameters"]:
        cmd += ["--params-file", params]
    for key, value in entry["overrides"].items():
        if value != "":  # an empty launch argument means "keep the parameter file's value"
            cmd += ["-p", f"{key}:={value}"]
    return cmd


def failed(code: int) -> bool:
    """Whether a node's exit status ``code`` is an error (0 and a Ctrl-C stop are not)."""
    return code not in (0, -signal.SIGINT, 130)


def exit_ends_graph(entry: dict[str, Any], code: int) -> bool:
    """Whether the exit of node ``entry`` with status ``code`` ends the whole graph: a required node's
    exit, or any node's failure (a graph without its policy would run on without a warning)."""
    return bool(entry.get("required")) or failed(code)


def _pump(name: str, stream) -> None:
    for line in iter(stream.readline, b""):
        sys.stdout.write(f"[{name}] {line.decode(errors='replace')}")
        sys.stdout.flush()


def main(args) -> int:
    module = _load(args.package, args.launch_file)
    if args.show_args:
        for name, spec in getattr(module, "ARGUMENTS", {}).items():
            description = spec.get("description", "")
            print(f"    '{name}':\n        {description}\n        (default: '{spec['default']}')")
        return 0
    overrides = {}
    for item in args.launch_arguments:
        if ":=" not in item:
            raise LookupError(f"launch arguments are name:=value, got '{item}'")
        key, value = item.split(":=", 1)
        overrides[key] = value
    entries = resolve_graph(module, overrides)
    procs: list[tuple[dict[str, Any], subprocess.Popen]] = []
    for entry in entries:
        name = entry.get("name") or entry["executable"]
        proc = subprocess.Popen(
            command_for(entry),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env=os.environ.copy(),
        )
        threading.Thread(target=_pump, args=(name, proc.stdout), daemon=True).start()
        print(f"[INFO] [launch]: process started: {name} [pid {proc.pid}]", flush=True)
        procs.append((entry, proc))
    status = 0
    try:
        while procs:
            for entry, proc in list(procs):
                code = proc.poll()
                if code is None:
                    continue
                name = entry.get("name") or entry["executable"]
                level = "ERROR" if failed(code) else "INFO"
                print(f"[{level}] [launch]: process {name} exited with code {code}", flush=True)
                procs.remove((entry, proc))
                if failed(code):
                    status = status or 1
                if exit_ends_graph(entry, code):
                    why = "failed" if failed(code) else "is required and exited"
                    print(f"[{level}] [launch]: {name} {why}: shutting the graph down", flush=True)
                    raise _ShutdownError
            threading.Event().wait(0.1)
    except (KeyboardInterrupt, _ShutdownError):
        pass
    finally:
        _stop_all([p for _, p in procs])
    return status


class _ShutdownError(Exception):
    pass


def _stop_all(procs: list[subprocess.Popen], grace: float = 5.0) -> None:
    """SIGINT every process group, then SIGTERM, then SIGKILL after ``grace`` seconds each."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        alive = [p for p in procs if p.poll() is None]
        if not alive:
            return
        for p in alive:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass
        for p in alive:
            try:
                p.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                pass
