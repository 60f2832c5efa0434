"""Headless throughput: physics-only cost of a 12 s episode vs the full runner loop, on one core.

Usage: ``python benchmarks/bench_headless.py [--repeats N]``. Prints the machine, the physics floor
(600 x ``mj_step(nstep=20)``, nothing else), the runner loop with :class:`HoldController` (always run for the
full 600 calls: termination is disabled for this measurement), the runner's overhead over physics (target
<= 30 %), and one reference-walker episode.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time

import mujoco
import numpy as np

from fly_g1_sim.controllers_basic import HoldController
from fly_g1_sim.episode import load_protocol
from fly_g1_sim.runner import Simulator, run_episode
from fly_g1_sim.terrain import make_terrain


def _pin_one_core() -> str:
    if hasattr(os, "sched_setaffinity"):
        core = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
        return f"pinned to core {core}"
    return "not pinned"


def physics_only(sim: Simulator, calls: int) -> float:
    """Wall time (s) of ``calls`` policy periods of bare physics under constant default targets."""
    sim.reset(speed=0.5)
    sim.data.ctrl[:] = sim.params.default_pose
    m, d, n = sim.model, sim.data, sim.params.substeps
    t0 = time.perf_counter()
    for _ in range(calls):
        mujoco.mj_step(m, d, nstep=n)
    return time.perf_counter() - t0


def runner_loop(sim: Simulator, calls: int) -> float:
    """Wall time (s) of a full-length runner episode with the hold controller (no termination)."""
    protocol = dataclasses.replace(load_protocol(), min_height=-np.inf, max_tilt=np.inf)
    t0 = time.perf_counter()
    rec = run_episode(HoldController(), sim.terrain, 0.5, simulator=sim, protocol=protocol)
    elapsed = time.perf_counter() - t0
    assert rec.steps == calls
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    pin = _pin_one_core()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs ({pin})")
    print(f"python {platform.python_version()}, mujoco {mujoco.__version__}")
    calls = load_protocol().policy_calls
    sim = Simulator(make_terrain("flat"))
    phys = min(physics_only(sim, calls) for _ in range(args.repeats))
    loop = min(runner_loop(sim, calls) for _ in range(args.repeats))
    steps = calls * sim.params.substeps
    print(f"physics only   : {phys:.3f} s per 12 s episode ({1e6 * phys / steps:.1f} us per 1 ms step)")
    print(f"runner (hold)  : {loop:.3f} s per 12 s episode")
    print(f"overhead       : {100 * (loop - phys) / phys:.1f} % (target <= 30 %), "
          f"{1e6 * (loop - phys) / calls:.0f} us per policy call")  # fmt: skip
    try:
        from fly_g1_policy.reference import ReferenceWalker
    except ImportError as exc:  # pragma: no cover - optional dependency
        print(f"reference walker: unavailable ({exc})")
        return
    walker = ReferenceWalker()
    times, rec = [], None
    for _ in range(max(1, args.repeats // 2)):
        t0 = time.perf_counter()
        rec = run_episode(walker, sim.terrain, 0.5, simulator=sim)
        times.append(time.perf_counter() - t0)
    assert rec is not None
    print(f"reference walker: {min(times):.3f} s per 12 s episode at 0.5 m/s on flat "
          f"(dx = {rec.metrics.forward_displacement:.2f} m, success = {rec.metrics.success})")  # fmt: skip


if __name__ == "__main__":
    main()
