"""One typed loader for every ``config/*.yaml``: a file (a variant resolved over its ``base``) becomes a
frozen dataclass instance of the file's schema.

Rules of a schema (a frozen dataclass):

* every field is one key; a field without a default is a required key, one with a default is optional;
* ``field(metadata={"key": "class"})`` names a key that is no Python identifier;
* supported types: ``bool``, ``int``, ``float`` (an int is accepted and kept as it is), ``str``, ``Any``,
  ``None``, ``Literal[...]``, unions (``X | None``), ``list[X]``, ``dict[str, X]`` and nested schemas;
* a schema may define ``check(self) -> None`` raising ``ValueError`` for rules across fields.

Unknown keys, missing keys and wrong types raise :class:`~fly_g1_sim.config.ConfigError` naming the file
and the dotted key path, e.g. ``config/rl.yaml: unknown key 'ppo.learnin_rate'``. Values are kept as the
YAML gave them (no int -> float conversion), so :func:`to_dict` of a loaded instance is the merged mapping
(what runs store and compare).

Which schema a file has is declared by the module that owns it, in a ``CONFIG_SCHEMAS`` mapping
(file name -> schema), registered with :func:`register_schemas`.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from fly_g1_sim.config import ConfigError, config_dir, load_config, repo_root, resolve_base

T = TypeVar("T")

_PRESENT = "_config_keys"
"""Instance attribute (not a field): the optional keys the source mapping held (see :func:`to_dict`)."""

_REGISTERED: dict[str, type] = {}
"""Config file name (without ``.yaml``) -> schema, from :func:`register_schemas`."""


def register_schemas(declared: dict[str, type]) -> None:
    """Add a package's ``CONFIG_SCHEMAS`` (config file name -> schema class) to the registry; a name
    declared by two schemas is an error. The simulation's own schemas are known from the start; the
    packages above it register theirs when they are imported (``fly_g1_policy``, ``fly_g1_study``), so this
    loader never imports them."""
    for name, cls in declared.items():
        if _REGISTERED.get(name, cls) is not cls:
            raise ConfigError(
                f"config '{name}' has two schemas: {_REGISTERED[name].__name__} and {cls.__name__}"
            )
        _REGISTERED[name] = cls


def schemas() -> dict[str, type]:
    """Config file name -> schema, of the simulation and of every package imported so far."""
    from fly_g1_sim.schemas import CONFIG_SCHEMAS

    register_schemas(CONFIG_SCHEMAS)
    return dict(_REGISTERED)


def schema_for(name: str) -> type:
    """The schema of ``config/<name>.yaml``."""
    try:
        return schemas()[name]
    except KeyError:
        raise ConfigError(
            f"config/{name}.yaml: no schema declares this file among the imported packages' "
            f"(see {__name__}.register_schemas)"
        ) from None


def display_path(path: Path) -> str:
    """``path`` relative to the checkout when it lies inside it (``config/rl.yaml``), else as given."""
    try:
        return str(path.resolve().relative_to(repo_root()))
    except ValueError:
        return str(path)


def read_mapping(name_or_path: str | Path) -> tuple[dict[str, Any], str, str | None]:
    """(merged mapping, file shown in errors, the config name whose schema applies) of a config name
    (``config/<name>.yaml``) or a YAML file path; a variant is resolved over its ``base``. For a path the
    name is its ``base`` (a variant of a config file) or its file name without ``.yaml``."""
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")):
        path = Path(text)
        if not path.is_file():
            raise ConfigError(f"config file not found: {path}")
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except yaml.YAMLError as exc:
            raise ConfigError(f"config file {path} is not valid YAML: {exc}") from exc
        if not isinstance(data, dict):
            raise ConfigError(f"config file {path} must hold a mapping at top level")
        name = data.get("base") if isinstance(data.get("base"), str) else path.stem
        return resolve_base(data, str(path)), display_path(path), name
    return load_config(text), display_path(config_dir() / f"{text}.yaml"), text


def load(name_or_path: str | Path, schema: type[T] | None = None) -> T:
    """Load a config by name (``config/<name>.yaml``) or YAML path into an instance of ``schema`` (default:
    the schema of the config it names or, for a path, of its ``base``). Raises ConfigError naming the file
    and key path."""
    data, origin, name = read_mapping(name_or_path)
    return build(schema if schema is not None else schema_for(name), data, origin)


def build(schema: type[T], data: Any, origin: str, prefix: str = "") -> T:
    """An instance of ``schema`` from ``data`` (a mapping); ``origin`` and ``prefix`` name the file and
    the key path in errors."""
    where = prefix or "top level"
    if not isinstance(data, dict):
        raise ConfigError(f"{origin}: '{where}' must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(schema)
    fields = {f.metadata.get("key", f.name): f for f in dataclasses.fields(schema)}
    unknown = [k for k in data if k not in fields]
    if unknown:
        raise ConfigError(f"{origin}: unknown key '{_join(prefix, str(unknown[0]))}'")
    kwargs, present = {}, set()
    for key, f in fields.items():
        if key not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{origin}: missing key '{_join(prefix, key)}'")
            continue
        present.add(f.name)
        kwargs[f.name] = _convert(hints[f.name], data[key], origin, _join(prefix, key))
    inst = schema(**kwargs)
    object.__setattr__(inst, _PRESENT, frozenset(present))
    check = getattr(inst, "check", None)
    if check is not None:
        try:
            check()
        except ValueError as exc:
            raise ConfigError(f"{origin}: {where}: {exc}") from None
    return inst


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _convert(tp: Any, value: Any, origin: str, path: str) -> Any:
    if tp is Any:
        return value
    if dataclasses.is_dataclass(tp):
        return build(tp, value, origin, path)
    kind = typing.get_origin(tp)
    args = typing.get_args(tp)
    if kind is typing.Union or kind is types.UnionType:
        errors = []
        for arg in args:
            try:
                return _convert(arg, value, origin, path)
            except ConfigError as exc:
                errors.append(exc)
        if any(dataclasses.is_dataclass(a) for a in args) and isinstance(value, dict):
            raise errors[[dataclasses.is_dataclass(a) for a in args].index(True)]
        raise ConfigError(f"{origin}: '{path}' must be {_type_name(tp)}, got {value!r}")
    if kind is typing.Literal:
        if value not in args:
            raise ConfigError(f"{origin}: '{path}' must be one of {list(args)}, got {value!r}")
        return value
    if kind is list:
        if not isinstance(value, list):
            raise ConfigError(f"{origin}: '{path}' must be a list, got {value!r}")
        (item,) = args or (Any,)
        return [_convert(item, v, origin, f"{path}[{i}]") for i, v in enumerate(value)]
    if kind is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{origin}: '{path}' must be a mapping, got {value!r}")
        key_tp, item = args or (Any, Any)
        return {
            _convert(key_tp, k, origin, f"{path} key"): _convert(item, v, origin, _join(path, str(k)))
            for k, v in value.items()
        }
    if tp is type(None) or tp is None:
        if value is not None:
            raise ConfigError(f"{origin}: '{path}' must be null, got {value!r}")
        return None
    if tp is bool:
        ok = isinstance(value, bool)
    elif tp is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif tp is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
    elif tp is str:
        ok = isinstance(value, str)
    else:
        raise ConfigError(f"{origin}: '{path}': the schema uses an unsupported type {tp!r}")
    if not ok:
        raise ConfigError(f"{origin}: '{path}' must be {_type_name(tp)}, got {value!r}")
    return value


def to_dict(inst: Any) -> Any:
    """The plain mapping of a loaded config (what runs store and compare): required keys always, an
    optional key when the source held it or its value differs from the default. Non-dataclass values are
    returned as they are (lists and mappings copied)."""
    if dataclasses.is_dataclass(inst) and not isinstance(inst, type):
        present = getattr(inst, _PRESENT, frozenset())
        out = {}
        for f in dataclasses.fields(inst):
            value = getattr(inst, f.name)
            if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING:
                default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
                if f.name not in present and value == default:
                    continue
            out[f.metadata.get("key", f.name)] = to_dict(value)
        return out
    if isinstance(inst, list):
        return [to_dict(v) for v in inst]
    if isinstance(inst, dict):
        return {k: to_dict(v) for k, v in inst.items()}
    return inst


def replace(inst: T, **changes: Any) -> T:
    """:func:`dataclasses.replace` that keeps the record of which optional keys the source held."""
    out = dataclasses.replace(inst, **changes)
    object.__setattr__(out, _PRESENT, getattr(inst, _PRESENT, frozenset()) | frozenset(changes))
    return out
