"""Where a ``--resume`` continues: the newest checkpoint of the run folder that loads.

``checkpoints/latest.json`` names the last complete checkpoint; it is trusted only as far as it
holds: a manifest that is missing, not JSON, not a mapping, or names a file outside
``checkpoints/`` (``../../otherrun``) is ignored, and so is one whose files do not load.  Then the
folder is scanned: the checkpoints' weights files (``ckpt_<step>.pt``, newest first) are tried
until one loads with its statistics (:mod:`prosthesis_agents.safe_format`).  Only a folder with no
checkpoint and no final model starts from step 0 (its best model is kept until beaten);
one that has work but nothing that loads is refused, so a resume never replaces the models and
checkpoints of a run by a run that started over.  No torch at import.
"""

from __future__ import annotations

import dataclasses
import pathlib
import re
from typing import Optional

from prosthesis_env.errors import UsageError

from .run_files import RunPaths
from .safe_format import legacy_refusal, load_statistics, load_weights, space_of

__all__ = ["ResumePoint", "find_resume_point", "has_trained_work"]

_CKPT = re.compile(r"^ckpt_(\d{10})\.(pt|zip)$")


@dataclasses.dataclass(frozen=True)
class ResumePoint:
    """A checkpoint a resume can load: its step, its files and how it was found."""

    step: int
    weights: Optional[pathlib.Path]      # ckpt_<step>.pt (None: a trusted pickle-only checkpoint)
    statistics: Optional[pathlib.Path]   # ckpt_<step>_vecnormalize.npz, or None without VecNormalize
    model_zip: Optional[pathlib.Path]    # the pickles, for --trust-pickles
    vecnormalize_pkl: Optional[pathlib.Path]
    note: str = ""                       # why latest.json was not used, if it was not

    @property
    def legacy(self) -> bool:
        return self.weights is None

    @property
    def name(self) -> str:
        return (self.weights or self.model_zip).name  # type: ignore[union-attr]


def _candidate(paths: RunPaths, step: int, stem: str) -> ResumePoint:
    ck = paths.checkpoints
    stats = ck / f"{stem}_vecnormalize.npz"
    pkl = ck / f"{stem}_vecnormalize.pkl"
    return ResumePoint(step, ck / f"{stem}.pt", stats if stats.is_file() else None,
                       ck / f"{stem}.zip", pkl if pkl.is_file() else None)


def _loads(point: ResumePoint, needs_statistics: bool) -> Optional[str]:
    """None when the checkpoint's weights (and statistics, if needed) load; else why not."""
    try:
        data = load_weights(point.weights)
        if data["num_timesteps"] != point.step:
            return f"{point.weights.name} holds step {data['num_timesteps']}, not {point.step}"
        if needs_statistics:
            if point.statistics is None:
                return f"{point.weights.name} has no statistics file"
            load_statistics(point.statistics, space_of(data["observation_space"]).shape)
    except UsageError as exc:
        return str(exc)
    return None


def has_trained_work(paths: RunPaths) -> bool:
    """Whether the folder holds work a fresh start would replace: a checkpoint or a final model.
    (A best model is not: a start from step 0 keeps it until an evaluation beats its return.)"""
    if paths.checkpoints.is_dir() and any(_CKPT.match(p.name) for p in paths.checkpoints.iterdir()):
        return True
    return paths.model.exists() or paths.model.with_suffix(".pt").exists()


def find_resume_point(paths: RunPaths, needs_statistics: bool, trust_pickles: bool = False) -> Optional[ResumePoint]:
    """The checkpoint a ``--resume`` continues (see the module docstring), or None for a folder
    with no trained work (a start from step 0 loses nothing).  A folder whose work does not load
    is a UsageError, one line: the pickle-only folder of an older version names
    :data:`~prosthesis_agents.safe_format.TRUST_FLAG`."""
    manifest = paths.read_manifest()
    tried: list[str] = []
    first_why = ""
    note = ""
    seen = set()
    if manifest is not None and manifest.get("weights"):
        stats = manifest.get("statistics")
        point = dataclasses.replace(_candidate(paths, int(manifest["step"]), pathlib.Path(manifest["weights"]).stem),
                                    weights=paths.checkpoints / manifest["weights"],
                                    statistics=paths.checkpoints / stats if stats else None)
        why = _loads(point, needs_statistics)
        if why is None:
            return point
        seen.add((point.weights, point.statistics))
        tried.append(point.weights.name)
        first_why = why
        note = f"{paths.latest_checkpoint.name} names {manifest['weights']}, which does not load ({why})"
    elif paths.latest_checkpoint.exists() and manifest is None:
        note = (f"{paths.latest_checkpoint} is not a valid manifest (missing fields, not JSON, or a path "
                "outside the folder)")
    elif not paths.latest_checkpoint.exists():
        note = f"{paths.latest_checkpoint} is missing"
    steps = []
    if paths.checkpoints.is_dir():
        for p in paths.checkpoints.iterdir():
            m = _CKPT.match(p.name)
            if m and m.group(2) == "pt":
                steps.append((int(m.group(1)), p.stem))
    for step, stem in sorted(steps, reverse=True):
        point = _candidate(paths, step, stem)
        if (point.weights, point.statistics) in seen:
            continue
        why = _loads(point, needs_statistics)
        if why is None:
            return dataclasses.replace(point, note=note + f"; resuming from the newest checkpoint that loads, "
                                                           f"{point.weights.name}" if note else "")
        if point.weights.name not in tried:
            tried.append(point.weights.name)
        first_why = first_why or why
    # no safe checkpoint loads: an older folder of pickles only, or damaged work
    legacy = _legacy_point(paths, manifest)
    if legacy is not None:
        if not trust_pickles:
            raise UsageError("--resume: " + legacy_refusal(legacy.model_zip, paths.root))
        return legacy
    if has_trained_work(paths):
        raise UsageError(f"--resume: {paths.root} holds trained work but no checkpoint that loads "
                         f"({'tried ' + ', '.join(tried) + '; ' + first_why if tried else 'no ckpt_*.pt'}); "
                         "refusing to start over "
                         "and replace its models (restore a checkpoint, or train into another --out)")
    return None


def _legacy_point(paths: RunPaths, manifest) -> Optional[ResumePoint]:
    """The newest pickle-only checkpoint (an older version's), if any: the manifest's, else a scan."""
    if manifest is not None and not manifest.get("weights"):
        zip_path = paths.checkpoints / manifest["model"]
        vn = manifest.get("vecnormalize")
        if zip_path.is_file():
            return ResumePoint(int(manifest["step"]), None, None, zip_path, paths.checkpoints / vn if vn else None)
    zips = sorted((int(m.group(1)), p) for p in (paths.checkpoints.iterdir() if paths.checkpoints.is_dir() else [])
                  if (m := _CKPT.match(p.name)) and m.group(2) == "zip" and not p.with_suffix(".pt").exists())
    if zips:
        step, zip_path = zips[-1]
        pkl = zip_path.with_name(zip_path.stem + "_vecnormalize.pkl")
        return ResumePoint(step, None, None, zip_path, pkl if pkl.is_file() else None)
    return None


