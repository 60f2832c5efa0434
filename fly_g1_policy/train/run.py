"""The distillation loop: collect (workers) -> aggregate -> truncated-BPTT updates -> evaluate -> checkpoint.

See :mod:`fly_g1_policy.train` for the layout and ``config/train.yaml`` for every number.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import shutil
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
import torch

from fly_g1_policy.checkpoint import export_checkpoint
from fly_g1_policy.connectome import Connectome
from fly_g1_policy.core import Params
from fly_g1_policy.cores import DEFAULT_KIND, core_kind, kind_of
from fly_g1_policy.gru_core import GRUParams
from fly_g1_policy.schemas import TrainConfig
from fly_g1_policy.train.curves import plot_curves, write_csv
from fly_g1_policy.train.learner import make_batch, tbptt_update
from fly_g1_policy.train.rollout import Episode, EpisodeSpec, RolloutPool
from fly_g1_policy.train.settings import beta_at, config_digest, core_connectome
from fly_g1_policy.train.state import TrainState, iteration_rng, load_state, save_state
from fly_g1_sim.config import git_commit, repo_root
from fly_g1_sim.typed_config import load, replace, to_dict

if TYPE_CHECKING:
    from fly_g1_policy.train.ray_rollout import RayRolloutPool

Pool: TypeAlias = "RolloutPool | RayRolloutPool"
"""What collects and evaluates: ``collect(params, specs)``, ``evaluate(params, conditions)``, ``close()``."""

STATE_FILE = "state.pt"
RESUMABLE_KEYS = ("iterations", "max_wall_hours", "lineage", "snapshot_every")
"""Config entries a resumed run may change (to extend a run, or snapshot it); any other change is refused."""
SNAPSHOT_DIR = "snapshots"
"""Subfolder of the run directory for ``snapshot_every`` exports (``it_<iteration>.onnx``)."""


class TrainError(RuntimeError):
    """A run directory that cannot be resumed with this config, or nothing to export."""


def _digest(cfg: TrainConfig) -> str:
    """Digest of the config without :data:`RESUMABLE_KEYS`, and without ``core_kind`` at its default (so a
    config that names the default kind has the digest of one that does not)."""
    d = {k: v for k, v in to_dict(cfg).items() if k not in RESUMABLE_KEYS}
    if d.get("core_kind") == DEFAULT_KIND:
        del d["core_kind"]
    return config_digest(d)


def sample_specs(cfg: TrainConfig, iteration: int) -> list[EpisodeSpec]:
    """The episodes of one iteration (conditions, teacher share, noise seeds) from the iteration's rng."""
    ro = cfg.rollout
    rng = iteration_rng(int(cfg.seed), iteration, 0)
    names = list(ro.terrains)
    weights = np.asarray([float(ro.terrains[k]) for k in names])
    weights = weights / weights.sum()
    seeds = list(ro.terrain_seeds)
    beta = beta_at(cfg, iteration)
    specs = []
    for _ in range(int(ro.episodes)):
        name = names[int(rng.choice(len(names), p=weights))]
        specs.append(
            EpisodeSpec(
                terrain=name,
                terrain_seed=int(seeds[int(rng.integers(len(seeds)))]),
                speed=float(rng.uniform(*ro.speed_range)),
                yaw=float(rng.uniform(*ro.yaw_range)),
                beta=beta,
                noise_std=float(ro.action_noise_std),
                noise_seed=int(rng.integers(2**31)),
                max_calls=int(ro.max_calls),
                takeover_threshold=float(ro.takeover_threshold),
                takeover_calls=int(ro.takeover_calls),
                phase_sync=bool(ro.phase_sync),
            )
        )
    return specs


def select_batch(cfg: TrainConfig, state: TrainState, iteration: int, pass_index: int) -> list[int]:
    """Buffer indices of one batch: a share from the newest iteration, the rest uniformly."""
    ln = cfg.learner
    rng = iteration_rng(int(cfg.seed), iteration, 1 + pass_index)
    size = min(int(ln.batch_episodes), len(state.buffer))
    recent = [i for i, e in enumerate(state.buffer) if e["iteration"] == iteration]
    k = min(len(recent), round(float(ln.recent_fraction) * size))
    chosen = list(rng.choice(recent, size=k, replace=False)) if k else []
    taken = set(chosen)
    rest = [i for i in range(len(state.buffer)) if i not in taken]
    chosen += list(rng.choice(rest, size=min(size - k, len(rest)), replace=False))
    return sorted(int(i) for i in chosen)


