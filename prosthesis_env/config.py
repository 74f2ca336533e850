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
import stat as statmod
import typing
from collections.abc import Mapping
from typing import Any, Optional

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
        check_yaml_text(value, f"--set {key.strip()}")  # ``--set x=[[[[...]]]]`` is a YAML value too
        key = key.strip()
        if not key:
            raise ConfigError(f"override {item!r} has an empty key")
        out[key] = parse_value(value.strip())
    return out


#: A YAML file or ``--set`` value read here: at most this many bytes, this nesting depth, and this
#: many nodes once its aliases are expanded.  Aliases themselves are allowed (``configs/ppo.yaml``
#: shares a block with one); an alias bomb is refused while it is parsed, before anything expands it.
MAX_YAML_BYTES = 1_000_000
MAX_YAML_DEPTH = 64
MAX_YAML_NODES = 100_000


def check_yaml_text(text: str, where: str) -> None:
    """Refuse (ConfigError naming ``where``) YAML deeper than :data:`MAX_YAML_DEPTH` or with more than
    :data:`MAX_YAML_NODES` nodes once its aliases are expanded, reading only its events (no node is
    built, nothing expands, no recursion).  Malformed YAML is left to the loader, which says where."""
    try:
        _check_events(text, where, getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError:  # libyaml stops at its own limits (1000 levels): ask the Python parser
        try:
            _check_events(text, where, yaml.SafeLoader)
        except yaml.YAMLError:
            return  # malformed: the loader reports it, with its line and column


def _check_events(text: str, where: str, loader) -> None:
    anchors: dict[str, int] = {}
    sizes: list[int] = []  # expanded nodes so far of each open container
    opened: list[Optional[str]] = []  # its anchor
    total = 0
    for event in yaml.parse(text, Loader=loader):
        if isinstance(event, yaml.CollectionStartEvent):
            if len(sizes) >= MAX_YAML_DEPTH:
                raise ConfigError(f"{where}: nested deeper than {MAX_YAML_DEPTH} levels (line "
                                  f"{event.start_mark.line + 1}); a config is a few levels deep")
            sizes.append(1)
            opened.append(event.anchor)
            n = 0
        elif isinstance(event, yaml.CollectionEndEvent):
            n = sizes.pop()
            anchor = opened.pop()
            if anchor:
                anchors[anchor] = n
            if sizes:
                sizes[-1] += n
            continue
        elif isinstance(event, yaml.ScalarEvent):
            n = 1
            if event.anchor:
                anchors[event.anchor] = 1
        elif isinstance(event, yaml.AliasEvent):
            n = anchors.get(event.anchor, 1)
        else:
            continue
        total += max(n, 1)
        if sizes and n:
            sizes[-1] += n
        if total > MAX_YAML_NODES:
            raise ConfigError(f"{where}: more than {MAX_YAML_NODES} values once its aliases (*name) are "
                              "expanded; refused before expanding them")


def load_yaml(path: str | os.PathLike) -> dict[str, Any]:
    """A YAML mapping file, bounded before it is parsed: a regular file (a FIFO would block the
    read, a device never end) of at most :data:`MAX_YAML_BYTES`, then :func:`check_yaml_text`; then
    ``yaml.safe_load`` (:func:`_read_yaml`: its messages for a missing, binary or malformed file).
    Every config the package and its commands read comes through here."""
    p = os.fspath(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        return _read_yaml(p)  # "config file not found"
    except OSError as exc:
        raise ConfigError(f"config file {p}: cannot read it: {exc.strerror}") from None
    if statmod.S_ISDIR(st.st_mode):
        return _read_yaml(p)
    if not statmod.S_ISREG(st.st_mode):
        kind = "a FIFO" if statmod.S_ISFIFO(st.st_mode) else "not a regular file (a socket or a device)"
        raise ConfigError(f"config file {p}: is {kind}, not a YAML file")
    if st.st_size > MAX_YAML_BYTES:
        raise ConfigError(f"config file {p}: {st.st_size} bytes, more than the {MAX_YAML_BYTES} a config may have")
    try:
        with open(p, encoding="utf-8") as fh:
            text = fh.read(MAX_YAML_BYTES + 1)
    except (OSError, UnicodeDecodeError):
        return _read_yaml(p)  # its message for an unreadable or binary file
    check_yaml_text(text, p)
    return _read_yaml(p)


def _read_yaml(path: str | os.PathLike) -> dict[str, Any]:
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
