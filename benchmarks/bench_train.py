"""Distillation learner throughput: labelled samples and gradient steps per second of learning, against a
baseline commit measured in the same run.

Usage: ``python benchmarks/bench_train.py --baseline COMMIT [--config train_r1_stairs] [--calls 200]
[--rounds 5] [--core ei_graph|gru] [--threads N] [--profile] [--floor]``.

The learner alone (:func:`fly_g1_policy.train.learner.tbptt_update`: forward, masked MSE, truncated BPTT,
Adam, gradient clipping, the Dale / support projection) on one fixed synthetic batch with the config's
learner settings: ``batch_episodes`` episodes of ``--calls`` calls each (every call labelled), one update
per ``bptt`` calls, ``threads`` torch threads; the model is the config's ``init_from`` checkpoint (the
graph core, ``models/t_graph.onnx`` for ``train_r1_stairs``) or, with ``--core gru``, the GRU arm
initialised for the config's connectome. Observations ~ N(0, 0.5^2), labels ~ N(0, 0.3^2) (seeded; the
cost of a step does not depend on the values).

``--baseline COMMIT`` is checked out in a temporary ``git worktree``; the same batch and model run there
through that commit's own learner, in a worker process of this script with that checkout first on
``PYTHONPATH``, and here in another worker. The two workers take turns, one round each (a round is one pass
over the batch), so both see the same load of this shared machine; the figures are medians over
``--rounds`` rounds after a warm-up round. Printed: the machine (``lscpu`` model name, cores), the load
averages before and after, per round and median samples/s and steps/s of each, the speed-up, the first
round's loss of each (the same batch and initial parameters: equal within float32 rounding) and the loss
of every round after it (the label-loss curve of each learner on that batch), and the share
of stage 8's wall (``--stage-steps`` gradient steps against ``--rollout-min`` minutes of rollout, the
stage's figures in docs/training.md) the learner would take at each rate. ``--profile`` prints the
torch.profiler table of one pass here instead; ``--floor`` times the kernels of one gradient step alone
(the CSR products of the core, the edge-gradient SDDMM, the dense u B products, the recurrent GRU halves:
same shapes, threads and process) and, after them, the whole gradient step.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ worker (runs inside one checkout)
def _setup(config: str, calls: int, core: str, threads: int | None, model_path: str):
    """(model, optimizer, batch, cfg) of the learner under test, built from the checkout on sys.path."""
    import numpy as np
    import torch

    from fly_g1_policy.schemas import TrainConfig
    from fly_g1_policy.train.learner import make_batch
    from fly_g1_sim.typed_config import load

    cfg = load(config, TrainConfig)
    ln = cfg.learner
    torch.set_num_threads(int(threads if threads is not None else ln.threads))
    torch.manual_seed(0)
    if core == "gru":
        from fly_g1_policy.cores import core_kind
        from fly_g1_policy.train.settings import core_connectome

        kind = core_kind("gru")
        core_cfg = load("core")
        model = kind.model(kind.init(core_connectome(cfg), 0, core_cfg), core_cfg)
    else:
        from fly_g1_policy.checkpoint import load_checkpoint
        from fly_g1_policy.model import TGraphModel

        model = TGraphModel.from_params(load_checkpoint(model_path).params)
    opt = torch.optim.Adam(model.parameters(), lr=float(ln.lr))
    rng = np.random.default_rng(0)
    n_obs = model.P.shape[1] - model.Q.shape[0]
    episodes = [
        (
            rng.normal(0.0, 0.5, (calls, n_obs)).astype(np.float32),
            rng.normal(0.0, 0.3, (calls, model.C.shape[0])).astype(np.float32),
        )
        for _ in range(int(ln.batch_episodes))
    ]
    return model, opt, make_batch(episodes), cfg


def worker(args: argparse.Namespace) -> None:
    """Answer each line on stdin with one pass over the batch: a JSON line of wall, CPU, steps, samples."""
    from fly_g1_policy.train.learner import tbptt_update

    model, opt, batch, cfg = _setup(args.config, args.calls, args.core, args.threads, args.model)
    ln = cfg.learner
    print(json.dumps({"ready": True}), flush=True)
    for _ in sys.stdin:
        c0, t0 = time.process_time(), time.perf_counter()
        stats = tbptt_update(model, opt, batch, int(ln.bptt), float(ln.grad_clip))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        row = {"wall_s": wall, "cpu_s": cpu, "steps": stats.steps, "samples": stats.samples}
        print(json.dumps(row | {"loss": stats.loss}), flush=True)


def profile(args: argparse.Namespace) -> None:
    """torch.profiler table (self CPU time) of one pass over the batch after a warm-up pass."""
    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as torch_profile

    from fly_g1_policy.train.learner import tbptt_update

    model, opt, batch, cfg = _setup(args.config, args.calls, args.core, args.threads, args.model)
    ln = cfg.learner
    tbptt_update(model, opt, batch, int(ln.bptt), float(ln.grad_clip))
    with torch_profile(activities=[ProfilerActivity.CPU]) as prof:
        t0 = time.perf_counter()
        stats = tbptt_update(model, opt, batch, int(ln.bptt), float(ln.grad_clip))
        wall = time.perf_counter() - t0
    print(f"one pass: {stats.steps} gradient steps, {stats.samples} samples, {wall:.3f} s (profiled)")
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=args.profile_rows))


def _median_ms(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def floor(args: argparse.Namespace) -> None:
    """The kernels of one gradient step timed alone (same shapes, threads and process), their sum, and the
    measured gradient step (a batch of one ``bptt`` chunk) for comparison; medians of ``--rounds`` repeats."""
    import torch

    from fly_g1_policy.train.learner import tbptt_update

    model, opt, batch, cfg = _setup(args.config, int(_bptt(args)), args.core, args.threads, args.model)
    t_len, b = batch.mask.shape
    g = torch.Generator().manual_seed(0)
    rnd = lambda *shape: torch.rand(*shape, generator=g)  # noqa: E731
    k: dict[str, tuple[int, object]] = {}  # name -> (times per step, kernel)
    m_beta = model.W_hh.shape[1]
    s_beta, g_up = rnd(b, m_beta), rnd(b, 3 * m_beta)
    k["upstream GRU recurrent half: state W_hh^T"] = (
        t_len,
        lambda: torch.addmm(model.b_hh, s_beta, model.W_hh.T),
    )
    k["upstream GRU backward: g W_hh, g^T state"] = (t_len, lambda: (g_up @ model.W_hh, g_up.T @ s_beta))
    if args.core == "gru":
        m = model.Wc_hh.shape[1]
        s_core, g_core = rnd(b, m), rnd(b, 3 * m)
        k["core GRU recurrent half: h Wc_hh^T"] = (
            t_len,
            lambda: torch.addmm(model.bc_hh, s_core, model.Wc_hh.T),
        )
        k["core GRU backward: g Wc_hh, g^T h"] = (t_len, lambda: (g_core @ model.Wc_hh, g_core.T @ s_core))
    else:
        w = model.w_values().detach()
        wt = model._csr(model._t_crow, model._t_col, w[model._t_perm])
        wm = model._csr(model._w_crow, model._w_col, w[model._w_perm])
        mask = model._csr(model._w_crow, model._w_col, torch.zeros_like(w))
        h, ub = rnd(model.n, b), rnd(model.n, b)
        prev, gd = rnd(model.n, t_len * b), rnd(model.n, t_len * b)
        u, g_ub = rnd(t_len * b, model.B.shape[0]), rnd(t_len * b, model.n)
        k["core CSR W^T h (n, B)"] = (t_len, lambda: torch.addmm(ub, wt, h))
        k["core CSR W g (n, B)"] = (t_len, lambda: torch.addmm(ub, wm, h))
        k["edge gradient sampled_addmm (n, T B)"] = (
            1,
            lambda: torch.sparse.sampled_addmm(mask, prev, gd.T, beta=0.0),
        )
        k["u B + b and its two gradients (T B rows)"] = (
            1,
            lambda: (u @ model.B, g_ub @ model.B.T, u.T @ g_ub),
        )
    total = 0.0
    with torch.no_grad():
        for name, (times, fn) in k.items():
            ms = _median_ms(fn, args.rounds * 5)
            total += times * ms
            print(f"floor kernel: {name:45s} {ms:8.3f} ms x {times:3d} = {times * ms:8.2f} ms per step")
    ln = cfg.learner
    step = _median_ms(lambda: tbptt_update(model, opt, batch, int(ln.bptt), float(ln.grad_clip)), args.rounds)
    print(
        f"kernels alone: {total:.1f} ms per gradient step; measured gradient step: {step:.1f} ms "
        f"({step / total:.2f}x the kernels); {torch.get_num_threads()} threads; load {os.getloadavg()}"
    )


def _bptt(args: argparse.Namespace) -> int:
    from fly_g1_policy.schemas import TrainConfig
    from fly_g1_sim.typed_config import load

    return int(load(args.config, TrainConfig).learner.bptt)


# ------------------------------------------------------------------ driver
def machine() -> str:
    """``lscpu`` model name and the cores this process may use."""
    name = "unknown"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout.splitlines():
            if line.startswith("Model name:"):
                name = line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{name}, {cores} cores"


class Worker:
    """One worker process of this script in ``tree`` (that checkout first on PYTHONPATH)."""

    def __init__(self, tree: Path, args: argparse.Namespace) -> None:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--config", args.config]
        cmd += ["--calls", str(args.calls), "--core", args.core, "--model", args.model]
        if args.threads is not None:
            cmd += ["--threads", str(args.threads)]
        env = dict(os.environ, PYTHONPATH=str(tree))
        self.proc = subprocess.Popen(
            cmd, cwd=tree, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        if not json.loads(self._line()).get("ready"):
            raise RuntimeError(f"worker in {tree} did not start")

    def _line(self) -> str:
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"worker exited with {self.proc.wait()}")
        return line

    def round(self) -> dict:
        self.proc.stdin.write("go\n")
        self.proc.stdin.flush()
        return json.loads(self._line())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def rates(rows: list[dict]) -> tuple[float, float]:
    """Median labelled samples/s and gradient steps/s over rounds."""
    return (
        statistics.median(r["samples"] / r["wall_s"] for r in rows),
        statistics.median(r["steps"] / r["wall_s"] for r in rows),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", help="commit to compare against (checked out in a temporary worktree)")
    ap.add_argument("--config", default="train_r1_stairs")
    ap.add_argument("--calls", type=int, default=200, help="calls per episode of the batch")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--core", choices=("ei_graph", "gru"), default="ei_graph")
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: the config's)")
    ap.add_argument("--model", default=str(ROOT / "models" / "t_graph.onnx"))
    ap.add_argument("--stage-steps", type=int, default=1920, help="gradient steps of the stage (stage 8)")
    ap.add_argument("--rollout-min", type=float, default=5.8, help="rollout minutes of the stage (stage 8)")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--profile-rows", type=int, default=20)
    ap.add_argument("--floor", action="store_true", help="time the step's kernels alone (this checkout)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker(args)
    if args.profile:
        return profile(args)
    if args.floor:
        return floor(args)
    if not args.baseline:
        ap.error("--baseline COMMIT is required (or --profile)")
    commit = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    dirty = bool(
        subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True).stdout
    )
    base = subprocess.run(
        ["git", "rev-parse", args.baseline], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.strip()
    print(f"machine: {machine()}; load average before: {os.getloadavg()}")
    print(f"this checkout: {commit[:12]}{' (+ uncommitted changes)' if dirty else ''}; baseline: {base[:12]}")
    print(f"config {args.config}, core {args.core}, {args.calls} calls per episode, {args.rounds} rounds")
    with tempfile.TemporaryDirectory(prefix="bench_train_") as tmp:
        tree = Path(tmp) / "baseline"
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(tree), base], cwd=ROOT, check=True, capture_output=True
        )
        try:
            workers = {"baseline": Worker(tree, args), "new": Worker(ROOT, args)}
            rows: dict[str, list[dict]] = {"baseline": [], "new": []}
            first = {k: w.round() for k, w in workers.items()}  # warm-up round (same parameters in both)
            loads = [os.getloadavg()]
            for i in range(args.rounds):
                order = ("baseline", "new") if i % 2 == 0 else ("new", "baseline")
                for k in order:
                    rows[k].append(workers[k].round())
                    r = rows[k][-1]
                    print(
                        f"round {i + 1} {k:8s}: {r['samples'] / r['wall_s']:8.0f} samples/s "
                        f"{r['steps'] / r['wall_s']:6.2f} steps/s "
                        f"(wall {r['wall_s']:.2f} s, CPU {r['cpu_s']:.2f} s)"
                    )
                loads.append(os.getloadavg())
            for w in workers.values():
                w.close()
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)
    (sb, gb), (sn, gn) = rates(rows["baseline"]), rates(rows["new"])
    r0 = rows["new"][0]
    print(f"batch: {r0['samples']} labelled samples, {r0['steps']} gradient steps per round")
    print(f"baseline: {sb:.0f} samples/s, {gb:.3f} steps/s ({1 / gb:.3f} s per step)")
    print(f"new:      {sn:.0f} samples/s, {gn:.3f} steps/s ({1 / gn:.3f} s per step)")
    print(f"speed-up (median samples/s ratio): {sn / sb:.2f}x")
    per_round = [
        n["wall_s"] and b["wall_s"] / n["wall_s"] for b, n in zip(rows["baseline"], rows["new"], strict=True)
    ]
    print("speed-up per round: " + ", ".join(f"{x:.2f}" for x in per_round))
    print(f"first-round loss: baseline {first['baseline']['loss']:.9g}, new {first['new']['loss']:.9g}")
    for k in ("baseline", "new"):  # the same batch again each round: the label-loss curve of each learner
        print(f"loss per round {k:8s}: " + ", ".join(f"{r['loss']:.6g}" for r in [first[k], *rows[k]]))
    for k, g in (("baseline", gb), ("new", gn)):
        learn = args.stage_steps / g / 60.0
        share = learn / (learn + args.rollout_min)
        print(
            f"stage share ({args.stage_steps} steps, {args.rollout_min} rollout min) {k}: "
            f"{learn:.1f} min, {share:.0%}"
        )
    print(
        f"load average during rounds (1 min): {', '.join(f'{la[0]:.2f}' for la in loads)}; "
        f"after: {os.getloadavg()}"
    )


if __name__ == "__main__":
    main()
