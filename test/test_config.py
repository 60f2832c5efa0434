"""Config variants: ``base: <name>`` plus the differences resolves over the base file."""

from __future__ import annotations

from pathlib import Path

import pytest

from fly_g1_sim import config
from fly_g1_sim.config import ConfigError, load_config, merge_config


def test_merge_lays_mappings_over_key_by_key_and_replaces_the_rest() -> None:
    base = {"a": {"x": 1, "y": [1, 2]}, "b": 2}
    assert merge_config(base, {"a": {"y": [3]}, "c": 4}) == {"a": {"x": 1, "y": [3]}, "b": 2, "c": 4}
    assert base == {"a": {"x": 1, "y": [1, 2]}, "b": 2}  # the base is not changed


def test_the_stairs_variant_changes_only_what_it_lists() -> None:
    rl, stairs = load_config("rl"), load_config("rl_stairs")
    assert "base" not in stairs
    assert stairs["episode"] == rl["episode"] and stairs["ppo"]["gamma"] == rl["ppo"]["gamma"]
    assert stairs["rewards"]["tracking_lin_vel_start"] == rl["rewards"]["tracking_lin_vel_start"]
    assert stairs["curriculum"]["window"] == rl["curriculum"]["window"]
    assert "weights" in stairs["curriculum"] and "weights" not in rl["curriculum"]


def _dir(tmp_path: Path, files: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> None:
    for name, text in files.items():
        (tmp_path / f"{name}.yaml").write_text(text)
    monkeypatch.setenv("FLY_G1_CONFIG_DIR", str(tmp_path))
    config._load_cached.cache_clear()


def test_a_cycle_of_bases_is_a_config_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _dir(tmp_path, {"a": "base: b\nx: 1\n", "b": "base: a\ny: 2\n"}, monkeypatch)
    with pytest.raises(ConfigError, match="cycle"):
        load_config("a")


def test_a_missing_base_names_the_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _dir(tmp_path, {"a": "base: nowhere\nx: 1\n"}, monkeypatch)
    with pytest.raises(ConfigError, match="nowhere"):
        load_config("a")
