"""Every config file loads into its schema, and an unknown or a missing key names the file and key path."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Any

import pytest
import yaml

import fly_g1_policy  # noqa: F401  (imported: registers the schemas of its config files)
import fly_g1_study  # noqa: F401  (the same)
from fly_g1_sim import config, typed_config
from fly_g1_sim.config import ConfigError, load_config

NAMES = sorted(p.stem for p in (Path(__file__).resolve().parent.parent / "config").glob("*.yaml"))


def _required_path(schema: type, data: dict[str, Any]) -> list[str]:
    """Key path of the deepest required key along the first required keys of ``data``."""
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        key = f.metadata.get("key", f.name)
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        if not required or key not in data:
            continue
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp) and isinstance(data[key], dict):
            return [key, *_required_path(tp, data[key])]
        return [key]
    raise AssertionError(f"{schema.__name__} has no required key")


def _deepest_required(name: str) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
    """(the file's merged mapping, the key path of its deepest required key, the mapping holding it)."""
    data = load_config(name)
    path = _required_path(typed_config.schema_for(name), data)
    section = data
    for key in path[:-1]:
        section = section[key]
    return data, path, section


def _write(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str, data: dict[str, Any]) -> None:
    src = Path(__file__).resolve().parent.parent / "config"
    for p in src.glob("*.yaml"):
        (tmp_path / p.name).write_text(p.read_text())
    (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    monkeypatch.setenv("FLY_G1_CONFIG_DIR", str(tmp_path))
    config._load_cached.cache_clear()


@pytest.fixture(autouse=True)
def _fresh_cache() -> typing.Iterator[None]:
    config._load_cached.cache_clear()
    yield
    config._load_cached.cache_clear()


def test_every_config_file_has_exactly_one_schema() -> None:
    assert sorted(typed_config.schemas()) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_every_shipped_config_loads_and_round_trips(name: str) -> None:
    cfg = typed_config.load(name)
    assert isinstance(cfg, typed_config.schema_for(name))
    assert typed_config.to_dict(cfg) == load_config(name)  # what runs store is the merged file


@pytest.mark.parametrize("name", NAMES)
def test_an_unknown_key_names_the_file_and_key(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    data, path, section = _deepest_required(name)
    section["zz_unknown"] = 1
    _write(tmp_path, monkeypatch, name, data)
    dotted = ".".join([*path[:-1], "zz_unknown"])
    with pytest.raises(ConfigError, match=rf"{name}\.yaml: unknown key '{dotted}'"):
        typed_config.load(name)


@pytest.mark.parametrize("name", NAMES)
def test_a_missing_key_names_the_file_and_key(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    data, path, section = _deepest_required(name)
    del section[path[-1]]
    _write(tmp_path, monkeypatch, name, data)
    with pytest.raises(ConfigError, match=rf"{name}\.yaml: missing key '{'.'.join(path)}'"):
        typed_config.load(name)


def test_a_variant_is_validated_after_the_merge(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _write(tmp_path, monkeypatch, "rl_stairs", {"base": "rl", "ppo": {"learnin_rate": 1.0e-4}})
    with pytest.raises(ConfigError, match=r"rl_stairs\.yaml: unknown key 'ppo\.learnin_rate'"):
        typed_config.load("rl_stairs")


def test_errors_name_the_file_relative_to_the_checkout() -> None:
    data = load_config("rl")
    data["ppo"]["learnin_rate"] = 1.0
    with pytest.raises(ConfigError, match=r"^config/rl\.yaml: unknown key 'ppo\.learnin_rate'$"):
        typed_config.build(typed_config.schema_for("rl"), data, "config/rl.yaml")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"seed": "zero"}, "'seed' must be int"),
        ({"seed": True}, "'seed' must be int"),
        ({"rewards": {"heading": {"weight": "big"}}}, "'rewards.heading.weight' must be float"),
        ({"episode": {"speed": 0.5}}, "'episode.speed' must be a list"),
        ({"curriculum": {"mode": "fast"}}, "'curriculum.mode' must be one of"),
        ({"physics": 3}, "'physics' must be a mapping"),
    ],
)
def test_basic_types_are_checked(change: dict[str, Any], message: str) -> None:
    data = config.merge_config(load_config("rl"), change)
    with pytest.raises(ConfigError, match=message):
        typed_config.build(typed_config.schema_for("rl"), data, "config/rl.yaml")


def test_a_path_loads_with_the_schema_it_is_given(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(load_config("rl_smoke")))
    cfg = typed_config.load(path, typed_config.schema_for("rl"))
    assert cfg.iterations == load_config("rl_smoke")["iterations"]


def test_a_variant_file_loads_with_its_bases_schema(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text("base: rl_smoke\niterations: 7\n")
    cfg = typed_config.load(path)
    assert isinstance(cfg, typed_config.schema_for("rl")) and cfg.iterations == 7
    path.write_text("base: rl_smoke\niterationz: 7\n")
    with pytest.raises(ConfigError, match=r"mine\.yaml: unknown key 'iterationz'"):
        typed_config.load(path)


def test_rules_across_fields_name_the_file() -> None:
    data = config.merge_config(load_config("train_smoke"), {"mixing": {"beta_end": 2.0}})
    with pytest.raises(ConfigError, match=r"train_smoke\.yaml: top level: mixing needs"):
        typed_config.build(typed_config.schema_for("train_smoke"), data, "config/train_smoke.yaml")


def test_replace_keeps_the_stored_mapping() -> None:
    cfg = typed_config.load("rl")
    physics = typed_config.replace(cfg.physics, timestep=0.001, substeps=20)
    changed = typed_config.replace(cfg, physics=physics)
    expect = config.merge_config(load_config("rl"), {"physics": {"timestep": 0.001, "substeps": 20}})
    assert typed_config.to_dict(changed) == expect
