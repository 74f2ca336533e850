"""Argument checks shared by the environments: ValueError naming the argument."""

from __future__ import annotations

import math

import numpy as np


def finite(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return value


def positive(name: str, value) -> float:
    value = finite(name, value)
    if value <= 0.0:
        raise ValueError(f"{name}: must be > 0, got {value!r}")
    return value


def nonnegative(name: str, value) -> float:
    value = finite(name, value)
    if value < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {value!r}")
    return value


def count(name: str, value) -> int:
    """An int >= 1 (a bool is not one)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name}: expected an int >= 1, got {value!r}")
    return int(value)


def value_range(name: str, value, *, lower: float, strict: bool = False,
           distinct: bool = False) -> tuple[float, float]:
    """(low, high) with ``low >= lower`` (``> lower`` if strict) and ``high >= low`` (``>`` if
    distinct)."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected (low, high), got {value!r}") from None
    lo, hi = finite(f"{name}[0]", lo), finite(f"{name}[1]", hi)
    if lo < lower or (strict and lo == lower):
        raise ValueError(f"{name}: low must be {'>' if strict else '>='} {lower:g}, got {lo!r}")
    if hi < lo or (distinct and hi == lo):
        raise ValueError(f"{name}: high must be {'>' if distinct else '>='} low, got {value!r}")
    return lo, hi


def real_array(action, what: str) -> np.ndarray:
    """``action`` as a fresh float64 array; anything but real numbers (None, a complex or a string
    entry, an object) raises ValueError naming ``what`` (a cast would drop an imaginary part or
    parse a string)."""
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError):
        raw = None
    if raw is None or raw.dtype.kind not in "biuf":
        raise ValueError(f"{what} must be real numbers in [-1, 1], got {action!r}")
    return np.array(raw, dtype=np.float64)


def check_action(action, shape: tuple, env_name: str, action_mode: str) -> np.ndarray:
    """An agent's action as a fresh float64 vector of ``shape``, clipped to [-1, 1]; a wrong shape,
    a non-real entry or a NaN/inf entry raises ValueError saying what was expected (never a NaN
    state)."""
    a = real_array(action, f"{env_name}: action (an array of shape {shape})").reshape(-1)
    if a.size != shape[0]:
        raise ValueError(f"{env_name}: action must have shape {shape} (action_mode={action_mode!r}), "
                         f"got shape {np.shape(action)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{env_name}: action must be finite (numbers in [-1, 1]), got {a.tolist()!r}")
    np.clip(a, -1.0, 1.0, out=a)
    return a


_NUMPY_OF = {bool: np.bool_, np.bool_: np.bool_, int: np.int64, np.int64: np.int64, float: np.float64,
             np.float64: np.float64}


def numpy_info(info: dict) -> dict:
    """``info`` with its numbers as numpy scalars, as Gymnasium's MuJoCo envs give them.

    bool -> ``np.bool_``, int -> ``np.int64``, float -> ``np.float64``, a tuple or list of numbers
    -> a float64 array; strings, None (an undefined value or "no error") and nested dicts are kept
    as they are.  Readers that ask every value for its ``dtype`` (torchrl's default info reader)
    then work; ``np.float64`` is still a ``float``.
    """
    out = {}
    for key, val in info.items():
        conv = _NUMPY_OF.get(type(val))  # the common types by one look-up: this runs every step
        if conv is not None:
            val = conv(val)
        elif isinstance(val, (bool, np.bool_)):
            val = np.bool_(val)
        elif isinstance(val, (int, np.integer)):
            val = np.int64(val)
        elif isinstance(val, (float, np.floating)):
            val = np.float64(val)
        elif isinstance(val, (tuple, list)) and val and all(
                isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in val):
            val = np.asarray(val, dtype=np.float64)
        out[key] = val
    return out
