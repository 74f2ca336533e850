"""The package's own data files: the default configs that the code needs at run time.

They ship inside the package (``prosthesis_env/configs/<kind>/default.yaml``, package data of the
wheel) and are found with :mod:`importlib.resources`, so an installed wheel walks the same tuned
patient as an editable checkout.  The repository's top-level ``configs/`` holds only run configs
(``configs/envs/*.yaml``) and hyperparameters (``configs/ppo.yaml``, ``configs/zoo/ppo.yml``).

This module imports nothing of the package: every floor (model, gait, envs, agents, commands) may
use it.
"""

from __future__ import annotations

import atexit
import contextlib
import pathlib
from importlib import resources

__all__ = ["CONFIG_KINDS", "GAITS", "config_path", "default_walk_config_path", "gait_config_path", "run_config_path"]

#: the package's default configs, by kind: ``configs/<kind>/default.yaml`` inside the package
CONFIG_KINDS = ("gait", "patient", "controllers")
#: the package's run configs (``configs/training/<name>``): the ones a command defaults to, shipped so
#: that an installed wheel runs them from any folder; the checkout's ``configs/envs/<name>`` is a
#: link to the same file
RUN_CONFIGS = "training"

# keeps files extracted from a zipped install alive until the interpreter exits
_EXTRACTED = contextlib.ExitStack()
atexit.register(_EXTRACTED.close)


def config_path(kind: str, name: str = "default.yaml") -> pathlib.Path:
    """The file system path of the package's config ``configs/<kind>/<name>``.

    ``kind``: one of :data:`CONFIG_KINDS`.  Raises ``ValueError`` for an unknown kind and
    ``FileNotFoundError`` when the file is missing (a broken install: the defaults are never
    silently replaced by built-in values).
    """
    if kind not in (*CONFIG_KINDS, RUN_CONFIGS):
        raise ValueError(f"config kind: expected one of {', '.join((*CONFIG_KINDS, RUN_CONFIGS))}, got {kind!r}")
    res = resources.files(__package__).joinpath("configs", kind, name)
    if not res.is_file():
        raise FileNotFoundError(f"prosthesis_env/configs/{kind}/{name} is not in the installed package")
    if isinstance(res, pathlib.Path):
        return res
    return _EXTRACTED.enter_context(resources.as_file(res))  # pragma: no cover - zipped installs only


#: the package's gaits (``configs/gait/<name>.yaml``): ``default`` the tuned gait of ``prosthesis walk``
#: and the ``-v1`` envs; ``v0`` the earlier gait, frozen: ``ProsthesisWalk-v0``'s and
#: ``ProsthesisKnee-v0``'s (their published results were measured on it); ``wbc`` the whole-body
#: controller's prototype (gait/wbc.py), opt-in (``gait="wbc"`` in an env, ``--config`` in a walk)
GAITS = ("default", "v0", "wbc")


def gait_config_path(name: str = "default") -> str:
    """Path of the package gait ``name`` (one of :data:`GAITS`); a ValueError names an unknown one."""
    if name not in GAITS:
        raise ValueError(f"gait: expected one of {', '.join(GAITS)}, got {name!r}")
    return str(config_path("gait", f"{name}.yaml"))


def default_walk_config_path() -> str:
    """Path of the tuned gait (``prosthesis_env/configs/gait/default.yaml``): the default walk
    config of ``prosthesis walk`` and the ``-v1`` walking envs."""
    return gait_config_path("default")


def run_config_path(name: str = "quickstart.yaml") -> pathlib.Path:
    """Path of the packaged run config ``prosthesis_env/configs/training/<name>`` (``quickstart.yaml``:
    ``prosthesis quickstart``'s default, the checkout's ``configs/envs/quickstart.yaml``)."""
    return config_path(RUN_CONFIGS, name)
