"""The run folder's layout (:class:`RunPaths`) and its atomic file writes.

The run folder keeps everything needed to reload and to resume a run; every file in it is written
atomically (a temporary file in the same folder, then ``os.replace``), so a run killed at any moment
never leaves a truncated file behind.  No torch or stable-baselines3 here.
"""

from __future__ import annotations

import json
import pathlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Optional

import yaml

from prosthesis_env import strict_json
from prosthesis_env.atomic import atomic_write  # one place for atomic writes


@dataclass(frozen=True)
class RunPaths:
    """Where a run keeps its files (all written atomically)."""

    root: pathlib.Path

    @property
    def config(self) -> pathlib.Path:  # the resolved RunConfig (a valid --config)
        return self.root / "config.yaml"

    @property
    def command(self) -> pathlib.Path:  # every command line that wrote to this run, one per line
        return self.root / "command.txt"

    @property
    def model(self) -> pathlib.Path:  # the final policy
        return self.root / "model.zip"

    @property
    def vecnormalize(self) -> pathlib.Path:  # its VecNormalize statistics
        return self.root / "vecnormalize.pkl"

    @property
    def best_model(self) -> pathlib.Path:  # the policy of the best periodic evaluation
        return self.root / "best_model.zip"

    @property
    def best_vecnormalize(self) -> pathlib.Path:
        return self.root / "best_vecnormalize.pkl"

    @property
    def best_info(self) -> pathlib.Path:  # {"timesteps", "mean_return", ...} of best_model.zip
        return self.root / "best_model.json"

    @property
    def history(self) -> pathlib.Path:  # one entry per train command: when, who, from which step, what changed
        return self.root / "history.json"

    @property
    def lock(self) -> pathlib.Path:  # held by the live trainer (prosthesis_agents.runlock)
        return self.root / "train.lock"

    @property
    def checkpoints(self) -> pathlib.Path:
        return self.root / "checkpoints"

    @property
    def latest_checkpoint(self) -> pathlib.Path:  # manifest of the last complete checkpoint
        return self.checkpoints / "latest.json"

    @property
    def evaluations_json(self) -> pathlib.Path:
        return self.root / "evaluations.json"

    @property
    def evaluations_csv(self) -> pathlib.Path:
        return self.root / "evaluations.csv"

    @property
    def curve(self) -> pathlib.Path:
        return self.root / "training_curve.png"

    @property
    def tensorboard(self) -> pathlib.Path:
        return self.root / "tensorboard"

    def checkpoint_files(self, step: int) -> tuple[pathlib.Path, pathlib.Path]:
        stem = f"ckpt_{step:010d}"
        return self.checkpoints / f"{stem}.zip", self.checkpoints / f"{stem}_vecnormalize.pkl"

    def in_checkpoints(self, name: Any) -> Optional[pathlib.Path]:
        """``checkpoints/NAME`` for a manifest's entry ``name`` that is a plain file name there (no
        folder part, no ``..``, not hidden), else None: a manifest never points outside its folder."""
        if not isinstance(name, str) or not name or name.startswith(".") or pathlib.PurePath(name).name != name:
            return None
        if "/" in name or "\\" in name or "\x00" in name:
            return None
        return self.checkpoints / name

    def read_manifest(self) -> Optional[dict[str, Any]]:
        """``checkpoints/latest.json`` if it is a well-formed manifest (a mapping, a step >= 0, file
        names inside ``checkpoints/``), else None; whether its files exist is not checked."""
        try:
            manifest = json.loads(self.latest_checkpoint.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError):
            return None
        if not isinstance(manifest, dict):
            return None
        step = manifest.get("step")
        if isinstance(step, bool) or not isinstance(step, int) or step < 0:
            return None
        for key in ("model", "weights", "vecnormalize", "statistics"):
            value = manifest.get(key)
            if (value is not None or key in ("model", "weights")) and self.in_checkpoints(value) is None:
                if key == "weights" and value is None and "model" in manifest:
                    continue  # an older manifest (pickles only): see prosthesis_agents.checkpoints
                return None
        return manifest

    def read_latest_checkpoint(self) -> Optional[dict[str, Any]]:
        """The manifest of the last complete checkpoint in the safe format (its weights and, when it
        has them, its statistics exist), or None (see :mod:`prosthesis_agents.checkpoints` for the
        resume's fallback to a scan of the folder)."""
        manifest = self.read_manifest()
        if manifest is None or not manifest.get("weights"):
            return None
        if not (self.checkpoints / manifest["weights"]).is_file():
            return None
        stats = manifest.get("statistics")
        if stats is not None and not (self.checkpoints / stats).is_file():
            return None
        if manifest.get("vecnormalize") is not None and stats is None:
            return None
        return manifest

    def has_run(self) -> bool:
        return self.config.is_file() or self.model.is_file() or self.latest_checkpoint.is_file()


def unwritable_reason(folder) -> Optional[str]:
    """Why the existing folder ``folder`` cannot take a new file, or None when it can: tried with a
    file made and removed, since a read-only mount passes ``os.access``."""
    import errno
    import os
    import tempfile

    try:
        fd, probe = tempfile.mkstemp(prefix=".probe.", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        return "is read-only" if exc.errno == errno.EROFS else f"cannot be written ({exc.strerror})"
    return None


def check_writable_folder(option: str, folder) -> None:
    """``folder`` (existing or to be created) can take files: it, or its nearest existing parent, is
    a folder that takes a new file.  Else a UsageError naming ``option``, before anything is written."""
    from prosthesis_env.errors import UsageError

    p = pathlib.Path(folder).absolute()
    existing = p
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"{option}: cannot create {folder}: {existing} is a file, not a folder")
    why = unwritable_reason(existing)
    if why is not None:
        raise UsageError(f"{option}: cannot write {folder}: {existing} {why}")


# ---- atomic writes -------------------------------------------------------------------------------


def read_json(path):
    """The JSON in ``path``, or None when it is missing or unreadable (a run folder's optional files)."""
    try:
        return json.loads(pathlib.Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def atomic_write_text(path, text: str) -> None:
    with atomic_write(path, "w") as fh:
        fh.write(text)


def atomic_write_json(path, data: Any) -> None:
    # strict JSON (null, never NaN) like every --json: run folders are read by other tools too
    atomic_write_text(path, strict_json.dumps(data, indent=2, sort_keys=False, default=json_default) + "\n")


def atomic_write_yaml(path, data: Any, header: str = "") -> None:
    atomic_write_text(path, header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))


def atomic_save(path, save: Callable[[Any], None]) -> None:
    """``save(file_object)`` into a temporary file, then replace ``path`` (for ``model.save`` and
    pickles)."""
    with atomic_write(path, "wb") as fh:
        save(fh)


def json_default(o):
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(o, pathlib.Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
