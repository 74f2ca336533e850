"""The ``train``, ``evaluate``, ``sweep``, ``quickstart`` and ``personalize`` sub-commands of ``prosthesis``
(gathered by :mod:`prosthesis_env.cli`).  Registering them imports no torch: stable-baselines3 (and Ray, for
``sweep``) is imported when a command runs."""

from __future__ import annotations

from . import evaluate, personalize, quickstart, sweep, train

__all__ = ["add_cli"]


def add_cli(subparsers) -> None:
    """Register ``prosthesis train``, ``evaluate``, ``sweep``, ``quickstart`` and ``personalize``."""
    train.add_cli(subparsers)
    evaluate.add_cli(subparsers)
    sweep.add_cli(subparsers)
    quickstart.add_cli(subparsers)
    personalize.add_cli(subparsers)
