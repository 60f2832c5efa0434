"""ROS interface types from strings, YAML <-> message conversion (rosidl_runtime_py is not on PyPI).

Type strings follow ros2cli: ``pkg/msg/Name``, ``pkg/srv/Name`` or the short ``pkg/Name``.
"""

from __future__ import annotations

import array
import importlib
from typing import Any

import numpy as np
import yaml


class InterfaceError(ValueError):
    """A type string, field name or field value that cannot be used; the message says which."""


def resolve_type(type_str: str, kind: str = "msg") -> type:
    """Return the Python class for a ROS interface type string.

    Args:
        type_str: ``pkg/msg/Name``, ``pkg/srv/Name`` or ``pkg/Name`` (then ``kind`` decides).
        kind: ``msg`` or ``srv`` for the short form.
    """
    parts = type_str.strip().split("/")
    if len(parts) == 2:
        pkg, name = parts
    elif len(parts) == 3:
        pkg, kind, name = parts
    else:
        raise InterfaceError(f"malformed type '{type_str}' (expected pkg/{kind}/Name)")
    if kind not in ("msg", "srv", "action") or not pkg or not name:
        raise InterfaceError(f"malformed type '{type_str}' (expected pkg/{kind}/Name)")
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
    except ImportError:
        raise InterfaceError(f"unknown interface package '{pkg}' (type '{type_str}')") from None
    cls = getattr(module, name, None)
    if not isinstance(cls, type):
        raise InterfaceError(f"unknown type '{type_str}': package '{pkg}' has no {kind} '{name}'")
    return cls


def type_string(cls_or_msg: Any) -> str:
    """``pkg/msg/Name`` of a message (or service) class or instance."""
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    pkg, kind = cls.__module__.split(".")[:2]
    return f"{pkg}/{kind}/{cls.__name__}"


def _is_message(value: Any) -> bool:
    return hasattr(value, "get_fields_and_field_types")


def _element_class(msg: Any, field: str) -> type | None:
    """For a sequence-of-messages field, the element class; else None."""
    slot_types = dict(zip(msg.get_fields_and_field_types().keys(), msg.SLOT_TYPES, strict=True))
    slot = slot_types[field]
    value_type = getattr(slot, "value_type", None)
    if value_type is not None and hasattr(value_type, "namespaces"):
        module = importlib.import_module(".".join(value_type.namespaces))
        return getattr(module, value_type.name)
    return None


def set_fields(msg: Any, values: dict[str, Any] | None, path: str = "") -> Any:
    """Fill ``msg`` in place from a mapping (as parsed from YAML); returns ``msg``.

    Raises InterfaceError naming the field for unknown fields or values of the wrong type.
    """
    if values is None:
        return msg
    if not isinstance(values, dict):
        raise InterfaceError(f"expected a mapping for '{path or type(msg).__name__}', got {values!r}")
    fields = msg.get_fields_and_field_types()
    for key, value in values.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            raise InterfaceError(f"unknown field '{where}' (fields: {', '.join(fields)})")
        current = getattr(msg, key)
        try:
            if _is_message(current):
                set_fields(current, value, where)
                continue
            element_cls = _element_class(msg, key)
            if element_cls is not None:
                if not isinstance(value, list):
                    raise InterfaceError(f"field '{where}' expects a list")
                value = [set_fields(element_cls(), v, f"{where}[{i}]") for i, v in enumerate(value)]
            elif isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            elif isinstance(current, np.ndarray) and isinstance(value, list):
                if current.dtype.kind in "iu" and not all(isinstance(v, int) for v in value):
                    raise InterfaceError(f"field '{where}' expects integers, got {value!r}")
                value = np.asarray(value, dtype=current.dtype)
            setattr(msg, key, value)
        except InterfaceError:
            raise
        except (AssertionError, TypeError, ValueError, OverflowError) as exc:
            detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise InterfaceError(f"bad value for field '{where}': {value!r} ({detail})") from None
    return msg


def parse_yaml_values(text: str) -> dict[str, Any]:
    """Parse the YAML argument of ``ros2 service call`` / ``topic pub``; empty text gives {}."""
    if text is None or not text.strip():
        return {}
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0]
        raise InterfaceError(f"malformed YAML '{text}': {first}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InterfaceError(f"expected a YAML mapping like \"{{field: value}}\", got '{text}'")
    return data


def to_dict(msg: Any, no_arr: bool = False) -> dict[str, Any]:
    """Plain nested dict of a message (lists for arrays); ``no_arr`` replaces array contents by a note."""
    out: dict[str, Any] = {}
    for field in msg.get_fields_and_field_types():
        out[field] = _plain(getattr(msg, field), no_arr)
    return out


def _plain(value: Any, no_arr: bool) -> Any:
    if _is_message(value):
        return to_dict(value, no_arr)
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        if no_arr:
            return f"<sequence type, length: {len(value)}>"
        return [_plain(v, no_arr) for v in (value.tolist() if isinstance(value, np.ndarray) else value)]
    if isinstance(value, bytes):
        return list(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def to_yaml(msg: Any, no_arr: bool = False) -> str:
    """YAML text of a message, in the layout of ``ros2 topic echo``."""
    return yaml.safe_dump(to_dict(msg, no_arr), sort_keys=False, default_flow_style=False, width=1000)
