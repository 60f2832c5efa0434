"""The resumable PPO loop for R1: rollouts in worker processes, GAE + PPO in the main process.

``<out>/state.pt`` (actor, critic, log std, optimiser, learning rate, curriculum, counters, log) is written
atomically every ``save_every`` iterations and when the run is stopped (Ctrl-C / SIGTERM); the same command
resumes it (the episodes in flight at the stop are restarted). ``log.csv`` and ``curves.png`` are rewritten
with the state. Export: the current actor as ONNX + ``<stem>.provenance.json`` + ``<stem>.log.csv`` +
``<stem>.critic.pt``; ``--init-from`` continues a run from such an export (how a run moves between
machines), with its critic when the file is there. A config's ``residual`` section trains a residual
policy on a frozen actor instead (:mod:`fly_g1_policy.rl.residual`), exported as one graph of the same
inputs and outputs.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from fly_g1_policy.height_scan import HeightScan
from fly_g1_policy.r1 import GAIT_PERIOD_KEY
from fly_g1_policy.reference import WalkerObservation, reference_model_file
from fly_g1_policy.rl import legacy
from fly_g1_policy.rl.curriculum import Curriculum, EnvLevels
from fly_g1_policy.rl.env import CRITIC_EXTRAS
from fly_g1_policy.rl.networks import Critic, WalkerActor, export_onnx
from fly_g1_policy.rl.ppo import PPO, Batch, gae
from fly_g1_policy.rl.residual import ResidualActor, build_actor
from fly_g1_policy.schemas import RLConfig
from fly_g1_policy.train.curves import write_csv
from fly_g1_policy.train.settings import config_digest
from fly_g1_sim.episode import load_protocol
from fly_g1_sim.robot import robot_params
from fly_g1_sim.typed_config import load, replace, to_dict

if TYPE_CHECKING:
    from fly_g1_policy.rl.ray_workers import RayWorkerPool
    from fly_g1_policy.rl.workers import WorkerPool


class RLError(RuntimeError):
    """A run directory that cannot be resumed with this config."""


CARRIED_KEYS = ("seed", "episode", "curriculum.terrains", "curriculum.levels")
"""Config keys (and everything below them) an ``--init-from`` continuation must share with its checkpoint:
what its actor, curriculum levels and counters mean. Everything else (PPO, rewards, curriculum thresholds,
batch shape, the physics timestep: ``--physics contract`` fine-tunes at the evaluation's) may be retuned
between runs."""


def _carried(key: str) -> bool:
    """Whether dotted config key ``key`` is, or lies below, one of :data:`CARRIED_KEYS`."""
    return any(key == c or key.startswith(c + ".") for c in CARRIED_KEYS)


def _config_changes(old: dict[str, Any], new: dict[str, Any], prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two configs (nested dicts compared key by key)."""
    out = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        name = prefix + key
        if isinstance(a, dict) and isinstance(b, dict):
            out += _config_changes(a, b, name + ".")
        elif a != b:
            out.append(name)
    return out


class RLTrainer:
    """Holds the networks, the PPO state and the curriculum of one run directory."""

    def __init__(
        self,
        config: str,
        out: Path,
        fresh: bool = False,
        iterations: int | None = None,
        init_from: Path | None = None,
        physics: str = "train",
    ) -> None:
        """``init_from``: an exported R1 ONNX (its provenance) to continue from when ``out`` has no state:
        actor, noise, learning rate, curriculum and counters come from it, and the critic exported beside
        it (``<stem>.critic.pt``) where there is one; a new critic (none beside it) is trained alone for
        ``value_warmup`` iterations first (the way runs continue across machines: models/r1.onnx). With a
        ``residual`` section and a plain checkpoint, its actor becomes the frozen base of a new residual
        (zero at the start) that learns at the config's ``ppo.learning_rate`` with a new critic; only the
        noise, curriculum, counters and log come along as above.
        ``physics``: ``train`` (the config's timestep) or ``contract`` (the robot contract's 1 ms x 20,
        what evaluation uses; slower per sample)."""
        self.cfg: RLConfig = load(config, RLConfig)
        if physics == "contract":
            base = robot_params()
            contract = replace(self.cfg.physics, timestep=base.timestep, substeps=base.substeps)
            self.cfg = replace(self.cfg, physics=contract)
        elif physics != "train":
            raise RLError(f"physics must be train or contract, got '{physics}'")
        every, save = int(self.cfg.snapshot_every), int(self.cfg.save_every)
        if every < 0 or (every > 0 and every % save != 0):
            raise RLError(f"snapshot_every must be 0 or a multiple of save_every ({save}), got {every}")
        self.cfg_dict = to_dict(self.cfg)
        """The config as a plain mapping: what state.pt and the exported provenance store and compare."""
        self.iterations = int(iterations if iterations is not None else self.cfg.iterations)
        self.out = out
        out.mkdir(parents=True, exist_ok=True)
        scan = HeightScan()
        self.scan_size = scan.size
        with torch.random.fork_rng(devices=[]):  # initial weights from the config's seed; global RNG kept
            torch.manual_seed(int(self.cfg.seed))
            base = WalkerActor.from_walker(reference_model_file(), self.scan_size)
            self.actor = build_actor(self.cfg.residual, scan, base)
            """The plain actor, or with a ``residual`` section a residual on it (frozen: ``--init-from`` a
            plain checkpoint puts that checkpoint's actor there)."""
            n_critic = self.actor.n_scan + 100 + len(CRITIC_EXTRAS)
            self.critic = Critic(n_critic, base.obs_mean, base.obs_std)
        self.ppo = PPO(self.actor, self.critic, self.cfg.ppo)
        self.ppo.apply_noise_floor()
        self.curriculum = Curriculum(self.cfg.curriculum)
        mode = self.cfg.curriculum.mode
        self.env_levels: EnvLevels | None = None
        """The distance curriculum's level per (worker, env, terrain) (``curriculum.mode: distance``)."""
        if mode == "distance":
            protocol = load_protocol()
            self.env_levels = EnvLevels(
                self.cfg.curriculum, (int(self.cfg.workers), int(self.cfg.envs_per_worker)),
                self.curriculum.level, protocol.success_factor, float(self.cfg.episode.duration_s),
                int(self.cfg.seed),
            )  # fmt: skip
        self.digest = _run_digest(self.cfg_dict)
        self.iteration = 0
        self.warmup_until = int(self.cfg.ppo.value_warmup)
        self.counters = {
            "samples": 0,
            "episodes": 0,
            "wall_rollout_s": 0.0,
            "wall_learn_s": 0.0,
            "wall_s": 0.0,
        }
        self.log: list[dict[str, Any]] = []
        self.best: dict[str, Any] | None = None
        """{"iteration", "score", "actor", "log_std"} of the best curriculum score so far (see score())."""
        self.resumed = False
        self.lineage: list[dict[str, Any]] = []
        """The runs this one continues (``--init-from``), oldest first, with the config keys each changed.
        ``iteration``: the run's counter (curriculum, counters, log) at export; ``actor_iteration``: where
        the exported actor comes from (earlier than ``iteration`` for a ``best`` export); ``residual_base``:
        True where that checkpoint's plain actor became this run's frozen residual base."""
        self.residual_base: dict[str, Any] | None = None
        """A residual run's frozen base: {"checkpoint", "iteration", "config_digest"} of the plain checkpoint
        it was taken from (None for a plain actor, or a residual on the untrained walker)."""
        path = out / "state.pt"
        if path.exists() and not fresh:
            self._load(path)
            self.resumed = True
        elif init_from is not None:
            self._init_from_onnx(Path(init_from))

    # -- state ---------------------------------------------------------------------------------------
    def _digests(self) -> set[str]:
        """The config digests a resumable state.pt may carry: this config's, and the same config's in
        the layout before reward terms carried their parameters (:mod:`fly_g1_policy.rl.legacy`)."""
        old = legacy.downgrade(self.cfg_dict)
        out = {self.digest}
        if old is not None:
            out.add(_run_digest(old))
        return out

    def _load(self, path: Path) -> None:
        blob = torch.load(path, map_location="cpu", weights_only=False)
        if blob["digest"] not in self._digests():
            raise RLError(f"{path} was made with another config (use --fresh to start over)")
        self.actor.load_state_dict(blob["actor"])
        self.critic.load_state_dict(blob["critic"])
        with torch.no_grad():
            self.ppo.log_std.copy_(blob["log_std"])
        self.ppo.load_state_dict(blob)
        self.ppo.lr = float(blob["lr"])
        self.curriculum.load(blob["curriculum"])
        if self.env_levels is not None:
            self.env_levels.load(blob["env_levels"])
        self.iteration = int(blob["iteration"])
        self.warmup_until = int(blob.get("warmup_until", self.warmup_until))
        self.counters = dict(blob["counters"])
        self.log = list(blob["log"])
        self.best = blob.get("best")
        self.lineage = list(blob.get("lineage", []))
        self.residual_base = blob.get("residual_base")

    def _init_from_onnx(self, path: Path) -> None:
        import onnx
        from onnx import numpy_helper

        if not path.is_file():
            raise RLError(f"--init-from: no such checkpoint {path}")
        model = onnx.load(str(path))
        meta = {p.key: p.value for p in model.metadata_props}
        if meta.get("fly_g1_kind") != "r1" or "provenance" not in meta:
            raise RLError(f"--init-from: {path} is not an exported R1 checkpoint")
        prov = json.loads(meta["provenance"])
        changed = _config_changes(legacy.upgrade(prov.get("config", {})), self.cfg_dict)
        fixed = [k for k in changed if _carried(k)]
        if fixed:
            raise RLError(
                f"--init-from: {path} was trained with another config in what its state means: {fixed} "
                f"(everything but {list(CARRIED_KEYS)} may change between runs)"
            )
        self.lineage = [
            *prov.get("lineage", []),
            {"checkpoint": str(path), "iteration": int(prov["iteration"]),
             "actor_iteration": int(prov.get("exported", {}).get("iteration", prov["iteration"])),
             "config_digest": prov.get("config_digest"), "changed": changed},
        ]  # fmt: skip
        arrays = {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}
        was_residual = prov.get("config", {}).get("residual") is not None
        if was_residual and not isinstance(self.actor, ResidualActor):
            raise RLError(f"--init-from: {path} is a residual checkpoint; this config has no residual")
        onto_base = isinstance(self.actor, ResidualActor) and not was_residual
        target = self.actor.base if onto_base else self.actor
        state = target.state_dict()
        missing = [k for k in state if k not in arrays]
        if missing:
            raise RLError(f"--init-from: {path} lacks actor tensors {missing[:3]}")
        try:
            target.load_state_dict({k: torch.tensor(np.array(arrays[k])) for k in state})
        except RuntimeError as exc:  # a residual of other widths
            raise RLError(f"--init-from: {path}'s actor does not fit this config: {exc}") from exc
        with torch.no_grad():
            self.ppo.log_std.copy_(torch.tensor(prov["log_std"]))
        self.ppo.apply_noise_floor()
        if onto_base:  # a new residual: the config's learning rate and a new critic
            self.lineage[-1]["residual_base"] = True
            self.residual_base = {k: self.lineage[-1][k] for k in ("checkpoint", "config_digest")}
            self.residual_base["iteration"] = self.lineage[-1]["actor_iteration"]
        else:
            self.ppo.lr = float(prov["learning_rate"])
            self.residual_base = prov.get("residual", {}).get("base") if was_residual else None
        critic = critic_file(path)
        carried = critic.is_file() and not onto_base
        if carried:  # the critic the run had at the export: no new start
            blob = torch.load(critic, map_location="cpu", weights_only=True)
            self.critic.load_state_dict(blob["critic"])
            self.lineage[-1]["critic_iteration"] = int(blob["iteration"])
        self.curriculum.load(prov["curriculum"])
        if self.env_levels is not None:  # each env starts at a level drawn below the checkpoint's
            self.env_levels = EnvLevels(
                self.cfg.curriculum, self.env_levels.table.shape[:2], self.curriculum.level,
                self.env_levels.success_factor, self.env_levels.duration_s, int(self.cfg.seed),
            )  # fmt: skip
        self.iteration = int(prov["iteration"])
        self.counters = dict(prov["counters"])
        # only a new critic is fitted before the actor moves; a carried one already fits this actor
        self.warmup_until = self.iteration + (0 if carried else int(self.cfg.ppo.value_warmup))
        self.log = _read_log(path.with_name(path.stem + ".log.csv"))

    def score(self) -> float:
        """Curriculum progress: mean over terrain types of (level index + recent success rate there)."""
        c = self.curriculum
        return float(
            np.mean([c.level[t] + (np.mean(c.recent[t]) if c.recent[t] else 0.0) for t in c.terrains])
        )

    def _keep_best(self) -> None:
        s = self.score()
        if self.best is None or s > self.best["score"]:
            self.best = {
                "iteration": self.iteration, "score": s, "log_std": self.ppo.log_std.detach().clone(),
                "actor": {k: v.detach().clone() for k, v in self.actor.state_dict().items()},
            }  # fmt: skip

    def save(self) -> None:
        self._keep_best()
        blob = {
            "digest": self.digest, "actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
            "log_std": self.ppo.log_std.detach().clone(), **self.ppo.state_dict(),
            "lr": self.ppo.lr, "curriculum": self.curriculum.state(), "iteration": self.iteration,
            "env_levels": None if self.env_levels is None else self.env_levels.state(),
            "warmup_until": self.warmup_until,
            "counters": self.counters, "log": self.log, "best": self.best, "torch_version": torch.__version__,
            "lineage": self.lineage, "residual_base": self.residual_base,
        }  # fmt: skip
        tmp = self.out / "state.tmp"
        torch.save(blob, tmp)
        os.replace(tmp, self.out / "state.pt")
        every = int(self.cfg.snapshot_every)
        if every > 0 and self.iteration % every == 0:
            (self.out / "snapshots").mkdir(exist_ok=True)
            shutil.copyfile(self.out / "state.pt", self.out / "snapshots" / f"state-{self.iteration:05d}.pt")
        write_csv(self.out / "log.csv", self.log)
        from fly_g1_policy.rl.curves import plot_rl_curves

        plot_rl_curves(self.out / "curves.png", self.log, self.curriculum.terrains)

    # -- one iteration -------------------------------------------------------------------------------
    def _job(self) -> dict[str, Any]:
        c = self.curriculum
        return {
            "actor": {k: v.detach().clone() for k, v in self.actor.state_dict().items()},
            "noise_std": self.ppo.log_std.detach().exp().numpy().astype(np.float64),
            "steps": int(self.cfg.steps_per_iteration),
            "curriculum": {
                "terrains": c.terrains, "weights": c.weights().tolist(), "levels": dict(c.level),
                "difficulty": c.levels,
                "env_levels": None if self.env_levels is None else self.env_levels.table.tolist(),
            },
        }  # fmt: skip

    def _batch(self, parts: list[dict[str, Any]]) -> tuple[Batch, dict[str, float]]:
        stacked = ("actor_obs", "critic_obs", "trunc_obs", "actions", "rewards", "terminated", "truncated")
        cat = {k: np.concatenate([p[k] for p in parts], axis=1) for k in stacked}
        last = np.concatenate([p["last_critic_obs"] for p in parts], axis=0)
        T, N = cat["rewards"].shape
        p = self.cfg.ppo
        a_obs = torch.from_numpy(cat["actor_obs"].reshape(T * N, -1))
        c_obs = torch.from_numpy(cat["critic_obs"].reshape(T * N, -1))
        acts = torch.from_numpy(cat["actions"].reshape(T * N, -1))
        mu, logp, values = self.ppo.evaluate(a_obs, c_obs, acts)
        with torch.no_grad():
            last_v = self.critic(torch.from_numpy(last)).numpy()
            trunc = cat["truncated"]
            boot = np.zeros_like(trunc)
            if trunc.any():
                ti, ni = np.nonzero(trunc)
                boot[ti, ni] = self.critic(torch.from_numpy(cat["trunc_obs"][ti, ni])).numpy()
        rewards = cat["rewards"] + float(p.gamma) * boot
        dones = np.maximum(cat["terminated"], trunc)
        v = values.numpy().reshape(T, N)
        adv, ret = gae(rewards, v, dones, last_v, float(p.gamma), float(p.lam))
        batch = Batch(a_obs, c_obs, acts, logp, mu, torch.from_numpy(adv.reshape(-1)),
                      torch.from_numpy(ret.reshape(-1).astype(np.float32)))  # fmt: skip
        return batch, {"reward_per_call": float(cat["rewards"].mean()), "samples": T * N}

    def _report(self, outcomes: list[dict[str, Any]]) -> None:
        """Move the curriculum by the finished (not shortened) episodes."""
        for o in outcomes:
            if o["partial"]:
                continue
            if self.env_levels is None:
                self.curriculum.report(o["terrain"], o["level"], o["success"])
                continue
            self.env_levels.report(
                o["worker"], o["env"], o["terrain"], o["level"], o["progress_m"], o["speed"]
            )
            self.curriculum.record(o["terrain"], o["success"])
        if self.env_levels is not None:
            self.curriculum.level.update(self.env_levels.typical())

    def step(self, pool: WorkerPool | RayWorkerPool) -> dict[str, Any]:
        t0 = time.perf_counter()
        parts = pool.rollout(self._job())
        t1 = time.perf_counter()
        outcomes = [o for p in parts for o in p["outcomes"]]
        self._report(outcomes)
        outcomes = [o for o in outcomes if not o["partial"]]
        batch, info = self._batch(parts)
        critic_only = self.iteration < self.warmup_until
        stats = self.ppo.update(
            batch, critic_only, np.random.default_rng([int(self.cfg.seed), self.iteration])
        )
        t2 = time.perf_counter()
        self.counters["samples"] += info["samples"]
        self.counters["episodes"] += len(outcomes)
        self.counters["wall_rollout_s"] += t1 - t0
        self.counters["wall_learn_s"] += t2 - t1
        self.counters["wall_s"] += t2 - t0
        row: dict[str, Any] = {
            "iteration": self.iteration, "samples": self.counters["samples"], "episodes": len(outcomes),
            "reward_per_call": info["reward_per_call"], "noise_std": self.ppo.noise_std,
            "critic_only": int(critic_only), "steps_per_s": info["samples"] / max(t1 - t0, 1e-9),
            "wall_s": self.counters["wall_s"], **stats,
        }  # fmt: skip
        if outcomes:
            row["episode_return"] = float(np.mean([o["ret"] for o in outcomes]))
            row["episode_success"] = float(np.mean([o["success"] for o in outcomes]))
            row["episode_fall"] = float(np.mean([o["terminated"] for o in outcomes]))
            hz = robot_params().policy_hz  # progress / commanded distance over the calls the episode ran
            row["progress_ratio"] = float(
                np.mean([o["progress_m"] * hz / (o["speed"] * o["steps"]) for o in outcomes])
            )
            row["abs_yaw_drift"] = float(np.mean([abs(o["yaw_drift"]) for o in outcomes]))
            for name, flag in (("contract", True), ("train_physics", False)):
                mine = [o["success"] for o in outcomes if o["contract_physics"] == flag]
                if mine:
                    row[f"success_{name}"] = float(np.mean(mine))
        mean_level = self.env_levels.mean() if self.env_levels is not None else None
        for t in self.curriculum.terrains:
            row[f"level_{t}"] = self.curriculum.level[t]
            if mean_level is not None:
                row[f"mean_level_{t}"] = mean_level[t]
            mine = [o["success"] for o in outcomes if o["terrain"] == t]
            if mine:
                row[f"success_{t}"] = float(np.mean(mine))
        self.log.append(row)
        self.iteration += 1
        return row

    def train(self, progress: bool = True, executor: str = "local", address: str = "") -> None:
        """Run iterations up to :attr:`iterations`, saving every ``save_every`` and at the end (also on
        Ctrl-C). ``executor``: the rollout workers as local processes or Ray actors (:func:`open_pool`)."""
        from tqdm import tqdm

        if self.iteration >= self.iterations:
            return
        torch.set_num_threads(int(self.cfg.threads))
        pool = open_pool(self.cfg, executor, address)
        bar = tqdm(
            total=self.iterations, initial=self.iteration, desc="R1 PPO", unit="it", disable=not progress
        )
        try:
            while self.iteration < self.iterations:
                row = self.step(pool)
                lv = "".join(str(self.curriculum.level[t]) for t in self.curriculum.terrains)
                ok = row.get("episode_success", float("nan"))
                bar.set_postfix(r=f"{row['reward_per_call']:.3f}", ok=f"{ok:.2f}", lv=lv,
                                sps=f"{row['steps_per_s']:.0f}", std=f"{row['noise_std']:.3f}")  # fmt: skip
                bar.update(1)
                if self.iteration % int(self.cfg.save_every) == 0:
                    self.save()
        finally:
            bar.close()
            pool.close()
            self.save()

    # -- export --------------------------------------------------------------------------------------
    def provenance(self) -> dict[str, Any]:
        """What the export says of itself; a residual run adds ``residual`` ({"config": the config's
        section, "base": :attr:`residual_base`})."""
        c = self.counters
        residual = self.cfg_dict.get("residual")
        kind = "privileged reference R1 (PPO from the pretrained fastsac walker)"
        if residual is not None:
            kind = "privileged reference R1: a residual policy (PPO) on a frozen R1 actor"
        out: dict[str, Any] = {
            "kind": kind,
            "iteration": self.iteration, "samples": c["samples"], "episodes": c["episodes"],
            "wall_s": round(c["wall_s"], 1), "wall_rollout_s": round(c["wall_rollout_s"], 1),
            "wall_learn_s": round(c["wall_learn_s"], 1), "config_digest": self.digest,
            "config": self.cfg_dict,
            "curriculum": self.curriculum.state(), "noise_std": self.ppo.noise_std, "counters": dict(c),
            "log_std": self.ppo.log_std.detach().tolist(), "learning_rate": self.ppo.lr,
            "warm_start": str(reference_model_file().name), "torch_version": torch.__version__,
            "lineage": self.lineage,
        }  # fmt: skip
        if residual is not None:
            out["residual"] = {"config": residual, "base": self.residual_base}
        return out

    def export(self, path: Path, which: str = "last") -> Path:
        """Write the ``last`` actor or the ``best`` one (highest :meth:`score` at a save) as ONNX."""
        r1 = load("r1").model
        prov = self.provenance()
        actor = self.actor
        if which == "best" and self.best is not None:
            actor = build_actor(self.cfg.residual, HeightScan())
            actor.load_state_dict(self.best["actor"])
            prov.update(log_std=self.best["log_std"].tolist(), exported={"which": "best",
                        "iteration": self.best["iteration"], "score": self.best["score"]})  # fmt: skip
        elif which not in ("last", "best"):
            raise ValueError(f"export which must be last or best, got '{which}'")
        else:
            prov["exported"] = {"which": "last", "iteration": self.iteration, "score": self.score()}
        period = WalkerObservation(gait_period_s=self.cfg.gait_period_s).gait_period_s
        meta = {"fly_g1_kind": "r1", "inputs": json.dumps({"walker": 100, "height_scan": self.scan_size}),
                "provenance": json.dumps(prov, sort_keys=True), GAIT_PERIOD_KEY: repr(period)}  # fmt: skip
        export_onnx(actor, path, meta, (r1.input, r1.output))
        torch.save({"critic": self.critic.state_dict(), "iteration": self.iteration}, critic_file(path))
        path.with_name(path.stem + ".provenance.json").write_text(
            json.dumps(prov, indent=1, sort_keys=True) + "\n"
        )
        write_csv(path.with_name(path.stem + ".log.csv"), self.log)
        return path


def open_pool(cfg: RLConfig, executor: str = "local", address: str = "") -> WorkerPool | RayWorkerPool:
    """The rollout workers of a run: ``local`` = pipe processes
    (:class:`~fly_g1_policy.rl.workers.WorkerPool`), ``ray`` = Ray actors on the cluster at ``address``
    or on a loopback head started for the run (:class:`~fly_g1_policy.rl.ray_workers.RayWorkerPool`; the
    only path that imports ray). Both have ``rollout(job)`` (samples in worker order) and ``close()``.
    ValueError for another executor, or an address without ray."""
    if executor == "local":
        if address:
            raise ValueError("an address needs the ray executor")
        from fly_g1_policy.rl.workers import WorkerPool

        return WorkerPool(cfg)
    if executor == "ray":
        from fly_g1_policy.rl.ray_workers import RayWorkerPool

        return RayWorkerPool(cfg, address)
    raise ValueError(f"unknown executor '{executor}' (local | ray)")


RUN_LENGTH_KEYS = ("iterations", "snapshot_every")
"""Config keys that set how long a run goes and what it keeps, not what it learns: outside the digest, so
a run can be extended or snapshotted without losing its state."""


def _run_digest(cfg: dict[str, Any]) -> str:
    """The digest that a resumable state.pt and an export carry: the config less :data:`RUN_LENGTH_KEYS`."""
    return config_digest({k: v for k, v in cfg.items() if k not in RUN_LENGTH_KEYS})


def critic_file(checkpoint: Path) -> Path:
    """``<stem>.critic.pt`` beside an exported R1: the critic's weights at the export (``--init-from``
    loads them when present; without it a continuation trains a new critic from scratch)."""
    return checkpoint.with_name(checkpoint.stem + ".critic.pt")


def _read_log(path: Path) -> list[dict[str, Any]]:
    """The per-iteration log exported beside a checkpoint (numbers parsed; empty if absent)."""
    import csv

    if not path.is_file():
        return []
    rows = []
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            rows.append({k: float(v) if v not in ("", None) else float("nan") for k, v in row.items()})
    for row in rows:
        row["iteration"] = int(row["iteration"])
    return rows
