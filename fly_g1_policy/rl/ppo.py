"""Generalised advantage estimation and the clipped PPO update (Schulman et al. 2017), with the learning
rate adapted to a target KL (as rsl_rl does). Own implementation: the warm-started walker actor (LayerNorm,
tanh head, noise on 15 of its 29 outputs) and the process-based MuJoCo rollouts do not fit the model and
environment contracts of the maintained PPO libraries without adapters as large as this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from fly_g1_policy.rl.networks import Critic, WalkerActor
from fly_g1_policy.schemas import PPOConfig
from fly_g1_sim import joints

ACTING = torch.tensor(joints.POLICY_SDK_INDEX.tolist(), dtype=torch.long)
"""Indices of the 15 acting outputs (leg + waist) among the actor's 29 (SDK order)."""


def gae(
    rewards: np.ndarray,
    values: np.ndarray,
    dones: np.ndarray,
    last_values: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Advantages and returns, both (T, N); ``dones`` (T, N) ends the recursion (terminated or truncated;
    time-outs carry their bootstrap inside ``rewards``)."""
    T = rewards.shape[0]
    adv = np.zeros_like(rewards)
    last = np.zeros(rewards.shape[1], dtype=rewards.dtype)
    for t in reversed(range(T)):
        nxt = last_values if t == T - 1 else values[t + 1]
        live = 1.0 - dones[t]
        delta = rewards[t] + gamma * nxt * live - values[t]
        last = delta + gamma * lam * live * last
        adv[t] = last
    return adv, adv + values


@dataclass
class Batch:
    """Flattened samples: actor inputs (B, n_a), critic inputs (B, n_c), acting actions (B, 15),
    old log-probabilities, advantages, returns (B,)."""

    actor_obs: torch.Tensor
    critic_obs: torch.Tensor
    actions: torch.Tensor
    old_logp: torch.Tensor
    old_mu: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor


class PPO:
    """Actor, critic, the log standard deviation of the acting outputs and their Adam optimisers.

    With ``critic_learning_rate`` set, the critic has an optimiser of its own at that fixed rate and its
    gradient is clipped on its own, so only the actor's step follows the KL-adapted rate. Without it, one
    optimiser holds all parameters at the adapted rate and one norm clips them together, so the critic
    learns at the actor's rate and the shared clip ties the actor's step to the critic's gradient
    (docs/r1.md has the runs of both).
    """

    def __init__(self, actor: WalkerActor | torch.nn.Module, critic: Critic, cfg: PPOConfig) -> None:
        """``actor``: a :class:`WalkerActor` or a residual on a frozen one
        (:class:`fly_g1_policy.rl.residual.ResidualActor`); only its parameters that require gradients
        are optimised."""
        self.actor, self.critic, self.cfg = actor, critic, cfg
        self.log_std = torch.nn.Parameter(torch.full((len(ACTING),), math.log(float(cfg.init_noise_std))))
        self.lr = float(cfg.learning_rate)
        critic_lr = cfg.critic_learning_rate
        trained = [p for p in actor.parameters() if p.requires_grad]
        actor_params = [*trained, self.log_std]
        critic_params = [*critic.parameters()]
        self.critic_optimizer: torch.optim.Adam | None = None
        if critic_lr is None:  # one optimiser; this parameter order is what stored states hold
            self.clip_groups = [[*trained, *critic_params, self.log_std]]
            self.optimizer = torch.optim.Adam(self.clip_groups[0], lr=self.lr)
        else:
            self.clip_groups = [actor_params, critic_params]
            self.optimizer = torch.optim.Adam(actor_params, lr=self.lr)
            self.critic_optimizer = torch.optim.Adam(critic_params, lr=float(critic_lr))
        self.optimizers = [o for o in (self.optimizer, self.critic_optimizer) if o is not None]
        """The KL-adapted optimiser first; ``clip_groups``: the parameter lists clipped to max_grad_norm."""

    def noise_floor(self) -> torch.Tensor:
        """(15,) lowest noise std per acting output: ``min_noise_std``, raised to ``min_noise_std_joints``
        [pattern] for the joints whose name contains that pattern (raw action units)."""
        floor = [float(self.cfg.min_noise_std)] * len(ACTING)
        names = [joints.SDK_JOINT_NAMES[i] for i in ACTING.tolist()]
        for pattern, std in (self.cfg.min_noise_std_joints or {}).items():
            hit = [k for k, n in enumerate(names) if str(pattern) in n]
            if not hit:
                raise ValueError(f"ppo.min_noise_std_joints: no acting joint name contains '{pattern}'")
            for k in hit:
                floor[k] = max(floor[k], float(std))
        return torch.tensor(floor, dtype=torch.float64)

    def apply_noise_floor(self) -> None:
        """Raise every acting output's noise std to at least :meth:`noise_floor`."""
        low = torch.tensor([math.log(v) for v in self.noise_floor().tolist()], dtype=self.log_std.dtype)
        with torch.no_grad():
            self.log_std.copy_(torch.maximum(self.log_std, low))

    def state_dict(self) -> dict[str, Any]:
        """Optimiser states (for the run's state.pt)."""
        out = {"optimizer": self.optimizer.state_dict()}
        if self.critic_optimizer is not None:
            out["critic_optimizer"] = self.critic_optimizer.state_dict()
        return out

    def load_state_dict(self, blob: dict[str, Any]) -> None:
        self.optimizer.load_state_dict(blob["optimizer"])
        if self.critic_optimizer is not None:
            if "critic_optimizer" not in blob:
                raise ValueError("state.pt has one optimiser; this config (critic_learning_rate) needs two")
            self.critic_optimizer.load_state_dict(blob["critic_optimizer"])

    @property
    def noise_std(self) -> float:
        return float(self.log_std.detach().exp().mean())

    def log_prob(self, mu15: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        std = self.log_std.exp()
        z = (actions - mu15) / std
        return (-0.5 * z**2 - self.log_std - 0.5 * math.log(2 * math.pi)).sum(-1)

    @torch.no_grad()
    def evaluate(self, actor_obs: torch.Tensor, critic_obs: torch.Tensor, actions: torch.Tensor):
        """(mean acting action, log-prob, value) under the current weights."""
        mu = self.actor(actor_obs)[:, ACTING]
        return mu, self.log_prob(mu, actions), self.critic(critic_obs)

    def update(self, batch: Batch, critic_only: bool, rng: np.random.Generator) -> dict[str, float]:
        """Epochs x minibatches of the clipped surrogate + value loss; returns mean losses, KL, lr."""
        c = self.cfg
        n = batch.actions.shape[0]
        mb = n // int(c.minibatches)
        adv = (batch.advantages - batch.advantages.mean()) / (batch.advantages.std() + 1e-8)
        stats = {"surrogate": 0.0, "value_loss": 0.0, "kl": 0.0, "entropy": 0.0}
        count = 0
        for _ in range(int(c.epochs)):
            order = torch.as_tensor(rng.permutation(n))
            for k in range(int(c.minibatches)):
                i = order[k * mb : (k + 1) * mb]
                value = self.critic(batch.critic_obs[i])
                v_loss = ((value - batch.returns[i]) ** 2).mean()
                if critic_only:
                    loss, surr, kl, ent = v_loss, torch.zeros(()), torch.zeros(()), torch.zeros(())
                else:
                    mu = self.actor(batch.actor_obs[i])[:, ACTING]
                    logp = self.log_prob(mu, batch.actions[i])
                    ratio = torch.exp(logp - batch.old_logp[i])
                    a = adv[i]
                    surr = -torch.min(ratio * a, torch.clamp(ratio, 1 - c.clip, 1 + c.clip) * a).mean()
                    ent = (self.log_std + 0.5 * math.log(2 * math.pi * math.e)).sum()
                    loss = surr + float(c.value_coef) * v_loss - float(c.entropy_coef) * ent
                    with torch.no_grad():  # KL of diagonal Gaussians with one shared std (old std = current)
                        var = self.log_std.exp() ** 2
                        kl = (((mu - batch.old_mu[i]) ** 2) / (2 * var)).sum(-1).mean()
                for opt in self.optimizers:
                    opt.zero_grad()
                loss.backward()
                for group in self.clip_groups:
                    torch.nn.utils.clip_grad_norm_(group, float(c.max_grad_norm))
                if critic_only:
                    self.actor.zero_grad(set_to_none=True)
                    self.log_std.grad = None
                for opt in self.optimizers:
                    opt.step()
                self.apply_noise_floor()
                if not critic_only:
                    self._adapt_lr(float(kl))
                stats["surrogate"] += float(surr.detach())
                stats["value_loss"] += float(v_loss.detach())
                stats["kl"] += float(kl)
                stats["entropy"] += float(ent.detach())
                count += 1
        out = {k: v / max(count, 1) for k, v in stats.items()}
        out["learning_rate"] = self.lr
        return out

    def _adapt_lr(self, kl: float) -> None:
        lo, hi = (float(v) for v in self.cfg.lr_bounds)
        target = float(self.cfg.desired_kl)
        if kl > 2.0 * target:
            self.lr = max(lo, self.lr / 1.5)
        elif 0.0 < kl < 0.5 * target:
            self.lr = min(hi, self.lr * 1.5)
        for g in self.optimizer.param_groups:
            g["lr"] = self.lr
