"""ROS interface types from strings, YAML <-> message conversion (rosidl_runtime_py is not on PyPI).

Type strings follow ros2cli: ``pkg/msg/Name``, ``pkg/srv/Name`` or the short ``pkg/Name``.
"""

from __future__ import annotations

import array
import importlib
import math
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


_INT_RANGES = {
    "int8": (-(2**7), 2**7 - 1),
    "uint8": (0, 2**8 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
    "octet": (0, 2**8 - 1),
}
_FLOAT32_MAX = 3.4028234663852886e38


def _describe(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"


def _split_type(type_str: str) -> tuple[str, str, int | None]:
    """(container, element type, size) of a field type string: container "" (single value), "sequence"
    (size = bound or None) or "array" (size = fixed length)."""
    if type_str.startswith("sequence<") and type_str.endswith(">"):
        inner = type_str[len("sequence<") : -1]
        elem, _, bound = inner.partition(",")
        return "sequence", elem.strip(), int(bound) if bound.strip() else None
    if type_str.endswith("]") and "[" in type_str:
        elem, _, size = type_str[:-1].rpartition("[")
        return "array", elem, int(size)
    return "", type_str, None


def convert_scalar(type_str: str, value: Any, where: str) -> Any:
    """``value`` (as parsed from YAML) converted to a field of ROS type ``type_str`` (boolean, an integer
    type, float/double, string/wstring with optional bound <=N, char, octet), or InterfaceError naming
    ``where``, the value and what the type accepts. Booleans take only true/false; integers only integers
    within their width and signedness; floats take ints, floats and strings that parse as a float."""
    if type_str == "boolean":
        if not isinstance(value, bool):
            raise InterfaceError(f"field '{where}' (boolean) expects true or false, got {_describe(value)}")
        return value
    if type_str in _INT_RANGES:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InterfaceError(f"field '{where}' ({type_str}) expects an integer, got {_describe(value)}")
        low, high = _INT_RANGES[type_str]
        if not low <= value <= high:
            raise InterfaceError(f"field '{where}' ({type_str}) = {value} outside [{low}, {high}]")
        return bytes([value]) if type_str == "octet" else value
    if type_str in ("float", "double", "long double"):
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise InterfaceError(f"field '{where}' ({type_str}) expects a number, got {_describe(value)}")
        try:
            number = float(value)
        except (ValueError, OverflowError):
            raise InterfaceError(
                f"field '{where}' ({type_str}) expects a number, got {_describe(value)}"
            ) from None
        if type_str == "float" and math.isfinite(number) and abs(number) > _FLOAT32_MAX:
            raise InterfaceError(f"field '{where}' (float) = {number:.3g} outside the float32 range")
        return number
    if type_str == "char":
        if not (isinstance(value, str) and len(value) == 1):
            raise InterfaceError(f"field '{where}' (char) expects one character, got {_describe(value)}")
        return value
    base, _, bound = type_str.partition("<=")
    if base in ("string", "wstring"):
        if not isinstance(value, str):
            raise InterfaceError(f"field '{where}' ({type_str}) expects a string, got {_describe(value)}")
        if bound and len(value) > int(bound):
            raise InterfaceError(f"field '{where}' ({type_str}) is {len(value)} characters, at most {bound}")
        if base == "string":
            try:
                value.encode("utf-8")
            except UnicodeEncodeError:
                raise InterfaceError(f"field '{where}' (string) is not valid UTF-8 text") from None
        return value
    raise InterfaceError(f"field '{where}' has unsupported type '{type_str}'")


def _convert_field(msg: Any, key: str, type_str: str, value: Any, where: str) -> Any:
    """The value to assign to ``msg.<key>`` (ROS type ``type_str``) from YAML ``value``."""
    container, elem, size = _split_type(type_str)
    if not container:
        current = getattr(msg, key)
        if _is_message(current):
            set_fields(current, value, where)
            return current
        return convert_scalar(elem, value, where)
    if not isinstance(value, list):
        raise InterfaceError(f"field '{where}' ({type_str}) expects a list, got {_describe(value)}")
    if container == "array" and len(value) != size:
        raise InterfaceError(f"field '{where}' ({type_str}) expects exactly {size} values, got {len(value)}")
    if container == "sequence" and size is not None and len(value) > size:
        raise InterfaceError(f"field '{where}' ({type_str}) expects at most {size} values, got {len(value)}")
    element_cls = _element_class(msg, key)
    if element_cls is not None:
        return [set_fields(element_cls(), v, f"{where}[{i}]") for i, v in enumerate(value)]
    items = [convert_scalar(elem, v, f"{where}[{i}]") for i, v in enumerate(value)]
    if elem == "octet":
        return b"".join(items) if container == "sequence" else items
    current = getattr(msg, key)
    if isinstance(current, np.ndarray):
        return np.asarray(items, dtype=current.dtype)
    return items


def set_fields(msg: Any, values: dict[str, Any] | None, path: str = "") -> Any:
    """Fill ``msg`` in place from a mapping (as parsed from YAML); returns ``msg``.

    Every value is converted and checked against its field's ROS type first (:func:`convert_scalar`), so
    the generated message code never sees a value of the wrong type or range. Raises InterfaceError naming
    the field for unknown fields and values that do not fit.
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
        converted = _convert_field(msg, key, fields[key], value, where)
        try:
            setattr(msg, key, converted)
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
