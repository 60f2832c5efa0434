"""The counterfactual probe of the study (paper eq. 5), independent of ROS.

At a recorded input state ``xi = (p, d, beta, h)`` each substitution I of
:data:`fly_g1_policy.intervention.KINDS` is evaluated as one counterfactual call, and its action sensitivity

    Delta_I = || pi(I(xi)) - pi(xi) ||_inf      (raw action a, 15 components)

is returned. Every call goes through :meth:`TGraph.counterfactual`, so the carried state (h, beta), the
queued substitutions and the call counter of the live rollout are untouched. The headless study uses the
same function for its 1,512 probe calls (6 kinds at 252 recorded states).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fly_g1_policy.intervention import KINDS, substitution
from fly_g1_policy.t_graph import TGraph


@dataclass(frozen=True)
class ProbeInputs:
    """A recorded input state: p (82,), depth (36, 32) normalised, beta (256,), h (n,); float32."""

    p: np.ndarray
    depth: np.ndarray
    beta: np.ndarray
    h: np.ndarray

    @classmethod
    def last_call(cls, tgraph: TGraph) -> ProbeInputs:
        """The inputs the latest :meth:`TGraph.step` actually used (interventions included).

        Raises ValueError when there was no call since construction or the last reset.
        """
        last = tgraph.last_inputs
        if last is None:
            raise ValueError("no policy call since the last reset: nothing recorded to probe")
        return cls(*(np.array(last[k], np.float32).reshape(-1) for k in ("p", "depth", "beta", "h")))


def probe(tgraph: TGraph, xi: ProbeInputs, depth_value: float) -> dict[str, float]:
    """Delta per substitution kind (dict in :data:`KINDS` order) at ``xi``; leaves ``tgraph`` unchanged.

    Args:
        tgraph: the controller whose parameters define pi.
        xi: the recorded input state.
        depth_value: magnitude of the depth substitutions (normalised units; the study uses 0.5).
    """
    shapes = {k: tuple(v) for k, v in tgraph.checkpoint.input_shapes.items()}
    base = {"p": xi.p, "depth": xi.depth, "beta": xi.beta, "h": xi.h}
    a0 = tgraph.counterfactual(**base).a
    deltas = {}
    for kind in KINDS:
        inputs = dict(base)
        inputs.update(substitution(kind, shapes, depth_value))
        a = tgraph.counterfactual(**inputs).a
        deltas[kind] = float(np.max(np.abs(a.astype(np.float64) - a0.astype(np.float64))))
    return deltas