def summarise_eval(results: list[dict[str, Any]], policy_hz: float) -> dict[str, Any]:
    """Successes, mean survival and mean E_v of an evaluation, and its score (higher is better)."""
    successes = sum(r["success"] for r in results)
    survival = float(np.mean([r["steps"] for r in results])) / policy_hz
    ev = [r["velocity_rmse"] for r in results if math.isfinite(r["velocity_rmse"])]
    mean_ev = float(np.mean(ev)) if ev else float("nan")
    score = [successes, round(survival, 3), -(mean_ev if math.isfinite(mean_ev) else 1e9)]
    return {
        "successes": successes,
        "conditions": len(results),
        "mean_survival_s": survival,
        "mean_velocity_rmse": mean_ev,
        "mean_forward_displacement": float(np.mean([r["forward_displacement"] for r in results])),
        "score": score,
    }


def open_pool(cfg: TrainConfig, executor: str = "local", address: str = "") -> Pool:
    """The rollout workers of a run: ``local`` = a process pool of ``cfg.workers``
    (:class:`~fly_g1_policy.train.rollout.RolloutPool`), ``ray`` = Ray tasks on the cluster at ``address``
    or on a loopback head started for the run (:class:`~fly_g1_policy.train.ray_rollout.RayRolloutPool`;
    the only path that imports ray). ValueError for another executor, or an address without ray."""
    teacher = (str(cfg.teacher), str(cfg.teacher_checkpoint))
    if executor == "local":
        if address:
            raise ValueError("an address needs the ray executor")
        return RolloutPool(int(cfg.workers), *teacher)
    if executor == "ray":
        from fly_g1_policy.train.ray_rollout import RayRolloutPool

        return RayRolloutPool(int(cfg.workers), *teacher, address=address)
    raise ValueError(f"unknown executor '{executor}' (local | ray)")


