"""The floors of the code base: every import (function-local ones included) points down or sideways.

Floors, bottom to top (docs/layout.md):
    0 simulation      fly_g1_sim: robot, terrain, physics contract, observation, headless runner, bags
    1 controllers     fly_g1_policy: T_graph, R1, connectome, training
    2 application     fly_g1_study: study, analysis, figures, report, exact replay
    3 edge            ROS nodes, the ``ros2`` verbs, the study's ROS back end and the ``fly-g1`` command
A module may import its own floor or those below, never one above, and the module graph has no cycle.
ROS client libraries and message packages are imported only at the edge and in the bridge modules that
convert between simulator quantities and messages.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("fly_g1_sim", "fly_g1_policy", "fly_g1_study")
FLOORS: dict[str, int] = {
    "fly_g1_sim": 0,
    "fly_g1_policy": 1,
    "fly_g1_study": 2,
    "fly_g1_sim.nodes": 3,
    "fly_g1_sim.cli": 3,
    "fly_g1_policy.nodes": 3,
    "fly_g1_study.ros_backend": 3,
    "fly_g1_study.ros_client": 3,
    "fly_g1_study.cli": 3,
    "fly_g1_study.main": 3,
}
BRIDGES = ("fly_g1_sim.bridge", "fly_g1_sim.bag.qos")
"""Modules below the edge that may import ROS: message <-> quantity conversion and recording QoS."""


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> file, for every module of :data:`PACKAGES`."""
    out: dict[str, Path] = {}
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def imported_names(path: Path, module: str) -> set[str]:
    """Every absolute name imported anywhere in the file (``from a.b import c`` gives a.b and a.b.c)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                origin = ".".join([*base, node.module] if node.module else base)
            else:
                origin = node.module or ""
            names.add(origin)
            names.update(f"{origin}.{a.name}" for a in node.names)
    return names


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    return {m: {n for n in imported_names(p, m) if n in modules and n != m} for m, p in modules.items()}


def floor(module: str) -> int:
    """The floor of ``module``: that of its longest prefix in :data:`FLOORS`."""
    best = max((p for p in FLOORS if module == p or module.startswith(p + ".")), key=len)
    return FLOORS[best]


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """'a (floor) -> b (floor)' for every import of a higher floor."""
    return [
        f"{m} ({floor(m)}) -> {d} ({floor(d)})"
        for m in sorted(graph)
        for d in sorted(graph[m])
        if floor(d) > floor(m)
    ]


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def is_ros(name: str) -> bool:
    """A ROS client library or interface package (rclpy, unitree_hg, *_msgs, *_srvs, *_interfaces)."""
    top = name.split(".")[0]
    return top in ("rclpy", "unitree_hg") or top.endswith(("_msgs", "_srvs", "_interfaces"))


@pytest.fixture(scope="module")
def modules() -> dict[str, Path]:
    return module_files()


def test_every_package_is_scanned(modules):
    found = {m.split(".")[0] for m in modules}
    assert found == set(PACKAGES), found


def test_no_import_points_to_a_higher_floor(modules):
    assert upward_imports(import_graph(modules)) == []


def test_module_graph_has_no_cycle(modules):
    assert cycles(import_graph(modules)) == []


def test_ros_is_imported_only_at_the_edge_and_in_bridges(modules):
    bad = sorted(
        f"{m}: {n}"
        for m, p in modules.items()
        if floor(m) < 3 and m not in BRIDGES
        for n in imported_names(p, m)
        if is_ros(n)
    )
    assert bad == []


def test_the_checks_see_a_planted_upward_import_and_cycle(tmp_path):
    for pkg in PACKAGES:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "fly_g1_sim" / "terrain.py").write_text("def f():\n    from fly_g1_policy import core\n")
    (tmp_path / "fly_g1_policy" / "core.py").write_text("from . import model\n")
    (tmp_path / "fly_g1_policy" / "model.py").write_text("from fly_g1_policy.core import x\n")
    graph = import_graph(module_files(tmp_path))
    assert "fly_g1_sim.terrain (0) -> fly_g1_policy.core (1)" in upward_imports(graph)
    assert cycles(graph) == [["fly_g1_policy.core", "fly_g1_policy.model"]]
