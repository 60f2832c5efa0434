"""R1 rollout cost: one env call against its physics floor, model compiles, and training throughput.

Usage: ``python benchmarks/bench_rl.py [--baseline DIR] [--calls N] [--blocks B] [--iterations K]
[--rollouts R] [--train-repeats N] [--skip-train]``.

``--baseline DIR`` is another checkout of this project (e.g. ``git worktree add /tmp/base <commit>``): every
figure is then measured for it too, in the same run, by this same script run with that checkout first on
``PYTHONPATH`` (its own env, rewards and configs), and the ratio is printed. Figures:

* env call: wall time per env and call of a worker's envs (``--envs``, stepped together where the checkout
  batches them: observation, height scan, foot quantities, reward and termination included; no network)
  on one core, per terrain at its curriculum level 4, driven by R1's own actions (``models/r1.onnx``,
  computed before the timing), against the physics floor: the same calls' ``mj_step`` alone from the same
  start states; each figure and the ratio are medians over ``--blocks`` blocks of calls and their floor.
* compile: seconds to compile the robot on one terrain.
* rollout (this checkout only): ``rl.yaml``'s ``workers`` rollout workers (each its ``envs_per_worker``
  envs, contract and training timesteps mixed as in training, the actor of ``models/r1_base.onnx``, the
  first iteration's curriculum), each in its own process pinned to its own core, ``--rollouts`` rollouts
  of ``steps_per_iteration`` calls after a first one, started together as the trainer starts them: the
  slowest worker's wall per rollout against the most ``mj_step`` seconds of a worker in it (medians), and
  from these the rollout-only throughput (samples / wall: no learning) and the physics ceiling of the
  trainer's throughput (samples / ``mj_step`` seconds: no env, network or learning cost).
* training: samples per second of ``python -m fly_g1_policy.rl`` (config ``rl``, ``--init-from
  models/r1_base.onnx``, the plain actor that config trains, or ``models/r1.onnx`` in a checkout without
  it; its 2 worker processes and learner) over ``--iterations`` PPO iterations after the first, on the
  trainer's clock (rollout + learning), and the reward per call of each iteration (the same config and
  seed in both checkouts: the same curve within noise); ``--train-repeats N`` rounds, the checkouts' order
  alternating, give the ratio per round and its median.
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


def env_part(calls: int, n_envs: int, blocks: int) -> dict[str, dict[str, float]]:
    """Per terrain: {"call_ms", "physics_ms"} per env call and their "ratio", ``n_envs`` envs stepped
    together (a worker's batch where the checkout has one, else one after another), over ``calls`` calls,
    on one core: medians over ``blocks`` blocks, each the calls then their floor (:func:`time_block`), so
    that a call and its floor are timed seconds apart and a change of load spoils a block, not the figure."""
    import numpy as np

    from fly_g1_policy.r1 import R1Walker
    from fly_g1_policy.rl import env as env_module

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    try:  # a baseline checkout may read its configs as plain mappings
        from fly_g1_sim.typed_config import load

        cfg = load("rl")
        levels = cfg.curriculum.levels
    except ImportError:
        from fly_g1_sim.config import load_config

        cfg = load_config("rl")
        levels = cfg["curriculum"]["levels"]
    physics, models = env_module.env_physics(cfg)
    r1 = R1Walker(ROOT / "models" / "r1.onnx")
    batched = hasattr(env_module, "TerrainEnvs")
    out = {}
    for name in TERRAINS:
        envs = [
            env_module.TerrainEnv(cfg, np.random.default_rng([0, i]), models, physics[-1])
            for i in range(n_envs)
        ]
        for e in envs:
            e.reset([name], np.ones(1), {name: 4}, levels)
        starts = [e.sim.save_state() for e in envs]
        actions = np.zeros((calls, n_envs, 29))
        for t in range(calls):  # R1's gait, so that the timed calls see real contacts (falls included)
            for i, e in enumerate(envs):
                x = e.observe()[0][None]
                actions[t, i] = r1.session.run(None, {r1._input: x})[0][0].astype(np.float64)
            for e, a in zip(envs, actions[t], strict=True):
                e.step(a)
        timed = [time_block(envs, starts, actions, name, levels, batched) for _ in range(blocks)]
        call, floor = np.array(timed).T
        out[name] = {
            "call_ms": 1e3 * float(np.median(call)),
            "physics_ms": 1e3 * float(np.median(floor)),
            "ratio": float(np.median(call / floor)),
        }
    return out


def time_block(envs: list, starts: list, actions, name: str, levels, batched: bool) -> tuple[float, float]:
    """(env call, physics floor) in s per env call: ``actions`` (calls, N, 29) played through the envs on
    terrain ``name`` from the saved sim states ``starts`` (a worker's batch where the checkout has one),
    then the same calls' ``mj_step`` alone from the same states."""
    import mujoco
    import numpy as np

    from fly_g1_policy.rl import env as env_module
    from fly_g1_sim.interface import targets_from_action29

    calls, n_envs = actions.shape[:2]
    for e, st in zip(envs, starts, strict=True):
        e.reset([name], np.ones(1), {name: 4}, levels)
        e.sim.restore_state(st)
        e.limit = calls + 1  # the timed calls never reset an env
    t0 = time.perf_counter()
    if batched:
        group = env_module.TerrainEnvs(envs)
        group.observe()
        for t in range(calls):
            group.step(actions[t])
    else:
        for t in range(calls):
            for e, a in zip(envs, actions[t], strict=True):
                e.observe()
                e.step(a)
    call = (time.perf_counter() - t0) / (calls * n_envs)
    for e, st in zip(envs, starts, strict=True):
        e.sim.restore_state(st)
    t0 = time.perf_counter()
    for t in range(calls):
        for e, a in zip(envs, actions[t], strict=True):
            e.sim.data.ctrl[:] = targets_from_action29(a, 0.25)
            mujoco.mj_step(e.sim.model, e.sim.data, nstep=e.sim.params.substeps)
    return call, (time.perf_counter() - t0) / (calls * n_envs)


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


def rollout_part(rollouts: int) -> dict[str, float]:
    """``rl.yaml``'s rollout workers, each in its own process on its own core, stepping their rollouts
    together as in training (see the module text): per rollout the slowest worker's wall and the most
    ``mj_step`` seconds of a worker; medians over ``rollouts``, the samples per rollout of all workers."""
    import multiprocessing as mp

    import numpy as np

    from fly_g1_policy.schemas import RLConfig
    from fly_g1_sim.typed_config import load

    workers = int(load("rl", RLConfig).workers)
    ctx = mp.get_context("spawn")
    barrier, results = ctx.Barrier(workers), ctx.Queue()
    procs = [
        ctx.Process(target=_rollout_worker, args=(i, rollouts, barrier, results)) for i in range(workers)
    ]
    for p in procs:
        p.start()
    got = [results.get() for _ in procs]
    for p in procs:
        p.join()
    walls = np.max([g["walls"] for g in got], axis=0)
    physics = np.max([g["physics"] for g in got], axis=0)
    return {
        "wall_s": float(np.median(walls)), "physics_s": float(np.median(physics)),
        "samples": sum(g["samples"] for g in got), "workers": workers,
    }  # fmt: skip


def _rollout_worker(worker_id: int, rollouts: int, barrier, results) -> None:
    """One rollout worker of :func:`rollout_part`: pinned to core ``worker_id`` (modulo the usable cores),
    a first rollout, then ``rollouts`` timed ones, each started with the others at ``barrier``."""
    import mujoco

    from fly_g1_policy.rl.run import RLTrainer
    from fly_g1_policy.rl.workers import RolloutWorker

    if hasattr(os, "sched_setaffinity"):
        cores = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cores[worker_id % len(cores)]})
    with tempfile.TemporaryDirectory() as out:
        trainer = RLTrainer("rl", Path(out), fresh=True, init_from=ROOT / "models" / "r1_base.onnx")
        job, cfg = trainer._job(), trainer.cfg
    worker = RolloutWorker(cfg, worker_id)
    step, spent = mujoco.mj_step, [0.0]

    def timed_step(*a: object, **kw: object) -> None:
        t0 = time.perf_counter()
        step(*a, **kw)
        spent[0] += time.perf_counter() - t0

    worker.rollout(job)  # the first episodes' resets and the terrains' compiles
    walls, physics = [], []
    mujoco.mj_step = timed_step
    for _ in range(rollouts):
        barrier.wait()
        spent[0] = 0.0
        t0 = time.perf_counter()
        worker.rollout(job)
        walls.append(time.perf_counter() - t0)
        physics.append(spent[0])
    mujoco.mj_step = step
    samples = int(cfg.envs_per_worker) * int(cfg.steps_per_iteration)
    results.put({"walls": walls, "physics": physics, "samples": samples})