class Trainer:
    """One run directory: builds the core, resumes if a state exists, trains, exports."""

    def __init__(self, config: str, out: Path, fresh: bool = False, iterations: int | None = None) -> None:
        self.cfg: TrainConfig = load(config, TrainConfig)
        if iterations is not None:
            self.cfg = replace(self.cfg, iterations=int(iterations))
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.connectome: Connectome = core_connectome(self.cfg)
        self.core_cfg = load("core")
        self.core_kind = core_kind(str(self.cfg.core_kind))
        params0 = self.core_kind.init(self.connectome, int(self.cfg.core_init_seed), self.core_cfg)
        torch.set_num_threads(int(self.cfg.learner.threads))
        self.model = self.core_kind.model(params0, self.core_cfg)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=float(self.cfg.learner.lr))
        path = self.out / STATE_FILE
        if path.exists() and not fresh:
            self.state = load_state(path, self.model, self.optimizer)
            if self.state.config_digest != _digest(self.cfg):
                raise TrainError(
                    f"{path} was written with another training config; use --fresh or another --out"
                )
            self.resumed = True
        else:
            self.state = TrainState(config_digest=_digest(self.cfg))
            self.resumed = False
            if self.cfg.init_from:
                self._warm_start(Path(str(self.cfg.init_from)))
        from fly_g1_sim.robot import robot_params

        self.policy_hz = float(robot_params().policy_hz)

    def _warm_start(self, path: Path) -> None:
        """Start from an earlier run's weights (``state.pt``: its current model) or an ONNX checkpoint."""
        from fly_g1_policy.checkpoint import load_checkpoint

        use_best = path.name.endswith("#best")  # state.pt#best: that run's best evaluation, not its last
        if use_best:
            path = path.with_name(path.name[: -len("#best")])
        if not path.is_absolute():
            path = repo_root() / path
        if not path.is_file():
            raise TrainError(f"init_from: {path} does not exist")
        if path.suffix == ".onnx":
            params = load_checkpoint(path).params
            ref = self.model.to_params()
            if kind_of(params) is not self.core_kind:
                other = kind_of(params).name
                raise TrainError(f"init_from: {path} has core {other}, not {self.core_kind.name}")
            if isinstance(params, GRUParams):
                if params.n != ref.n:
                    raise TrainError(f"init_from: {path} has {params.n} GRU units, this core {ref.n}")
            elif not (np.array_equal(params.src, ref.src) and np.array_equal(params.dst, ref.dst)):
                raise TrainError(f"init_from: {path} has another recurrent support than this connectome")
            self.model.load_state_dict(type(self.model).from_params(params).state_dict())
        else:
            blob = torch.load(path, map_location="cpu", weights_only=False)
            best = blob["state"].get("best") if use_best else None
            if use_best and best is None:
                raise TrainError(f"init_from: {path} has no evaluated best model")
            self.model.load_state_dict(best["model"] if use_best else blob["model"])
        self.init_from = {
            "path": str(path),
            "which": "best" if use_best else "last",
            "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        }

    # ------------------------------------------------------------------ loop
    def train(self, progress: bool = True, executor: str = "local", address: str = "") -> TrainState:
        """Run iterations until ``iterations`` or ``max_wall_hours``; saves on exit (also on Ctrl-C).
        ``executor``: the rollouts in a local process pool or as Ray tasks (:func:`open_pool`)."""
        from tqdm import tqdm

        cfg, st = self.cfg, self.state
        total = int(cfg.iterations)
        budget_s = float(cfg.max_wall_hours) * 3600.0
        bar = tqdm(
            total=total,
            initial=st.iteration,
            desc="distill",
            disable=not progress,
            mininterval=1.0 if sys.stderr.isatty() else 30.0,
            dynamic_ncols=True,
        )
        pool = open_pool(cfg, executor, address)
        try:
            while st.iteration < total and st.wall_total_s < budget_s:
                row = self._iteration(pool)
                bar.update(1)
                bar.set_postfix(
                    loss=f"{row['loss']:.4f}",
                    beta=f"{row['beta']:.2f}",
                    sps=f"{row['samples_per_s']:.0f}",
                    ep_s=f"{row['mean_episode_s']:.1f}",
                    best=self._best_text(),
                )
                if "eval_successes" in row:
                    bar.write(
                        f"after iteration {row['iteration'] + 1}: eval {row['eval_successes']}/"
                        f"{row['eval_conditions']} successes, survival {row['eval_survival_s']:.2f} s, "
                        f"E_v {row['eval_velocity_rmse']:.3f}"
                    )
                if st.iteration % int(cfg.checkpoint_every) == 0:
                    self.save()
                self._snapshot()
        except KeyboardInterrupt:
            bar.write("interrupted: saving the state (resume with the same command)")
        finally:
            pool.close()
            bar.close()
            self.save()
        return st

    def _snapshot(self) -> Path | None:
        """Every ``snapshot_every`` iterations (config; 0 or absent = never) export the current parameters as
        ``<out>/snapshots/it_<iteration>.onnx`` (+ provenance), candidates for ``rl.select``."""
        every = int(self.cfg.snapshot_every or 0)
        if every <= 0 or self.state.iteration % every:
            return None
        path = self.out / SNAPSHOT_DIR / f"it_{self.state.iteration:04d}.onnx"
        path.parent.mkdir(parents=True, exist_ok=True)
        return self.export(path, "last")

    def _best_text(self) -> str:
        b = self.state.best
        return (
            "-" if b is None else f"{b['summary']['successes']}/{b['summary']['conditions']}@{b['iteration']}"
        )

    def _iteration(self, pool: Pool) -> dict[str, Any]:
        cfg, st = self.cfg, self.state
        i = st.iteration
        t_start = time.perf_counter()
        specs = sample_specs(cfg, i)
        params = self.model.to_params()
        episodes: list[Episode] = pool.collect(params, specs)
        t_roll = time.perf_counter()
        for ep in episodes:
            st.buffer.append({"p": ep.p, "labels": ep.labels, "iteration": i})
        cap = int(cfg.learner.buffer_episodes)
        if len(st.buffer) > cap:
            st.buffer = st.buffer[-cap:]
        collected = sum(ep.steps for ep in episodes)
        st.samples_collected += collected
        losses, steps, used, gnorm = [], 0, 0, []
        for k in range(int(cfg.learner.passes)):
            idx = select_batch(cfg, st, i, k)
            batch = make_batch([(st.buffer[j]["p"], st.buffer[j]["labels"]) for j in idx])
            stats = tbptt_update(
                self.model,
                self.optimizer,
                batch,
                int(cfg.learner.bptt),
                float(cfg.learner.grad_clip),
            )
            losses.append(stats.loss)
            gnorm.append(stats.grad_norm)
            steps += stats.steps
            used += stats.samples
        t_learn = time.perf_counter()
        st.samples_trained += used
        st.gradient_steps += steps
        st.wall_rollout_s += t_roll - t_start
        st.wall_learn_s += t_learn - t_roll
        row: dict[str, Any] = {
            "iteration": i,
            "beta": specs[0].beta,
            "loss": float(np.mean(losses)),
            "grad_norm": float(np.mean(gnorm)),
            "gradient_steps": st.gradient_steps,
            "samples_collected": st.samples_collected,
            "samples_trained": st.samples_trained,
            "mean_episode_s": collected / len(episodes) / self.policy_hz,
            "falls": sum(ep.terminated for ep in episodes),
            "student_share": float(np.mean([ep.student_share for ep in episodes])),
            "rollout_s": t_roll - t_start,
            "learn_s": t_learn - t_roll,
            "samples_per_s": collected / max(t_learn - t_start, 1e-9),
        }
        st.iteration += 1
        every = int(cfg.eval.every)
        if st.iteration % every == 0 or st.iteration == int(cfg.iterations):
            row.update(self._evaluate(pool))
        st.wall_total_s += time.perf_counter() - t_start
        row["wall_total_s"] = st.wall_total_s
        st.log.append(row)
        return row

    def _evaluate(self, pool: Pool) -> dict[str, Any]:
        st = self.state
        t0 = time.perf_counter()
        results = pool.evaluate(self.model.to_params(), [tuple(c) for c in self.cfg.eval.conditions])
        summary = summarise_eval(results, self.policy_hz)
        st.wall_eval_s += time.perf_counter() - t0
        st.evals.append({"iteration": st.iteration, **{k: v for k, v in summary.items() if k != "score"}})
        if st.best is None or summary["score"] > st.best["score"]:
            st.best = {
                "iteration": st.iteration,
                "score": summary["score"],
                "summary": summary,
                "results": results,
                "model": copy.deepcopy(self.model.state_dict()),
            }
        return {
            "eval_successes": summary["successes"],
            "eval_conditions": summary["conditions"],
            "eval_survival_s": summary["mean_survival_s"],
            "eval_velocity_rmse": summary["mean_velocity_rmse"],
        }

    # ------------------------------------------------------------------ files
    def save(self) -> None:
        """state.pt, log.csv, eval.csv, curves.png."""
        save_state(self.out / STATE_FILE, self.state, self.model, self.optimizer)
        write_csv(self.out / "log.csv", self.state.log)
        write_csv(self.out / "eval.csv", self.state.evals)
        try:
            plot_curves(self.out / "curves.png", self.state.log, self.state.evals)
        except Exception as exc:  # a plot must never cost the run
            print(f"warning: could not plot curves: {exc}", file=sys.stderr)

    def best_params(self) -> tuple[Params | GRUParams, int]:
        """Parameters of the best evaluation (or the current ones if none) and their iteration."""
        if self.state.best is None:
            return self.model.to_params(), self.state.iteration
        model = type(self.model).from_params(self.model.to_params())
        model.load_state_dict(self.state.best["model"])
        return model.to_params(), int(self.state.best["iteration"])

    def exported_params(self, which: str) -> tuple[Params | GRUParams, int]:
        """The ``best`` evaluation's parameters or the ``last`` (current) ones, and their iteration;
        ValueError for another ``which``."""
        if which == "best":
            return self.best_params()
        if which == "last":
            return self.model.to_params(), self.state.iteration
        raise ValueError(f"export which must be best or last, got '{which}'")

    def export(self, path: Path, which: str = "best") -> Path:
        """Write :meth:`exported_params` of ``which`` as the ONNX checkpoint ``path`` and
        ``<stem>.provenance.json``."""
        from fly_g1_sim.interface import interface_metadata

        params, iteration = self.exported_params(which)
        provenance = self.provenance(iteration)
        provenance["exported"] = {"which": which, "iteration": iteration}
        export_checkpoint(
            params,
            self.connectome,
            path,
            dict(interface_metadata()),
            cfg=self.core_cfg,
            provenance={"kind": "distilled student", "training": provenance},
        )
        side = path.with_name(path.stem + ".provenance.json")
        side.write_text(json.dumps(provenance, indent=1, sort_keys=True) + "\n")
        return path

    def provenance(self, iteration: int) -> dict[str, Any]:
        """Config, seeds, commit, wall times, sample counts, teacher identity/hash, curve summary."""
        st = self.state
        log = st.log
        return {
            "config": to_dict(self.cfg),
            "seed": int(self.cfg.seed),
            "core_init_seed": int(self.cfg.core_init_seed),
            "commit": git_commit(),
            "teacher": _teacher_identity(str(self.cfg.teacher), str(self.cfg.teacher_checkpoint)),
            "connectome_source": self.connectome.provenance.get("source"),
            "init_from": getattr(self, "init_from", None) or self.cfg.init_from,
            "exported_iteration": iteration,
            "iterations_run": st.iteration,
            "samples_collected": st.samples_collected,
            "samples_trained": st.samples_trained,
            "gradient_steps": st.gradient_steps,
            "wall_s": {
                "total": st.wall_total_s,
                "rollout": st.wall_rollout_s,
                "learn": st.wall_learn_s,
                "eval": st.wall_eval_s,
            },
            "curves": {
                "first_loss": log[0]["loss"] if log else None,
                "last_loss": log[-1]["loss"] if log else None,
                "min_loss": min(r["loss"] for r in log) if log else None,
                "evaluations": st.evals,
                "best": None if st.best is None else st.best["summary"],
            },
            "machine": _machine(),
            "lineage": [_stage_summary(Path(str(p))) for p in self.cfg.lineage],
        }


def _stage_summary(path: Path) -> dict[str, Any]:
    """Counters of an earlier stage's ``state.pt`` (the stages this checkpoint was warm-started through)."""
    full = path if path.is_absolute() else repo_root() / path
    if not full.is_file():
        return {"state": str(path), "missing": True}
    s = torch.load(full, map_location="cpu", weights_only=False)["state"]
    return {
        "state": str(path),
        "iterations": s["iteration"],
        "samples_collected": s["samples_collected"],
        "gradient_steps": s["gradient_steps"],
        "wall_s": {"total": s["wall_total_s"], "rollout": s["wall_rollout_s"], "learn": s["wall_learn_s"]},
        "best": None if s.get("best") is None else s["best"]["summary"],
    }


def _teacher_identity(kind: str, checkpoint: str = "") -> dict[str, Any]:
    """Kind, resolved kind (``reference`` -> r1 | fastsac), model file name and sha256 of the teacher."""
    from fly_g1_policy.controllers import model_file, reference_kind

    path = model_file(kind, checkpoint)
    resolved = reference_kind() if kind == "reference" else kind
    out: dict[str, Any] = {"kind": kind, "name": resolved}
    if path is not None:
        out.update(file=str(Path(path).name), sha256=hashlib.sha256(Path(path).read_bytes()).hexdigest())
    return out


def _machine() -> dict[str, Any]:
    import os
    import platform

    return {"cpus": os.cpu_count(), "processor": platform.processor(), "python": platform.python_version()}


def copy_export(src: Path, dst: Path) -> None:
    """Copy an exported checkpoint and its provenance JSON to ``dst``."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)
    side = src.with_name(src.stem + ".provenance.json")
    if side.exists():
        shutil.copyfile(side, dst.with_name(dst.stem + ".provenance.json"))
