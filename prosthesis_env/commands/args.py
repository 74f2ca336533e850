"""The commands' argument checks, defined once: argparse ``type=`` converters built on the model's
checks (:mod:`prosthesis_env.config`).  A bad value stops the command before it computes or
writes anything, with argparse's one line naming the option and what is wrong (``argument
--seconds: simulated time: must be finite, got nan``) and exit status 2.  Files that are read are
checked where they are read (:func:`~prosthesis_env.config.load_yaml`); files that are
written are checked here.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from typing import Any

from ..config import ConfigError, check_nonnegative, check_positive, check_range

__all__ = ["MAX_SECONDS", "MAX_STEP_S", "seconds", "time_step", "length", "seed", "output_file", "figure_file"]

#: s: the longest simulation a command runs (an hour: a walk's record buffer is then ~2 GB)
MAX_SECONDS = 3600.0
#: s: the coarsest physics step (the contact and the 30 Hz stump filter need ~1 kHz)
MAX_STEP_S = 0.01


def _converter(what: str, parse: Callable[[str], Any], check: Callable[[Any], None]):
    def convert(text: str):
        try:
            value = parse(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what}: expected {parse.__name__}, got {text!r}") from None
        try:
            check(value)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return value

    convert.__name__ = what  # argparse names a converter in its messages
    return convert


def _positive_at_most(what: str, maximum: float, unit: str):
    def check(v):
        check_positive(what, v)
        if v > maximum:
            raise ConfigError(f"{what}: must be at most {maximum:g} {unit}, got {v!r}")

    return check


def seconds(what: str = "simulated time", maximum: float = MAX_SECONDS):
    """Seconds in (0, ``maximum``]."""
    return _converter(what, float, _positive_at_most(what, maximum, "s"))


def time_step(what: str = "time step"):
    """A physics step in (0, ``MAX_STEP_S``] s."""
    return _converter(what, float, _positive_at_most(what, MAX_STEP_S, "s"))


def length(what: str, maximum: float):
    """Metres in [0, ``maximum``]."""

    def check(v):
        check_nonnegative(what, v)
        check_range(what, v, 0.0, maximum, "m")

    return _converter(what, float, check)


def _check_seed(v: int) -> None:
    if v < 0:
        raise ConfigError(f"seed: must be >= 0 (numpy's generators take no negative seed), got {v!r}")


seed = _converter("seed", int, _check_seed)


def _check_output(path: str, suffixes: tuple[str, ...] | None = None) -> None:
    """The file ``path`` can be created: its folder exists and is a folder, it is no folder, and
    its suffix is one of ``suffixes`` (when given)."""
    if not path or path.endswith(os.sep) or os.path.isdir(path):
        raise ConfigError(f"{path!r} is a folder, not a file name")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        what = "is a file, not a folder" if os.path.exists(parent) else "does not exist"
        raise ConfigError(f"cannot write {path!r}: its folder {parent!r} {what}")
    if not os.access(parent, os.W_OK):
        raise ConfigError(f"cannot write {path!r}: its folder {parent!r} is not writable")
    ext = os.path.splitext(path)[1].lstrip(".").lower()
    if suffixes is not None and ext not in suffixes:
        raise ConfigError(f"{path!r}: unknown image type {ext or '(none)'!r}; use one of {', '.join(suffixes)}")


output_file = _converter("output file", str, _check_output)


def _check_figure(path: str) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    _check_output(path, tuple(sorted(FigureCanvasAgg.get_supported_filetypes())))


#: an image file matplotlib can write (its type from the suffix)
figure_file = _converter("figure file", str, _check_figure)
