"""TGraph: the deployed controller around the ONNX checkpoint, carrying h and beta between policy calls.

Independent of the simulator. Intervention hooks (paper, "State and input interventions"):
    * ``reset_state_every_call``: h = 0 before every call (beta is carried as usual);
    * one-call substitutions of p, depth, beta or h, passed to :meth:`TGraph.step` or queued with
      :meth:`TGraph.substitute` and consumed by the next call;
    * :meth:`TGraph.counterfactual`: a probe call that leaves the carried state untouched;
    * ``last_inputs``: the inputs (p, depth, beta, h) the latest call used (the probe's recorded state).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fly_g1_policy.checkpoint import OUTPUTS, Checkpoint, load_checkpoint


@dataclass
class CallResult:
    """Outputs of one call (float32): a (15,), z (128,), beta_next (256,), h_next (n,)."""

    a: np.ndarray
    z: np.ndarray
    beta_next: np.ndarray
    h_next: np.ndarray


class TGraph:
    """Stateful T_graph controller (float32 ONNX Runtime, one thread).

    Args:
        checkpoint: path to the ONNX file or a loaded :class:`Checkpoint`.
        reset_state_every_call: if true, h is set to 0 before every call (the study's reset intervention).
    """

    def __init__(self, checkpoint: str | Path | Checkpoint, reset_state_every_call: bool = False) -> None:
        self.checkpoint = checkpoint if isinstance(checkpoint, Checkpoint) else load_checkpoint(checkpoint)
        self.reset_state_every_call = bool(reset_state_every_call)
        shapes = self.checkpoint.input_shapes
        self._shapes = {k: tuple(v) for k, v in shapes.items()}
        self._run = self.checkpoint.session.run
        self._outputs = list(OUTPUTS)
        self._zero_depth = np.zeros(self._shapes["depth"], np.float32)
        self._pending: dict[str, np.ndarray] = {}
        self.n_calls = 0
        self.last_inputs: dict[str, np.ndarray] | None = None
        self.reset()

    @property
    def metadata(self) -> dict:
        """Parsed checkpoint metadata."""
        return self.checkpoint.metadata

    @property
    def h(self) -> np.ndarray:
        """Carried core state (n,), float32 (a copy)."""
        return self._h[0].copy()

    @property
    def beta(self) -> np.ndarray:
        """Carried upstream state (256,), float32 (a copy)."""
        return self._beta[0].copy()

    def reset(self) -> None:
        """Zero h and beta and drop pending substitutions (start of an episode)."""
        self._h = np.zeros(self._shapes["h"], np.float32)
        self._beta = np.zeros(self._shapes["beta"], np.float32)
        self._pending.clear()
        self.n_calls = 0
        self.last_inputs = None

    def substitute(
        self,
        *,
        p: np.ndarray | None = None,
        depth: np.ndarray | None = None,
        beta: np.ndarray | None = None,
        h: np.ndarray | None = None,
    ) -> None:
        """Queue one-call substitutions: the next :meth:`step` uses them instead of its inputs.

        Shapes: p (82,), depth (36, 32), beta (256,), h (n,).
        """
        for name, value in (("p", p), ("depth", depth), ("beta", beta), ("h", h)):
            if value is not None:
                self._pending[name] = self._as_input(name, value)

    @property
    def pending(self) -> tuple[str, ...]:
        """Names of the queued substitutions."""
        return tuple(self._pending)

    def _as_input(self, name: str, value: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(value, dtype=np.float32).reshape(self._shapes[name])

    def _call(self, p: np.ndarray, depth: np.ndarray, beta: np.ndarray, h: np.ndarray) -> list[np.ndarray]:
        return self._run(self._outputs, {"p": p, "depth": depth, "beta": beta, "h": h})

    def step(
        self,
        p: np.ndarray,
        depth: np.ndarray | None = None,
        *,
        substitute: dict[str, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One policy call: advance (h, beta) and return the raw action a (15,) and bottleneck z (128,).

        Args:
            p: body-and-command vector (82,), already scaled (supplement eq. obs-scale).
            depth: normalised depth (36, 32); None = the normalised-zero array.
            substitute: one-call substitutions for this call (keys p, depth, beta, h), applied over any
                queued with :meth:`substitute`.
        """
        if substitute:
            self.substitute(**substitute)
        sub = self._pending
        pin = sub.pop("p") if "p" in sub else self._as_input("p", p)
        if "depth" in sub:
            din = sub.pop("depth")
        else:
            din = self._zero_depth if depth is None else self._as_input("depth", depth)
        bin_ = sub.pop("beta") if "beta" in sub else self._beta
        if "h" in sub:
            hin = sub.pop("h")
        elif self.reset_state_every_call:
            hin = np.zeros_like(self._h)
        else:
            hin = self._h
        a, beta_next, h_next, z = self._call(pin, din, bin_, hin)
        self.last_inputs = {"p": pin, "depth": din, "beta": bin_, "h": hin}  # read-only references
        self._beta, self._h = beta_next, h_next
        self.n_calls += 1
        return a[0], z[0]

    def counterfactual(
        self,
        p: np.ndarray,
        depth: np.ndarray | None = None,
        beta: np.ndarray | None = None,
        h: np.ndarray | None = None,
    ) -> CallResult:
        """A probe call on the given inputs (None: the carried beta / h, zero depth) without changing state.

        Pending substitutions and the reset hook are not applied.
        """
        din = self._zero_depth if depth is None else self._as_input("depth", depth)
        bin_ = self._beta if beta is None else self._as_input("beta", beta)
        hin = self._h if h is None else self._as_input("h", h)
        a, beta_next, h_next, z = self._call(self._as_input("p", p), din, bin_, hin)
        return CallResult(a=a[0], z=z[0], beta_next=beta_next[0], h_next=h_next[0])
