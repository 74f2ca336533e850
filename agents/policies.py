"""Trained policies, loaded: a stable-baselines3 PPO policy and its frozen VecNormalize statistics as a policy.

Only the run folder's safe files are loaded (``.pt`` weights, ``.npz`` statistics:
:mod:`prosthesis_agents.safe_format`); SB3's pickles (``model.zip``, ``vecnormalize.pkl``) only with
``trust_pickles`` (``--trust-pickles``), for folders written before the safe files existed.

A run trained with VecNormalize is refused when its statistics are missing or do not match
(:func:`load_policy`); ``normalize=False`` (``prosthesis evaluate --no-normalize``) evaluates it on
raw observations on purpose.  stable-baselines3 is imported only when a model or its statistics
are loaded.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import sys
from typing import Any, Optional

import numpy as np

from prosthesis_env.config import ConfigError
from prosthesis_env.errors import UsageError

from .run_config import load_yaml
from .run_files import RunPaths
from .safe_format import (
    architecture_of_config,
    build_policy,
    legacy_refusal,
    load_statistics,
    load_weights,
    statistics_file,
    weights_file,
)


class ObsNormalizer:
    """The observation half of a VecNormalize, frozen (``training=False``): exactly
    ``clip((obs - mean) / sqrt(var + eps), ±clip_obs)`` as float32."""

    def __init__(self, mean, var, epsilon: float, clip_obs: float):
        self.mean = np.array(mean, dtype=np.float64)
        self.var = np.array(var, dtype=np.float64)
        self.epsilon = float(epsilon)
        self.clip_obs = float(clip_obs)

    @classmethod
    def from_vecnormalize(cls, vn) -> Optional[ObsNormalizer]:
        if vn is None or not getattr(vn, "norm_obs", False):
            return None
        return cls(vn.obs_rms.mean, vn.obs_rms.var, vn.epsilon, vn.clip_obs)

    def __call__(self, obs):
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs,
                       self.clip_obs).astype(np.float32)


class SB3Policy:
    """A stable-baselines3 model (+ its frozen observation normaliser) as a policy."""

    def __init__(self, model, normalizer: Optional[ObsNormalizer] = None, name: str = "agent"):
        self.model = model
        self.normalizer = normalizer
        self.name = name

    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        o = np.asarray(obs, dtype=np.float32)
        if self.normalizer is not None:
            o = self.normalizer(o)
        action, _ = self.model.predict(o, deterministic=deterministic)
        return action, None


@dataclasses.dataclass
class LoadedPolicy:
    policy: SB3Policy
    label: str
    model_path: pathlib.Path
    vecnormalize_path: Optional[pathlib.Path]
    config: Optional[dict[str, Any]]  # the run's resolved config.yaml, if found


def _vecnormalize_for(model_path: pathlib.Path, in_run: bool) -> pathlib.Path:
    """The statistics file (``.pkl``; its safe twin is the same name in ``.npz``) saved with
    ``model_path`` (``.zip`` or ``.pt``); outside a run folder (``in_run`` false) a
    ``vecnormalize.*`` beside a model that has no file of its own."""
    stem, d = model_path.stem, model_path.parent
    own = {"model": d / "vecnormalize.pkl", "best_model": d / "best_vecnormalize.pkl"}.get(
        stem, d / f"{stem}_vecnormalize.pkl")
    has = lambda p: p.is_file() or p.with_suffix(".npz").is_file()  # noqa: E731
    if in_run or has(own) or not has(d / "vecnormalize.pkl"):
        return own
    return d / "vecnormalize.pkl"


def _config_for(model_path: pathlib.Path) -> Optional[dict[str, Any]]:
    for d in (model_path.parent, model_path.parent.parent):
        p = d / "config.yaml"
        if p.is_file():
            return load_yaml(p)
    return None


def load_model(path: pathlib.Path, **kwargs):
    """``PPO.load(path, **kwargs)``; a file that is not a loadable model is a UsageError naming it."""
    from stable_baselines3 import PPO

    try:
        return PPO.load(str(path), **kwargs)
    except Exception as exc:  # a truncated or foreign file fails anywhere inside zipfile / torch / pickle
        raise UsageError(f"{path}: not a loadable stable-baselines3 PPO model "
                         f"({type(exc).__name__}: {str(exc)[:120]})") from None


def load_vecnormalize(path: pathlib.Path, obs_shape: tuple[int, ...]):
    """The VecNormalize pickled in ``path``, checked: it unpickles, is a VecNormalize, and its
    observation statistics have ``obs_shape``.  Anything else is a UsageError naming the file."""
    import pickle

    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with open(path, "rb") as fh:
            vn = pickle.load(fh)
    except Exception as exc:  # unpickling a corrupt file raises nearly any exception type
        raise UsageError(f"{path}: not readable VecNormalize statistics ({type(exc).__name__}: "
                         f"{str(exc)[:120]})") from None
    if not isinstance(vn, VecNormalize):
        raise UsageError(f"{path}: holds a {type(vn).__name__}, not VecNormalize statistics")
    shape = tuple(np.shape(vn.obs_rms.mean))
    if shape != tuple(obs_shape):
        raise UsageError(f"{path}: observation statistics of shape {shape}, the model's observations "
                         f"are {tuple(obs_shape)}")
    return vn


def _model_file(target: pathlib.Path, which: str) -> tuple[pathlib.Path, str]:
    """The model ``.zip`` (its weights: the ``.pt`` of the same name) of a run folder or a file."""
    if target.is_file():
        return target, target.stem
    if not target.is_dir():
        raise ConfigError(f"evaluate: {target} is neither a run folder nor a model .zip / .pt")
    paths = RunPaths(target)
    latest = paths.read_latest_checkpoint() or paths.read_manifest()
    ckpt = paths.in_checkpoints(latest.get("model")) if latest else None
    exists = lambda p: p is not None and (p.is_file() or weights_file(p).is_file())  # noqa: E731
    ckpt = ckpt if exists(ckpt) else None
    if which == "best" and exists(paths.best_model):
        return paths.best_model, f"{target.name}[best]"
    if which == "checkpoint" and ckpt is not None:
        return ckpt, f"{target.name}[step {latest['step']}]"
    if which in ("final", "best") and exists(paths.model):
        if which == "best":
            print(f"evaluate: {target} has no best_model.zip; using model.zip", file=sys.stderr)
        return paths.model, target.name
    if ckpt is not None:
        print(f"evaluate: {target} has no {which} model (unfinished run?); using its last checkpoint, "
              f"step {latest['step']}", file=sys.stderr)
        return ckpt, f"{target.name}[step {latest['step']}]"
    raise ConfigError(f"evaluate: {target} holds no model (model.zip, best_model.zip or a checkpoint)")


def _safe_policy(weights: pathlib.Path, config: Optional[dict[str, Any]]):
    """The policy of a weights file, on the network of the run's config (else the file's own)."""
    data = load_weights(weights)
    arch = None
    if config is not None and isinstance(config.get("ppo"), dict):
        try:
            from .run_config import PPOConfig, apply_mapping

            arch = architecture_of_config(apply_mapping(PPOConfig(), config["ppo"], prefix="ppo."))
        except ConfigError as exc:
            raise UsageError(f"evaluate: {weights}: the run's config.yaml: {exc}") from None
        if arch != data["architecture"]:
            raise UsageError(f"evaluate: {weights}: its network {data['architecture']} is not the one of the run's "
                             f"config.yaml {arch}")
    try:
        return build_policy(data, arch)
    except UsageError as exc:
        raise UsageError(f"{weights}: {exc}") from None


def load_policy(target: str | os.PathLike, which: str = "final", normalize: bool = True,
                trust_pickles: bool = False) -> LoadedPolicy:
    """A run folder (``which``: final model.zip, best best_model.zip, checkpoint: the last one) or a
    model file, with the VecNormalize statistics saved with it, loaded from the safe files only
    (``X.pt`` and ``Y.npz``, :mod:`prosthesis_agents.safe_format`: no code runs).  A model that has
    only SB3's pickles (an older run folder) is refused with one line, unless ``trust_pickles``.

    In a run folder whose ``config.yaml`` says ``vecnormalize.enabled: true`` the statistics must be
    there and match; a bare model file uses a statistics file beside it when there is one.
    ``normalize=False`` evaluates on raw observations on purpose."""
    model_path, label = _model_file(pathlib.Path(target), which)
    config = _config_for(model_path)
    weights = weights_file(model_path)
    safe = weights.is_file()
    if not safe and not trust_pickles:
        raise UsageError(f"evaluate: {legacy_refusal(model_path, model_path.parent)}")
    if safe:
        model = _safe_policy(weights, config)
        model_path = weights
    else:
        model = load_model(model_path, device="cpu")
    vn_path = _vecnormalize_for(model_path, in_run=config is not None)
    vn_safe = statistics_file(vn_path)
    present = vn_safe.is_file() if safe else vn_path.is_file()
    enabled = ((config.get("vecnormalize") or {}).get("enabled", True) if config is not None else present)
    normalizer = None
    if not normalize or not enabled:
        return LoadedPolicy(SB3Policy(model, None, name=label), label, model_path, None, config)
    shown = vn_safe if safe else vn_path
    if not present:
        raise UsageError(f"evaluate: {shown} is missing, and the run was trained with VecNormalize "
                         "(config.yaml: vecnormalize.enabled true); restore it, or pass --no-normalize "
                         "to evaluate on raw observations")
    if safe:
        stats = load_statistics(vn_safe, model.observation_space.shape)
        if stats["norm_obs"]:
            normalizer = ObsNormalizer(stats["obs_mean"], stats["obs_var"], stats["epsilon"], stats["clip_obs"])
    else:
        normalizer = ObsNormalizer.from_vecnormalize(load_vecnormalize(vn_path, model.observation_space.shape))
    return LoadedPolicy(SB3Policy(model, normalizer, name=label), label, model_path, shown, config)
