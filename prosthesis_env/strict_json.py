"""Strict JSON for the commands' ``--json`` output: what strict parsers (``jq``, JavaScript's
``JSON.parse``, Go, Rust's serde) accept.

A non-finite number (an undefined metric: NaN; an infinite one) is written ``null``, never the
``NaN`` / ``Infinity`` tokens that Python's :mod:`json` writes by default; numpy scalars and arrays
become plain numbers and lists.  This module imports nothing of the package (any floor may use it).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = ["dumps", "jsonable"]


def jsonable(value: Any) -> Any:
    """``value`` with non-finite floats as None, numpy scalars/arrays as Python numbers/lists,
    tuples as lists, recursively (mapping keys are kept)."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(value: Any, **kwargs) -> str:
    """``json.dumps`` of :func:`jsonable` ``(value)`` with ``allow_nan=False`` (so a stray NaN is
    an error here, not a file that strict parsers refuse)."""
    return json.dumps(jsonable(value), allow_nan=False, **kwargs)
