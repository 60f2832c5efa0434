"""Stored R1 configs in the layout before reward terms carried their parameters, and back.

That layout had ``rewards: {term: weight}`` with the term parameters elsewhere: ``tracking_sigma`` (the
three tracking terms), ``heading_sigma`` (``heading``), ``feet.rise_min`` and ``feet.margin``
(``riser_clearance``) and ``feet.swing_target`` (``swing_clearance``). Checkpoints (state.pt digests,
exported provenance such as models/r1_base.onnx's) store configs in it; :func:`upgrade` reads them in the
current layout and :func:`downgrade` gives a current config's digest in the old one, so those runs still
resume and continue.
"""

from __future__ import annotations

import copy
from typing import Any

TRACKING_TERMS = ("tracking_lin_vel", "tracking_lin_vel_start", "tracking_yaw_rate")
FEET_PARAMS = {
    "riser_clearance": {"rise_min": "rise_min", "margin": "margin"},
    "swing_clearance": {"target": "swing_target"},
}
"""Per foot term, its parameter -> the key of the old ``feet`` section."""
HEADING_SIGMA_DEFAULT = 1.0
"""rad: what the old layout used for ``heading`` without ``heading_sigma``."""
SWING_TARGET_DEFAULT = 0.05
"""m: what the old layout used for ``swing_clearance`` without ``feet.swing_target``."""


def is_legacy(cfg: dict[str, Any]) -> bool:
    """Whether a stored R1 config mapping has the old layout (a bare weight per reward term)."""
    return any(not isinstance(v, dict) for v in (cfg.get("rewards") or {}).values())


def upgrade(cfg: dict[str, Any]) -> dict[str, Any]:
    """A stored R1 config mapping in the current layout (a copy; one already in it is returned as is)."""
    if not is_legacy(cfg):
        return cfg
    out = {k: copy.deepcopy(v) for k, v in cfg.items() if k not in ("tracking_sigma", "heading_sigma")}
    old_feet = dict(cfg.get("feet") or {})
    rewards = {}
    for name, weight in cfg["rewards"].items():
        term: dict[str, Any] = {"weight": weight}
        if name in TRACKING_TERMS:
            term["params"] = {"sigma": cfg["tracking_sigma"]}
        elif name == "heading":
            term["params"] = {"sigma": cfg.get("heading_sigma", HEADING_SIGMA_DEFAULT)}
        elif name in FEET_PARAMS:
            defaults = {"swing_target": SWING_TARGET_DEFAULT}
            term["params"] = {p: old_feet.get(k, defaults.get(k)) for p, k in FEET_PARAMS[name].items()}
        rewards[name] = term
    out["rewards"] = rewards
    if "feet" in cfg:
        moved = {k for keys in FEET_PARAMS.values() for k in keys.values()}
        out["feet"] = {k: v for k, v in old_feet.items() if k not in moved}
    return out


def downgrade(cfg: dict[str, Any]) -> dict[str, Any] | None:
    """A current R1 config mapping in the old layout, or None where the old one cannot say it (tracking
    terms with different sigmas)."""
    rewards = cfg.get("rewards") or {}
    sigmas = {rewards[n].get("params", {}).get("sigma") for n in TRACKING_TERMS if n in rewards}
    if len(sigmas) > 1:
        return None
    out = {k: copy.deepcopy(v) for k, v in cfg.items() if k != "rewards"}
    out["rewards"] = {n: t["weight"] for n, t in rewards.items()}
    if sigmas:
        out["tracking_sigma"] = sigmas.pop()
    if "heading" in rewards:
        out["heading_sigma"] = rewards["heading"]["params"]["sigma"]
    for name, keys in FEET_PARAMS.items():
        if name in rewards:
            out.setdefault("feet", {})
            for p, k in keys.items():
                out["feet"][k] = rewards[name]["params"][p]
    return out
