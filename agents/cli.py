"""The ``train`` and ``evaluate`` sub-commands of ``prosthesis`` (gathered by
:mod:`prosthesis_env.cli`).  Registering them imports no torch: stable-baselines3 is imported when a
command runs."""

from __future__ import annotations

from . import evaluate, train

__all__ = ["add_cli"]


def add_cli(subparsers) -> None:
    """Register ``prosthesis train`` and ``prosthesis evaluate``."""
    train.add_cli(subparsers)
    evaluate.add_cli(subparsers)
