"""R1 configs stored before reward terms carried their parameters still resume and continue."""

from __future__ import annotations

import json

import onnx
import pytest

from fly_g1_policy.rl import legacy
from fly_g1_policy.rl.run import _config_changes
from fly_g1_sim.config import load_config


def _shipped_config() -> dict:
    """The config stored by the frozen base of the shipped R1 (exported in the old layout)."""
    meta = {p.key: p.value for p in onnx.load("models/r1_base.onnx").metadata_props}
    return json.loads(meta["provenance"])["config"]


def test_the_shipped_checkpoints_config_reads_as_rl_yaml() -> None:
    old = _shipped_config()
    assert legacy.is_legacy(old)
    assert _config_changes(legacy.upgrade(old), load_config("rl")) == []


def test_the_old_layout_round_trips() -> None:
    old = _shipped_config()
    assert legacy.downgrade(legacy.upgrade(old)) == old
    for name in ("rl", "rl_smoke", "rl_stairs"):
        cfg = load_config(name)
        assert legacy.upgrade(legacy.downgrade(cfg)) == cfg, name


def test_tracking_terms_with_different_sigmas_have_no_old_layout() -> None:
    cfg = load_config("rl_smoke")
    cfg["rewards"]["tracking_yaw_rate"]["params"]["sigma"] = 0.1
    assert legacy.downgrade(cfg) is None


def test_a_state_saved_in_the_old_layout_resumes(tmp_path) -> None:
    from fly_g1_policy.rl.run import RLError, RLTrainer
    from fly_g1_policy.train.settings import config_digest

    first = RLTrainer("rl_smoke", tmp_path / "run")
    old = legacy.downgrade(first.cfg_dict)
    first.digest = config_digest({k: v for k, v in old.items() if k != "iterations"})
    first.save()  # the state.pt of a run started before the reward terms carried their parameters
    assert RLTrainer("rl_smoke", tmp_path / "run").resumed
    first.digest = "0" * 64
    first.save()
    with pytest.raises(RLError, match="another config"):
        RLTrainer("rl_smoke", tmp_path / "run")
