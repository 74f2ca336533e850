"""The ``train``, ``evaluate``, ``sweep`` and ``quickstart`` sub-commands of ``prosthesis`` (gathered by
:mod:`prosthesis_env.cli`).  Registering them imports no torch: stable-baselines3 (and Ray, for
``sweep``) is imported when a command runs."""

from __future__ import annotations

from . import evaluate, quickstart, sweep, train

__all__ = ["add_cli"]


def add_cli(subparsers) -> None:
    """Register ``prosthesis train``, ``evaluate``, ``sweep`` and ``quickstart``."""
    train.add_cli(subparsers)
    evaluate.add_cli(subparsers)
    sweep.add_cli(subparsers)
    quickstart.add_cli(subparsers)
