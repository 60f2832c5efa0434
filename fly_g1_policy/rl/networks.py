"""R1's actor (the pretrained walker's MLP with zero-initialised height-scan columns), critic, and export.

Actor, as in the walker's ONNX graph: x[:100] normalised by the walker's fixed mean and std, concatenated
with the height scan x[100:], then Linear-LayerNorm-SiLU (512, 256, 128), Linear (29), tanh, times the
walker's per-joint action scale plus bias. With the new columns at zero the warm-started actor reproduces
the walker exactly (a test checks this). The exploration noise is a state-independent Gaussian on the 15
acting (leg+waist) outputs; the 14 arm outputs are ignored by the action map (arms held).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

WALKER_INPUTS = 100


def _walker_arrays(path: Path) -> dict[str, np.ndarray]:
    import onnx
    from onnx import numpy_helper

    model = onnx.load(str(path))
    arrays = {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}
    std = [k for k in arrays if k.startswith("onnx::Div")]
    if len(std) != 1 or "obs_normalizer._mean" not in arrays:
        raise ValueError(f"{path}: not the expected walker graph (normaliser mean/std not found)")
    arrays["obs_normalizer._std"] = arrays[std[0]]
    return arrays


def _tensor(arr: np.ndarray) -> torch.Tensor:
    return torch.tensor(np.array(arr, dtype=np.float32))


class WalkerActor(nn.Module):
    """(B, 100 + n_scan) -> (B, 29) mean raw action."""

    def __init__(self, n_scan: int, hidden: tuple[int, ...] = (512, 256, 128), n_out: int = 29) -> None:
        super().__init__()
        self.n_scan = int(n_scan)
        self.register_buffer("obs_mean", torch.zeros(WALKER_INPUTS))
        self.register_buffer("obs_std", torch.ones(WALKER_INPUTS))
        self.register_buffer("action_scale", torch.ones(n_out))
        self.register_buffer("action_bias", torch.zeros(n_out))
        layers: list[nn.Module] = []
        width = WALKER_INPUTS + self.n_scan
        for h in hidden:
            layers += [nn.Linear(width, h), nn.LayerNorm(h, eps=1e-5), nn.SiLU()]
            width = h
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(width, n_out)

    def normalised(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 100 + n_scan) -> (B, 100 + n_scan): walker entries normalised, height scan as it is."""
        w = (x[:, :WALKER_INPUTS] - self.obs_mean) / self.obs_std
        return torch.cat([w, x[:, WALKER_INPUTS:]], dim=1)

    def from_normalised(self, u: torch.Tensor) -> torch.Tensor:
        """(B, 100 + n_scan) :meth:`normalised` inputs -> (B, 29) mean raw action."""
        return torch.tanh(self.head(self.body(u))) * self.action_scale + self.action_bias

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.from_normalised(self.normalised(x))

    @classmethod
    def from_walker(cls, path: Path, n_scan: int) -> WalkerActor:
        """The pretrained walker's weights, with zero weights for the ``n_scan`` new inputs."""
        a = _walker_arrays(path)
        actor = cls(n_scan)
        linears = [m for m in actor.body if isinstance(m, nn.Linear)]
        norms = [m for m in actor.body if isinstance(m, nn.LayerNorm)]
        names = [
            ("actor.net.0", "actor.net.1"),
            ("actor.net.3", "actor.net.4"),
            ("actor.net.6", "actor.net.7"),
        ]
        with torch.no_grad():
            actor.obs_mean.copy_(_tensor(a["obs_normalizer._mean"].reshape(-1)))
            actor.obs_std.copy_(_tensor(a["obs_normalizer._std"].reshape(-1)))
            actor.action_scale.copy_(_tensor(a["actor.action_scale"]))
            actor.action_bias.copy_(_tensor(a["actor.action_bias"]))
            for k, ((lin, ln), lin_m, ln_m) in enumerate(zip(names, linears, norms, strict=True)):
                w = _tensor(a[f"{lin}.weight"])
                if k == 0:
                    lin_m.weight.zero_()
                    lin_m.weight[:, :WALKER_INPUTS] = w
                else:
                    lin_m.weight.copy_(w)
                lin_m.bias.copy_(_tensor(a[f"{lin}.bias"]))
                ln_m.weight.copy_(_tensor(a[f"{ln}.weight"]))
                ln_m.bias.copy_(_tensor(a[f"{ln}.bias"]))
            actor.head.weight.copy_(_tensor(a["actor.fc_mu.0.weight"]))
            actor.head.bias.copy_(_tensor(a["actor.fc_mu.0.bias"]))
        return actor


class Critic(nn.Module):
    """(B, n_in) -> (B,) value; n_in = actor inputs + privileged extras. Walker entries are normalised with
    the actor's fixed statistics."""

    def __init__(self, n_in: int, obs_mean: torch.Tensor, obs_std: torch.Tensor, hidden=(512, 256, 128)):
        super().__init__()
        self.register_buffer("obs_mean", obs_mean.clone())
        self.register_buffer("obs_std", obs_std.clone())
        layers: list[nn.Module] = []
        width = n_in
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ELU()]
            width = h
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        w = (x[:, :WALKER_INPUTS] - self.obs_mean) / self.obs_std
        return self.net(torch.cat([w, x[:, WALKER_INPUTS:]], dim=1)).squeeze(-1)


def export_onnx(actor: nn.Module, path: Path, metadata: dict[str, str], names: tuple[str, str]) -> None:
    """Write the deterministic actor (a :class:`WalkerActor` or anything with its ``n_scan`` and call, e.g.
    :class:`fly_g1_policy.rl.residual.ResidualActor`) to ONNX (input ``names[0]`` [1, n], output
    ``names[1]`` [1, 29])."""
    import onnx

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.onnx")
    dummy = torch.zeros(1, WALKER_INPUTS + actor.n_scan)
    actor = actor.eval()
    with warnings.catch_warnings():  # the TorchScript exporter is deprecated but exact for this MLP
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(
            actor, (dummy,), str(tmp), input_names=[names[0]], output_names=[names[1]], dynamo=False
        )
    model = onnx.load(str(tmp))
    for key, value in metadata.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.save(model, str(tmp))
    tmp.replace(path)
