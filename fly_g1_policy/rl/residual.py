"""A small residual policy on a frozen R1 actor (the RL config's optional ``residual:`` section).

:class:`ResidualActor`, (B, 100 + n_scan) -> (B, 29) mean raw action:

    base(x) + P (g(x) * scale * tanh(mlp(u)))

``base``: a :class:`~fly_g1_policy.rl.networks.WalkerActor` holding R1's weights, without gradients;
``u``: the base's own normalised inputs (walker entries by its fixed mean and std, height scan as it is);
``mlp``: Linear + activation per ``hidden`` width, then Linear(15), that last layer zero-initialised, so the
actor starts as the base exactly; ``scale``: the bound of the residual in raw action units (targets move by
0.25 x scale rad at most); ``P``: places the 15 outputs on the acting (leg + waist) indices
:data:`fly_g1_policy.rl.ppo.ACTING`; the 14 arm outputs stay the base's.

Gate ``g`` (``residual.gate``; without it g = 1): a fixed function of the height scan,
clip((s - step_low) / (step_high - step_low), 0, 1), where s (m) is the largest ground-height difference
between scan points adjacent along x (0.1 m apart) on the rows at x >= :data:`GATE_X_MIN` (with
``rises_only``, the largest rise along +x: descending stairs then keep the base's action). It is fixed,
not learned, because its job is a guarantee: where the scan sees no riser the actor's output is R1's,
bit for bit, whatever the residual has learned, so training on stairs cannot change R1 on flat ground,
slopes (10 deg: 1.8 cm per 0.1 m) or rough ground (bumps of at most 6 cm) when step_low is above those.
A learned gate would add nothing the MLP cannot learn itself and would give no such guarantee. Adjacent
points 0.1 m apart straddle at most one riser of a 0.30 m tread whatever the heading, so a stair's full
rise is seen while the robot is on the stairs.

Blind (``residual.blind``): base and residual see flat ground in place of the height scan (every scan
entry 0: ground the scan's ``offset`` below the pelvis), so the actor's output is a function of the
walker's 100 inputs alone (the 82-dim body-and-command entries, the previous arm actions and the gait
clock): a teacher whose actor sees nothing a blind student cannot, with the input layout of R1 (the
critic keeps the scan). A blind residual has no gate (a gate reads the scan).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from fly_g1_policy.height_scan import HeightScan
from fly_g1_policy.rl.networks import WALKER_INPUTS, WalkerActor
from fly_g1_policy.rl.ppo import ACTING
from fly_g1_policy.schemas import RLResidual
from fly_g1_sim.config import ConfigError

GATE_X_MIN = -0.3
"""m, yaw frame: the gate reads the scan rows from here (the trailing foot's riser) to the scan's front."""

ACTIVATIONS = {"elu": nn.ELU, "silu": nn.SiLU}


def _adjacent_pairs(points: np.ndarray, x_min: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices (a, b) of scan points with b the next point along x from a at the same y, for a at x >=
    ``x_min``; ``points`` (n_scan, 2) m in the yaw frame."""
    xs = np.unique(points[:, 0])
    index = {(float(x), float(y)): i for i, (x, y) in enumerate(points)}
    a, b = [], []
    for i, (x, y) in enumerate(points):
        k = int(np.searchsorted(xs, x))
        if x < x_min - 1e-9 or k + 1 >= len(xs):
            continue
        j = index.get((float(xs[k + 1]), float(y)))
        if j is not None:
            a.append(i)
            b.append(j)
    if not a:
        raise ConfigError(f"residual.gate: no adjacent height-scan points at x >= {x_min} m")
    return np.array(a), np.array(b)


class ResidualActor(nn.Module):
    """(B, 100 + n_scan) -> (B, 29): a frozen base actor plus a bounded, optionally gated residual on the
    15 acting outputs (module docstring)."""

    def __init__(
        self,
        base: WalkerActor,
        hidden: tuple[int, ...] = (128, 64),
        scale: float = 0.5,
        activation: str = "elu",
        gate: tuple[float, float] | None = None,
        scan: HeightScan | None = None,
        rises_only: bool = False,
        blind: bool = False,
    ) -> None:
        """``scale``: raw action units; ``gate``: (step_low, step_high) m, with ``scan`` the geometry of
        the base's height-scan inputs (needed only with a gate); ``rises_only``: the gate reads only
        ground that rises along +x (a riser ahead), so descending steps keep the base's action;
        ``blind``: the actor reads flat ground in place of the scan (no gate then)."""
        super().__init__()
        if blind and gate is not None:
            raise ConfigError("residual.blind: a blind residual has no gate (the gate reads the scan)")
        self.blind = bool(blind)
        if activation not in ACTIVATIONS:
            raise ConfigError(f"residual.activation must be one of {sorted(ACTIVATIONS)}, got {activation}")
        if not scale > 0.0:
            raise ConfigError(f"residual.scale must be > 0 (raw action units), got {scale}")
        self.base = base.requires_grad_(False)
        self.n_scan = base.n_scan
        self.scale = float(scale)
        layers: list[nn.Module] = []
        width = WALKER_INPUTS + self.n_scan
        for h in hidden:
            layers += [nn.Linear(width, int(h)), ACTIVATIONS[activation]()]
            width = int(h)
        last = nn.Linear(width, len(ACTING))
        nn.init.zeros_(last.weight)
        nn.init.zeros_(last.bias)
        self.mlp = nn.Sequential(*layers, last)
        place = torch.zeros(len(ACTING), base.head.out_features)
        place[torch.arange(len(ACTING)), ACTING] = 1.0
        self.register_buffer("place", place, persistent=False)
        self.gate_steps: tuple[float, float] | None = None
        if gate is not None:
            lo, hi = (float(v) for v in gate)
            if not 0.0 <= lo < hi:
                raise ConfigError(f"residual.gate needs 0 <= step_low < step_high (m), got {lo}, {hi}")
            if scan is None or scan.size != self.n_scan:
                raise ConfigError("residual.gate needs the height scan the base reads")
            a, b = _adjacent_pairs(scan.points, GATE_X_MIN)
            self.register_buffer("gate_a", torch.as_tensor(a + WALKER_INPUTS), persistent=False)
            self.register_buffer("gate_b", torch.as_tensor(b + WALKER_INPUTS), persistent=False)
            self.scan_scale = float(scan.scale)
            self.gate_steps = (lo, hi)
        self.rises_only = bool(rises_only)

    def gate(self, x: torch.Tensor) -> torch.Tensor:
        """(B,) in [0, 1]: the residual's weight from the height scan in ``x`` (1 without a gate)."""
        if self.gate_steps is None:
            return torch.ones(x.shape[0], dtype=x.dtype)
        lo, hi = self.gate_steps
        # scan entries are (pelvis_z - offset - ground) x scale: entry a minus the next one ahead is the rise
        diff = x[:, self.gate_a] - x[:, self.gate_b]
        step = (diff if self.rises_only else diff.abs()).amax(dim=1) / self.scan_scale
        return ((step - lo) / (hi - lo)).clamp(0.0, 1.0)

    def seen(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 100 + n_scan) the inputs the actor reads: ``x``, or blind, ``x`` with its scan entries 0."""
        if not self.blind:
            return x
        return torch.cat([x[:, :WALKER_INPUTS], torch.zeros_like(x[:, WALKER_INPUTS:])], dim=1)

    def residual(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 15) what is added to the base's acting outputs, raw action units."""
        x = self.seen(x)
        delta = torch.tanh(self.mlp(self.base.normalised(x))) * self.scale
        if self.gate_steps is not None:
            delta = delta * self.gate(x)[:, None]
        return delta

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.base(self.seen(x)) + self.residual(x) @ self.place


def build_actor(spec: RLResidual | None, scan: HeightScan, base: WalkerActor | None = None) -> nn.Module:
    """The actor an RL config's ``residual`` section ``spec`` asks for: ``base`` (an untrained
    :class:`WalkerActor` on ``scan`` when None) without one, else a :class:`ResidualActor` on it."""
    base = base if base is not None else WalkerActor(scan.size)
    if spec is None:
        return base
    gate = spec.gate
    return ResidualActor(
        base,
        hidden=tuple(int(h) for h in spec.hidden),
        scale=float(spec.scale),
        activation=str(spec.activation),
        gate=None if gate is None else (float(gate.step_low), float(gate.step_high)),
        scan=scan,
        rises_only=gate is not None and bool(gate.rises_only),
        blind=bool(spec.blind),
    )
