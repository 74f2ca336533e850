"""Configuration plumbing shared by every part of the project.

One idea lives here: a configuration is a tree of plain dataclasses; it is built from defaults,
then a YAML mapping, then dotted ``--set key=value`` overrides, and every leaf is validated when it
is set.  An unknown key, a wrong type, a non-finite number or a value outside its documented range
raises :class:`ConfigError` naming the full dotted field (``patient.mass_kg``), so a bad file never
gets as far as the physics.
"""

from __future__ import annotations

import dataclasses
import math
import os
import typing
from collections.abc import Mapping
from typing import Any

import yaml

from prosthesis_env.errors import ConfigError, UsageError  # noqa: F401  (ConfigError: re-exported)

__all__ = [
    "ConfigError",
    "parse_assignments",
    "parse_value",
    "apply_mapping",
    "apply_overrides",
    "load_yaml",
    "load_config",
    "to_dict",
    "check_positive",
    "check_nonnegative",
    "check_finite",
    "check_range",
]


def parse_value(text: str) -> Any:
    """Parse the right-hand side of ``key=value`` with YAML scalar rules (``1e3``, ``true``, ``[1, 2]``)."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:  # pragma: no cover - yaml is permissive for scalars
        raise ConfigError(f"cannot parse value {text!r}: {exc}") from None


def parse_assignments(items: list[str] | None) -> dict[str, Any]:
    """Turn ``["a.b=1", "c=x"]`` (the CLI's ``--set``) into ``{"a.b": 1, "c": "x"}``."""
    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise ConfigError(f"override {item!r} is not of the form key=value")
        key, _, value = item.partition("=")
        key = key.strip()
        if not key:
            raise ConfigError(f"override {item!r} has an empty key")
        out[key] = parse_value(value.strip())
    return out


def load_yaml(path: str | os.PathLike) -> dict[str, Any]:
    """Read a YAML mapping with ``yaml.safe_load``; a missing or malformed file is a ConfigError."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise ConfigError(f"config file {path} is a folder")
    if not os.path.isfile(path):
        raise ConfigError(f"config file not found: {path}")
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except UnicodeDecodeError as exc:  # a binary file
        raise ConfigError(f"{path}: not a text (UTF-8) YAML file: {exc.reason} at byte {exc.start}") from None
    except yaml.YAMLError as exc:  # one line: the problem and where (PyYAML's text spans lines)
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML: {getattr(exc, 'problem', None) or exc}{where}") from None
    except OSError as exc:
        raise ConfigError(f"config file {path}: cannot read it: {exc.strerror}") from None
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return dict(data)


def _coerce(value: Any, typ: Any, name: str) -> Any:
    origin = typing.get_origin(typ)
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{name}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{name}: must be finite, got {value!r}")
        return value
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ConfigError(f"{name}: expected an integer, got {value!r}")
        return value
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}: expected true/false, got {value!r}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}: expected a string, got {value!r}")
        return value
    if origin is typing.Union:  # Optional[X]
        args = [a for a in typing.get_args(typ) if a is not type(None)]
        if value is None:
            return None
        return _coerce(value, args[0], name)
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{name}: expected a list, got {value!r}")
        args = typing.get_args(typ)
        inner = args[0] if args else Any
        if inner is Ellipsis or inner is Any:
            return tuple(value)
        return tuple(_coerce(v, inner, f"{name}[{i}]") for i, v in enumerate(value))
    return value


def _field_types(cls) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def apply_mapping(obj, data: Mapping[str, Any], prefix: str = ""):
    """Return a copy of dataclass ``obj`` with the nested mapping ``data`` applied and validated."""
    if not dataclasses.is_dataclass(obj):
        raise TypeError("apply_mapping needs a dataclass instance")
    if not isinstance(data, Mapping):
        raise ConfigError(f"{prefix.rstrip('.') or 'config'}: expected a mapping, got {data!r}")
    hints = _field_types(type(obj))
    names = {f.name for f in dataclasses.fields(obj)}
    changes = {}
    for key, value in data.items():
        full = f"{prefix}{key}"
        if key not in names:
            known = ", ".join(sorted(names))
            raise ConfigError(f"unknown config key {full!r} (known here: {known})")
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current):
            changes[key] = apply_mapping(current, value, prefix=f"{full}.")
        else:
            changes[key] = _coerce(value, hints[key], full)
    try:
        new = dataclasses.replace(obj, **changes)
    except ConfigError as exc:
        raise ConfigError(f"{prefix}{exc}" if prefix and not str(exc).startswith(prefix) else str(exc)) from None
    return new


def apply_overrides(obj, overrides: Mapping[str, Any]):
    """Apply dotted overrides ``{"patient.mass_kg": 95}`` to a dataclass tree (validated)."""
    for key, value in overrides.items():
        nested: dict[str, Any] = {}
        cursor = nested
        parts = key.split(".")
        for part in parts[:-1]:
            cursor[part] = {}
            cursor = cursor[part]
        cursor[parts[-1]] = value
        obj = apply_mapping(obj, nested)
    return obj


def load_config(cls, path=None, overrides: Mapping[str, Any] | None = None):
    """A config dataclass ``cls`` from its defaults, then the YAML file ``path`` (if given), then
    dotted ``overrides`` — each step validated."""
    cfg = cls()
    if path is not None:
        cfg = apply_mapping(cfg, load_yaml(path))
    if overrides:
        cfg = apply_overrides(cfg, overrides)
    return cfg


def to_dict(obj) -> dict[str, Any]:
    """Plain nested dict (tuples as lists) of a dataclass tree, ready for YAML/JSON."""

    def conv(v):
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [conv(x) for x in v]
        return v

    return conv(obj)


def check_finite(name: str, value: float) -> None:
    if not math.isfinite(value):
        raise ConfigError(f"{name}: must be finite, got {value!r}")


def check_positive(name: str, value: float) -> None:
    check_finite(name, value)
    if value <= 0:
        raise ConfigError(f"{name}: must be > 0, got {value!r}")


def check_nonnegative(name: str, value: float) -> None:
    check_finite(name, value)
    if value < 0:
        raise ConfigError(f"{name}: must be >= 0, got {value!r}")


def check_range(name: str, value: float, low: float, high: float, unit: str = "") -> None:
    """``low <= value <= high``, else a ConfigError naming ``name`` and the range."""
    check_finite(name, value)
    if not low <= value <= high:
        raise ConfigError(f"{name}: must be in [{low:g}, {high:g}]{' ' + unit if unit else ''}, got {value!r}")
