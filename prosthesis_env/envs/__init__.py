"""The Gymnasium environments, one file per environment version.

Registered ids (see :mod:`prosthesis_env`): ``ProsthesisDrop-v0`` →
:class:`~prosthesis_env.envs.drop_env.ProsthesisDropEnv`; ``ProsthesisWalk-v1`` and ``-v0`` (the same
env on its frozen gait) → :class:`~prosthesis_env.envs.walk_env.ProsthesisWalkEnv`; ``ProsthesisKnee-v0`` →
:class:`~prosthesis_env.envs.knee_env.ProsthesisKneeEnv`; ``ProsthesisTune-v0`` (the clinic visit,
docs/personalize.md) → :class:`~prosthesis_env.envs.tune_env.ProsthesisTuneEnv`.  The classes are imported lazily, so
importing this package costs nothing until an environment is used.  :class:`NumericInfo`
(``envs/numeric_info.py``): every info value as a number, for torchrl's default info reader.
"""

from __future__ import annotations

import importlib

__all__ = ["NumericInfo", "ProsthesisDropEnv", "ProsthesisWalkEnv", "ProsthesisTuneEnv"]

_LAZY = {"ProsthesisDropEnv": "prosthesis_env.envs.drop_env", "ProsthesisWalkEnv": "prosthesis_env.envs.walk_env",
         "NumericInfo": "prosthesis_env.envs.numeric_info", "ProsthesisTuneEnv": "prosthesis_env.envs.tune_env"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