def tree_env(tree: Path) -> dict[str, str]:
    """This process's environment with the checkout ``tree`` first on ``PYTHONPATH``."""
    return {**os.environ, "PYTHONPATH": f"{tree}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}


def train_part(tree: Path, iterations: int) -> dict[str, float]:
    """Samples/s of ``iterations`` PPO iterations (after the first) of ``tree``'s trainer."""
    import json as _json

    name = "r1_base" if (tree / "models" / "r1_base.onnx").exists() else "r1"  # older checkouts: R1 is plain
    prov = _json.loads((tree / "models" / f"{name}.provenance.json").read_text())
    start = int(prov["iteration"])
    with tempfile.TemporaryDirectory() as out:
        base, last = tree / "models" / f"{name}.onnx", str(start + iterations + 1)
        cmd = [sys.executable, "-m", "fly_g1_policy.rl", "--config", "rl", "--out", out, "--fresh",
               "--init-from", str(base), "--iterations", last, "--no-progress"]  # fmt: skip
        env = tree_env(tree)
        subprocess.run(cmd, cwd=tree, env=env, check=True, stdout=subprocess.DEVNULL)
        rows = list(csv.DictReader(open(Path(out) / "log.csv")))[-(iterations + 1) :]
    samples = float(rows[-1]["samples"]) - float(rows[0]["samples"])
    wall = float(rows[-1]["wall_s"]) - float(rows[0]["wall_s"])
    curve = [float(r["reward_per_call"]) for r in rows]
    return {"samples_per_s": samples / wall, "iterations": iterations, "wall_s": wall, "reward": curve}


def _in_tree(tree: Path, part: str, args: argparse.Namespace) -> dict:
    env = tree_env(tree)
    cmd = [sys.executable, __file__, "--part", part, "--calls", str(args.calls), "--envs", str(args.envs)]
    cmd += ["--blocks", str(args.blocks), "--rollouts", str(args.rollouts)]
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
    ap.add_argument("--calls", type=int, default=200, help="calls per env and terrain (default 200)")
    ap.add_argument("--envs", type=int, default=16, help="envs stepped together (default 16)")
    ap.add_argument("--blocks", type=int, default=5, help="timed blocks per terrain, medians (default 5)")
    ap.add_argument("--iterations", type=int, default=10, help="PPO iterations timed (default 10)")
    ap.add_argument("--train-repeats", type=int, default=1, help="training rounds, medians (default 1)")
    ap.add_argument("--rollouts", type=int, default=5, help="timed worker rollouts, medians (default 5)")
    ap.add_argument("--skip-train", action="store_true", help="only the env, compile and rollout figures")
    ap.add_argument("--part", choices=["env", "compile", "rollout"], help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.part == "env":
        print(json.dumps(env_part(args.calls, args.envs, args.blocks)))
        return 0
    if args.part == "compile":
        print(json.dumps(compile_part()))
        return 0
    if args.part == "rollout":
        print(json.dumps(rollout_part(args.rollouts)))
        return 0
    trees = {"this": ROOT} | ({"baseline": args.baseline.resolve()} if args.baseline else {})
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; "
          + ", ".join(f"{k} = {_commit(t)}" for k, t in trees.items()))  # fmt: skip
    if min(args.blocks, args.rollouts, args.train_repeats) < 1:
        ap.error("--blocks, --rollouts and --train-repeats must be at least 1")
    env = {k: _in_tree(t, "env", args) for k, t in trees.items()}
    print(
        f"\nenv call, one core, {args.envs} envs, training timestep (ms per env call; floor: mj_step alone;"
        f" medians of {args.blocks} blocks of {args.calls} calls)"
    )
    print(
        f"{'terrain':15s} " + " ".join(f"{k + ' call':>14s} {k + ' floor':>14s} {'ratio':>6s}" for k in trees)
    )
    for name in TERRAINS:
        cells = []
        for k in trees:
            r = env[k][name]
            cells.append(f"{r['call_ms']:14.3f} {r['physics_ms']:14.3f} {r['ratio']:6.2f}")
        print(f"{name:15s} " + " ".join(cells))
    comp = {k: _in_tree(t, "compile", args) for k, t in trees.items()}
    print("\nmodel compile (s): " + ", ".join(f"{k} {v['compile_s']:.4f}" for k, v in comp.items()))
    roll = _in_tree(ROOT, "rollout", args)
    ceiling = roll["samples"] / roll["physics_s"]
    print(
        f"\nrollout, this checkout, {roll['workers']} workers on their own cores ({roll['samples']} samples"
        f" per rollout, medians of {args.rollouts}): wall {roll['wall_s']:.3f} s, mj_step"
        f" {roll['physics_s']:.3f} s ({roll['wall_s'] / roll['physics_s']:.2f}x); rollout only"
        f" {roll['samples'] / roll['wall_s']:.0f} samples/s, physics ceiling {ceiling:.0f} samples/s"
    )
    if not args.skip_train:
        print(
            f"\ntraining throughput (config rl, {args.iterations} iterations after the first, trainer clock;"
            f" {args.train_repeats} round(s), the checkouts' order alternating)"
        )
        runs: dict[str, list[dict]] = {k: [] for k in trees}
        for i in range(args.train_repeats):
            for k in list(trees)[:: 1 if i % 2 == 0 else -1]:
                runs[k].append(train_part(trees[k], args.iterations))
        for i in range(args.train_repeats):
            cells = [
                f"{k} {r[i]['samples_per_s']:.0f} samples/s ({r[i]['wall_s']:.1f} s)" for k, r in runs.items()
            ]
            print(f"  round {i + 1}: " + ", ".join(cells))
        for k, r in runs.items():  # same config and seed: the same curve within noise
            print(f"  {k:9s} reward per call by iteration: " + " ".join(f"{v:.3f}" for v in r[0]["reward"]))
        if "baseline" in runs:
            import numpy as np

            ratios = [a["samples_per_s"] / b["samples_per_s"] for a, b in zip(*runs.values(), strict=True)]
            base = float(np.median([b["samples_per_s"] for b in runs["baseline"]]))
            print("  ratio per round " + " ".join(f"{r:.2f}x" for r in ratios))
            print(f"  ratio, median  {float(np.median(ratios)):.2f}x")
            print(f"  physics ceiling / median baseline {ceiling / base:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
