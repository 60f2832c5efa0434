"""R1 rollout cost: one env call against its physics floor, model compiles, and training throughput.

Usage: ``python benchmarks/bench_rl.py [--baseline DIR] [--calls N] [--iterations K] [--skip-train]``.

``--baseline DIR`` is another checkout of this project (e.g. ``git worktree add /tmp/base <commit>``): every
figure is then measured for it too, in the same run, by this same script run with that checkout first on
``PYTHONPATH`` (its own env, rewards and configs), and the ratio is printed. Figures:

* env call: wall time of ``TerrainEnv.observe`` + ``step`` per call (height scan, foot quantities and
  reward included; no network) on one core, per terrain at its curriculum level 4, driven by R1's own
  actions (``models/r1.onnx``, computed before the timing), against the physics floor: the same calls'
  ``mj_step`` alone from the same start state.
* compile: seconds to compile the robot on one terrain.
* training: samples per second of ``python -m fly_g1_policy.rl`` (config ``rl``, ``--init-from
  models/r1.onnx``, its 2 worker processes and learner) over ``--iterations`` PPO iterations after the
  first, on the trainer's clock (rollout + learning).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TERRAINS = ("flat", "rough", "upstairs", "downstairs", "discrete_steps")


def env_part(calls: int) -> dict[str, dict[str, float]]:
    """Per terrain: {"call_ms", "physics_ms"} of ``calls`` env calls on one core."""
    import mujoco
    import numpy as np

    from fly_g1_policy.r1 import R1Walker
    from fly_g1_policy.rl.env import TerrainEnv, env_physics
    from fly_g1_sim.config import load_config

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cfg = load_config("rl")
    physics, models = env_physics(cfg)
    r1 = R1Walker(ROOT / "models" / "r1.onnx")
    out = {}
    for name in TERRAINS:
        env = TerrainEnv(cfg, np.random.default_rng(0), models, physics[-1])  # the training timestep
        env.reset([name], np.ones(1), {name: 4}, cfg["curriculum"]["levels"])
        start = env.sim.save_state()
        actions = []
        for _ in range(calls):  # R1's gait, so that the timed calls see real contacts
            x = env.observe()[0]
            a = r1.session.run(None, {r1._input: x[None, :]})[0][0].astype(np.float64)
            actions.append(a)
            if env.step(a)[3] is not None:
                break
        for _ in range(2):  # the second pass is timed (caches warm)
            env.sim.restore_state(start)
            env.reset([name], np.ones(1), {name: 4}, cfg["curriculum"]["levels"])
            env.sim.restore_state(start)
            t0 = time.perf_counter()
            for a in actions:
                env.observe()
                env.step(a)
            call = (time.perf_counter() - t0) / len(actions)
        env.sim.restore_state(start)
        m, d, n = env.sim.model, env.sim.data, env.sim.params.substeps
        from fly_g1_sim.interface import targets_from_action29

        targets = [targets_from_action29(a, env.walker.action_scale) for a in actions]
        t0 = time.perf_counter()
        for q in targets:
            d.ctrl[:] = q
            mujoco.mj_step(m, d, nstep=n)
        floor = (time.perf_counter() - t0) / len(targets)
        out[name] = {"call_ms": 1e3 * call, "physics_ms": 1e3 * floor, "calls": len(actions)}
    return out


def compile_part() -> dict[str, float]:
    """Seconds to compile the robot on the upstairs and a blocks terrain (mean of 5 each)."""
    from fly_g1_sim.robot import build_model
    from fly_g1_sim.terrain import make_terrain

    build_model(make_terrain("flat"))  # the first compile also processes the meshes
    ts = []
    for k in range(5):
        for t in (
            make_terrain("upstairs", difficulty=0.2 * (k + 1)),
            make_terrain("discrete_steps", seed=1000 + k),
        ):
            t0 = time.perf_counter()
            build_model(t)
            ts.append(time.perf_counter() - t0)
    return {"compile_s": sum(ts) / len(ts)}


def train_part(tree: Path, iterations: int) -> dict[str, float]:
    """Samples/s of ``iterations`` PPO iterations (after the first) of ``tree``'s trainer."""
    import json as _json

    prov = _json.loads((tree / "models" / "r1.provenance.json").read_text())
    start = int(prov["iteration"])
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "fly_g1_policy.rl", "--config", "rl", "--out", out, "--fresh",
               "--init-from", str(tree / "models" / "r1.onnx"), "--iterations", str(start + iterations + 1),
               "--no-progress"]  # fmt: skip
        env = {**os.environ, "PYTHONPATH": f"{tree}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
        subprocess.run(cmd, cwd=tree, env=env, check=True, stdout=subprocess.DEVNULL)
        rows = list(csv.DictReader(open(Path(out) / "log.csv")))[-(iterations + 1) :]
    samples = float(rows[-1]["samples"]) - float(rows[0]["samples"])
    wall = float(rows[-1]["wall_s"]) - float(rows[0]["wall_s"])
    return {"samples_per_s": samples / wall, "iterations": iterations, "wall_s": wall}


def _in_tree(tree: Path, part: str, calls: int) -> dict:
    env = {**os.environ, "PYTHONPATH": f"{tree}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    cmd = [sys.executable, __file__, "--part", part, "--calls", str(calls)]
    done = subprocess.run(cmd, cwd=tree, env=env, check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _commit(tree: Path) -> str:
    done = subprocess.run(
        ["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    )
    return done.stdout.strip() or "?"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="another checkout to measure side by side")
    ap.add_argument("--calls", type=int, default=300, help="env calls per terrain (default 300)")
    ap.add_argument("--iterations", type=int, default=10, help="PPO iterations timed (default 10)")
    ap.add_argument("--skip-train", action="store_true", help="only the env and compile figures")
    ap.add_argument("--part", choices=["env", "compile"], help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.part == "env":
        print(json.dumps(env_part(args.calls)))
        return 0
    if args.part == "compile":
        print(json.dumps(compile_part()))
        return 0
    trees = {"this": ROOT} | ({"baseline": args.baseline.resolve()} if args.baseline else {})
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; "
          + ", ".join(f"{k} = {_commit(t)}" for k, t in trees.items()))  # fmt: skip
    env = {k: _in_tree(t, "env", args.calls) for k, t in trees.items()}
    print("\nenv call on one core, training timestep (ms per call; floor = mj_step alone on the same calls)")
    print(
        f"{'terrain':15s} " + " ".join(f"{k + ' call':>14s} {k + ' floor':>14s} {'ratio':>6s}" for k in trees)
    )
    for name in TERRAINS:
        cells = []
        for k in trees:
            r = env[k][name]
            cells.append(
                f"{r['call_ms']:14.3f} {r['physics_ms']:14.3f} {r['call_ms'] / r['physics_ms']:6.2f}"
            )
        print(f"{name:15s} " + " ".join(cells))
    comp = {k: _in_tree(t, "compile", args.calls) for k, t in trees.items()}
    print("\nmodel compile (s): " + ", ".join(f"{k} {v['compile_s']:.4f}" for k, v in comp.items()))
    if not args.skip_train:
        print(
            f"\ntraining throughput (config rl, {args.iterations} iterations after the first, trainer clock)"
        )
        res = {k: train_part(t, args.iterations) for k, t in trees.items()}
        for k, r in res.items():
            print(f"  {k:9s} {r['samples_per_s']:8.0f} samples/s ({r['wall_s']:.1f} s)")
        if "baseline" in res:
            print(f"  ratio     {res['this']['samples_per_s'] / res['baseline']['samples_per_s']:8.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
