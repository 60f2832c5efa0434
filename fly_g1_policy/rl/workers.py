"""Rollout worker processes: each steps ``envs_per_worker`` :class:`~fly_g1_policy.rl.env.TerrainEnv` together
(:class:`~fly_g1_policy.rl.env.TerrainEnvs`) with the broadcast actor (one forward per call for all envs, one
torch thread) and returns its samples as arrays.

Protocol over a pipe: ("rollout", job) -> ("ok", samples) | ("error", traceback); ("close",) ends it.
Episodes run on across iterations (an episode cut by the iteration end continues in the next one). One
worker's state and rollout are :class:`RolloutWorker`, also the body of the Ray actors of
:mod:`fly_g1_policy.rl.ray_workers` (``--executor ray``).
"""

from __future__ import annotations

import multiprocessing as mp
import traceback
from dataclasses import asdict
from typing import Any

import numpy as np

from fly_g1_policy.schemas import RLConfig
from fly_g1_sim import joints


class RolloutWorker:
    """One rollout worker's state and its rollout: ``envs_per_worker`` TerrainEnvs seeded by
    (``cfg.seed``, ``worker_id``, i), the exploration noise seeded by (``cfg.seed``, ``worker_id``, 10000) and
    the actor (one torch thread). Episodes run on across :meth:`rollout` calls. The body of the pipe
    worker process (:func:`_worker`) and of the Ray actor (:mod:`fly_g1_policy.rl.ray_workers`)."""

    def __init__(self, cfg: RLConfig, worker_id: int) -> None:
        import torch

        from fly_g1_policy.height_scan import HeightScan
        from fly_g1_policy.rl.env import TerrainEnv, TerrainEnvs, env_physics
        from fly_g1_policy.rl.residual import build_actor

        torch.set_num_threads(1)
        self.worker_id = int(worker_id)
        seed = int(cfg.seed)
        self.n = int(cfg.envs_per_worker)
        physics, models = env_physics(cfg)
        self.envs = [
            TerrainEnv(cfg, np.random.default_rng([seed, self.worker_id, i]), models, params)
            for i, params in enumerate(physics)
        ]
        self.batch = TerrainEnvs(self.envs)
        self.obs: tuple[np.ndarray, np.ndarray] | None = None
        """The (actor, critic) inputs of the envs' current states, (n, .) float32 each."""
        self.noise_rng = np.random.default_rng([seed, self.worker_id, 10_000])
        self.actor = build_actor(cfg.residual, HeightScan())
        self.started = False

    def rollout(self, job: dict[str, Any]) -> dict[str, Any]:
        """Step every env ``job["steps"]`` calls with ``job["actor"]`` and noise ``job["noise_std"]`` (15)
        on ``job["curriculum"]``; the samples as (steps, envs, .) arrays, the last inputs and the finished
        episodes' outcomes."""
        import torch

        envs, batch, n, worker_id, noise_rng = self.envs, self.batch, self.n, self.worker_id, self.noise_rng
        idx = joints.POLICY_SDK_INDEX
        actor = self.actor
        actor.load_state_dict(job["actor"])
        cur = job["curriculum"]
        terrains, weights, difficulty = cur["terrains"], np.asarray(cur["weights"]), cur["difficulty"]
        table = cur.get("env_levels")  # (workers, envs, terrains) level indices, distance curriculum
        env_levels = [
            cur["levels"]
            if table is None
            else dict(zip(terrains, map(int, table[worker_id][i]), strict=True))
            for i in range(n)
        ]

        if not self.started:
            # first episodes of random length: the batch does not reset in step
            for i, e in enumerate(envs):
                e.reset(terrains, weights, env_levels[i], difficulty,
                        max_calls=int(noise_rng.integers(e.calls // 8, e.calls + 1)))  # fmt: skip
            self.started = True
        steps = int(job["steps"])
        std = np.asarray(job["noise_std"], dtype=np.float64)
        obs = batch.observe() if self.obs is None else self.obs
        a_obs = np.zeros((steps, n, obs[0].shape[1]), np.float32)
        c_obs = np.zeros((steps, n, obs[1].shape[1]), np.float32)
        trunc_obs = np.zeros((steps, n, obs[1].shape[1]), np.float32)
        acts = np.zeros((steps, n, len(idx)), np.float32)
        rew = np.zeros((steps, n), np.float32)
        term = np.zeros((steps, n), np.float32)
        trunc = np.zeros((steps, n), np.float32)
        outcomes = []
        for t in range(steps):
            a_obs[t], c_obs[t] = obs
            with torch.no_grad():
                mu = actor(torch.from_numpy(a_obs[t])).numpy().astype(np.float64)
            a15 = mu[:, idx] + std * noise_rng.standard_normal((n, len(idx)))
            acts[t] = a15
            raw = mu.copy()
            raw[:, idx] = a15
            r, te, tr, outs, nxt = batch.step(raw)
            rew[t], term[t], trunc[t] = r, te, tr
            trunc_obs[t, tr] = nxt[1][tr]
            done = np.flatnonzero(te | tr)
            for i in done:
                outcomes.append({**asdict(outs[i]), "worker": worker_id, "env": int(i)})
                envs[i].reset(terrains, weights, env_levels[i], difficulty)
            if done.size:
                fresh = batch.observe(done)
                nxt[0][done], nxt[1][done] = fresh
            obs = nxt
        self.obs = obs
        last_a, last = obs
        return {
            "actor_obs": a_obs, "critic_obs": c_obs, "actions": acts, "rewards": rew, "terminated": term,
            "truncated": trunc, "trunc_obs": trunc_obs, "last_critic_obs": last, "last_actor_obs": last_a,
            "outcomes": outcomes,
        }  # fmt: skip


def _worker(conn: Any, cfg: RLConfig, worker_id: int) -> None:
    """The pipe worker process: a :class:`RolloutWorker` answering ("rollout", job) until ("close",)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the main process decides when to stop
    worker = RolloutWorker(cfg, worker_id)
    while True:
        msg = conn.recv()
        if msg[0] == "close":
            conn.close()
            return
        try:
            conn.send(("ok", worker.rollout(msg[1])))
        except Exception:
            conn.send(("error", traceback.format_exc()))


class WorkerPool:
    """``workers`` rollout processes (spawn context); :meth:`close` always reaps them."""

    def __init__(self, cfg: RLConfig) -> None:
        ctx = mp.get_context("spawn")
        self.conns = []
        self.procs = []
        for w in range(int(cfg.workers)):
            parent, child = ctx.Pipe()
            p = ctx.Process(target=_worker, args=(child, cfg, w), daemon=True, name=f"rl-worker-{w}")
            p.start()
            child.close()
            self.conns.append(parent)
            self.procs.append(p)

    def rollout(self, job: dict[str, Any]) -> list[dict[str, Any]]:
        for c in self.conns:
            c.send(("rollout", job))
        out = []
        for w, c in enumerate(self.conns):
            kind, payload = c.recv()
            if kind != "ok":
                raise RuntimeError(f"rollout worker {w} failed:\n{payload}")
            out.append(payload)
        return out

    def close(self) -> None:
        for c in self.conns:
            try:
                c.send(("close",))
            except (BrokenPipeError, OSError):
                pass
        for p in self.procs:
            p.join(5)
            if p.is_alive():
                p.kill()
                p.join()
