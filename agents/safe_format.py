"""The run folder's safe format: a policy and its normalisation statistics as data, loaded without
running code.

A pickle (``vecnormalize.pkl``) and stable-baselines3's ``model.zip`` (its ``data`` entries are
cloudpickled: ``clip_range``, ``lr_schedule``, the spaces) can run any code when they are loaded,
so a run folder from elsewhere would have to be trusted like a program.  Beside each of them the
trainer writes the same content as plain data, and every loader of this package reads only that:

* ``X.pt`` beside ``X.zip``: ``torch.save`` of a dict of tensors, numbers, strings and lists (the
  policy's ``state_dict``, the optimiser's, ``num_timesteps``, the observation and action spaces'
  bounds, the network's description), read with ``torch.load(..., weights_only=True)``, which
  refuses anything but those types;
* ``Y.npz`` beside ``Y.pkl``: the VecNormalize running means, variances and counts and its
  settings as numpy arrays, read with ``numpy.load(..., allow_pickle=False)``.

The network is rebuilt from its description (``net_arch``, ``activation_fn``, ``log_std_init``,
``ortho_init``, ``use_sde``: the run's ``config.yaml`` says the same; a resume checks that they
agree) and the weights are loaded into it.  The pickles stay for SB3's own tools
(``PPO.load("model.zip")``); a folder that has only them (written before this format) is loaded
only with ``--trust-pickles`` (:data:`TRUST_FLAG`).
"""

from __future__ import annotations

import pathlib
from collections.abc import Mapping
from typing import Any, Optional

import numpy as np

from prosthesis_env.errors import UsageError

from .run_files import atomic_save

__all__ = ["FORMAT", "TRUST_FLAG", "weights_file", "statistics_file", "save_weights", "load_weights",
           "save_statistics", "load_statistics", "architecture_of_config", "build_policy", "space_of",
           "apply_statistics", "legacy_refusal"]

FORMAT = "prosthesis-ppo/1"
#: The option of ``train`` and ``evaluate`` that accepts loading an older folder's pickles.
TRUST_FLAG = "--trust-pickles"

_ACTIVATIONS = {"Tanh": "tanh", "ReLU": "relu", "ELU": "elu", "LeakyReLU": "leaky_relu"}
_STAT_KEYS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count", "norm_obs", "norm_reward",
              "clip_obs", "clip_reward", "gamma", "epsilon")


def weights_file(model_zip: pathlib.Path) -> pathlib.Path:
    """``model.zip`` -> ``model.pt`` (its weights, as data)."""
    return pathlib.Path(model_zip).with_suffix(".pt")


def statistics_file(vn_pkl: pathlib.Path) -> pathlib.Path:
    """``vecnormalize.pkl`` -> ``vecnormalize.npz`` (its statistics, as data)."""
    return pathlib.Path(vn_pkl).with_suffix(".npz")


def legacy_refusal(what: pathlib.Path, folder: pathlib.Path) -> str:
    """The one line that refuses a pickle-only file."""
    import shlex

    return (f"{what}: written before run folders held their models as data: only pickles, and loading a "
            f"pickle can run any code it carries; if you trust where {folder} came from, pass {TRUST_FLAG}, "
            f"or convert it once: python -m prosthesis_agents.safe_format {shlex.quote(str(folder))} "
            "(docs/run_folders.md)")


# ---- the policy ----------------------------------------------------------------------------------


def _space(space) -> dict[str, Any]:
    import torch

    return {"low": torch.as_tensor(np.asarray(space.low)), "high": torch.as_tensor(np.asarray(space.high)),
            "dtype": str(np.dtype(space.dtype))}


def space_of(d: Mapping[str, Any]):
    """The ``gymnasium.spaces.Box`` saved by :func:`save_weights`."""
    from gymnasium import spaces

    dtype = np.dtype(str(d["dtype"]))
    return spaces.Box(low=np.asarray(d["low"].numpy(), dtype=dtype), high=np.asarray(d["high"].numpy(), dtype=dtype),
                      dtype=dtype)


def _architecture(model) -> dict[str, Any]:
    pk = model.policy_kwargs
    act = pk.get("activation_fn")
    return {"net_arch": [int(n) for n in pk.get("net_arch", [64, 64])],
            "activation_fn": _ACTIVATIONS.get(getattr(act, "__name__", ""), "tanh"),
            "log_std_init": float(pk.get("log_std_init", 0.0)), "ortho_init": bool(pk.get("ortho_init", True)),
            "use_sde": bool(model.use_sde)}


def architecture_of_config(ppo) -> dict[str, Any]:
    """The network a run config's ``ppo:`` describes (:class:`~prosthesis_agents.run_config.PPOConfig`)."""
    return {"net_arch": [int(n) for n in ppo.net_arch], "activation_fn": ppo.activation_fn,
            "log_std_init": float(ppo.log_std_init), "ortho_init": bool(ppo.ortho_init), "use_sde": bool(ppo.use_sde)}


def save_weights(model, path: pathlib.Path) -> None:
    """The PPO model's policy and optimiser state, its step counter and spaces, as data."""
    import torch

    data = {"format": FORMAT, "num_timesteps": int(model.num_timesteps), "n_updates": int(model._n_updates),
            "observation_space": _space(model.observation_space), "action_space": _space(model.action_space),
            "architecture": _architecture(model), "policy": model.policy.state_dict(),
            "optimizer": model.policy.optimizer.state_dict()}
    atomic_save(path, lambda fh: torch.save(data, fh))


def load_weights(path: pathlib.Path) -> dict[str, Any]:
    """What :func:`save_weights` wrote, read with ``weights_only=True`` (no object but tensors,
    numbers, strings, lists and dicts is built); anything else is a UsageError naming the file."""
    import torch

    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # a truncated, foreign or object-carrying file fails anywhere in torch's reader
        raise UsageError(f"{path}: not a loadable weights file ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0][:120] if str(exc) else ''})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise UsageError(f"{path}: not a weights file of this package (format {FORMAT})")
    try:
        arch = data["architecture"]
        ok = (isinstance(data["policy"], Mapping) and isinstance(data["optimizer"], Mapping)
              and isinstance(data["num_timesteps"], int) and data["num_timesteps"] >= 0
              and isinstance(arch["net_arch"], list) and arch["activation_fn"] in _ACTIVATIONS.values())
        space_of(data["observation_space"])
        space_of(data["action_space"])
    except (KeyError, TypeError, ValueError, AttributeError):
        ok = False
    if not ok:
        raise UsageError(f"{path}: a weights file with missing or malformed entries")
    return data


def build_policy(data: Mapping[str, Any], arch: Optional[Mapping[str, Any]] = None, device: str = "cpu"):
    """The SB3 ``ActorCriticPolicy`` of ``arch`` (default: the file's own description) on the saved
    spaces, its weights loaded (a network of other shapes is a UsageError), in evaluation mode."""
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    arch = dict(arch if arch is not None else data["architecture"])
    activation = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU, "elu": torch.nn.ELU,
                  "leaky_relu": torch.nn.LeakyReLU}[arch["activation_fn"]]
    policy = ActorCriticPolicy(space_of(data["observation_space"]), space_of(data["action_space"]), lambda _: 0.0,
                               net_arch=list(arch["net_arch"]), activation_fn=activation,
                               log_std_init=arch["log_std_init"], ortho_init=arch["ortho_init"],
                               use_sde=arch["use_sde"])
    try:
        policy.load_state_dict(data["policy"])
    except (RuntimeError, KeyError, TypeError) as exc:
        raise UsageError(f"the saved weights do not fit the network {arch} "
                         f"({str(exc).splitlines()[0][:120]})") from None
    policy.set_training_mode(False)
    return policy.to(device)


# ---- the normalisation statistics ----------------------------------------------------------------


def save_statistics(vn, path: pathlib.Path) -> None:
    """A VecNormalize's running statistics and settings as numpy arrays (``np.savez``)."""
    arrays = {"format": np.array(FORMAT),
              "obs_mean": np.asarray(vn.obs_rms.mean, dtype=np.float64),
              "obs_var": np.asarray(vn.obs_rms.var, dtype=np.float64),
              "obs_count": np.float64(vn.obs_rms.count),
              "ret_mean": np.asarray(vn.ret_rms.mean, dtype=np.float64),
              "ret_var": np.asarray(vn.ret_rms.var, dtype=np.float64),
              "ret_count": np.float64(vn.ret_rms.count),
              "norm_obs": np.bool_(vn.norm_obs), "norm_reward": np.bool_(vn.norm_reward),
              "clip_obs": np.float64(vn.clip_obs), "clip_reward": np.float64(vn.clip_reward),
              "gamma": np.float64(vn.gamma), "epsilon": np.float64(vn.epsilon)}
    atomic_save(path, lambda fh: np.savez(fh, **arrays))


def load_statistics(path: pathlib.Path, obs_shape: tuple[int, ...]) -> dict[str, Any]:
    """What :func:`save_statistics` wrote (``allow_pickle=False``: arrays only), checked: every
    entry there, the observation statistics of ``obs_shape``, finite, variances >= 0."""
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except Exception as exc:  # not a zip, truncated, an object array: numpy raises many types
        raise UsageError(f"{path}: not readable VecNormalize statistics ({type(exc).__name__}: "
                         f"{str(exc)[:120]})") from None
    missing = [k for k in _STAT_KEYS if k not in d]
    if missing or str(d.get("format")) != FORMAT:
        raise UsageError(f"{path}: holds no VecNormalize statistics of this package (missing: "
                         f"{', '.join(missing) or 'format'})")
    shape = tuple(d["obs_mean"].shape)
    if shape != tuple(obs_shape) or d["obs_var"].shape != shape:
        raise UsageError(f"{path}: observation statistics of shape {shape}, the model's observations "
                         f"are {tuple(obs_shape)}")
    numbers = [d[k] for k in _STAT_KEYS if k not in ("norm_obs", "norm_reward")]
    if not all(np.all(np.isfinite(v)) for v in numbers) or np.any(d["obs_var"] < 0) or np.any(d["ret_var"] < 0):
        raise UsageError(f"{path}: VecNormalize statistics that are not finite, or a negative variance")
    out = {k: d[k] for k in _STAT_KEYS}
    for k in ("norm_obs", "norm_reward"):
        out[k] = bool(d[k])
    for k in ("obs_count", "ret_count", "clip_obs", "clip_reward", "gamma", "epsilon"):
        out[k] = float(d[k])
    return out


def apply_statistics(vn, stats: Mapping[str, Any]) -> None:
    """Set a fresh VecNormalize's running statistics to the loaded ``stats``."""
    vn.obs_rms.mean = np.array(stats["obs_mean"], dtype=np.float64)
    vn.obs_rms.var = np.array(stats["obs_var"], dtype=np.float64)
    vn.obs_rms.count = float(stats["obs_count"])
    vn.ret_rms.mean = np.array(stats["ret_mean"], dtype=np.float64)
    vn.ret_rms.var = np.array(stats["ret_var"], dtype=np.float64)
    vn.ret_rms.count = float(stats["ret_count"])


# ---- converting an older folder ------------------------------------------------------------------


def convert_run_folder(root: pathlib.Path) -> list[pathlib.Path]:
    """Write the safe files of a run folder an older version wrote (SB3's pickles only): for every
    ``*.zip`` model its ``.pt``, for every VecNormalize ``*.pkl`` its ``.npz``, and the names in
    ``checkpoints/latest.json``.  This unpickles them: only for a folder you trust.  Returns the
    files written."""
    import pickle

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from .run_files import RunPaths, atomic_write_json

    paths = RunPaths(pathlib.Path(root))
    written = []
    for folder in (paths.root, paths.checkpoints):
        if not folder.is_dir():
            continue
        for model_zip in sorted(folder.glob("*.zip")):
            if not weights_file(model_zip).is_file():
                save_weights(PPO.load(str(model_zip), device="cpu"), weights_file(model_zip))
                written.append(weights_file(model_zip))
        for pkl in sorted(folder.glob("*vecnormalize.pkl")):
            if not statistics_file(pkl).is_file():
                with open(pkl, "rb") as fh:
                    vn = pickle.load(fh)
                if not isinstance(vn, VecNormalize):
                    raise UsageError(f"{pkl}: holds a {type(vn).__name__}, not VecNormalize statistics")
                save_statistics(vn, statistics_file(pkl))
                written.append(statistics_file(pkl))
    manifest = paths.read_manifest()
    if manifest is not None and not manifest.get("weights"):
        vn = manifest.get("vecnormalize")
        manifest = {"step": manifest["step"], "weights": weights_file(pathlib.Path(manifest["model"])).name,
                    "statistics": statistics_file(pathlib.Path(vn)).name if vn else None,
                    **{k: v for k, v in manifest.items() if k != "step"}}
        atomic_write_json(paths.latest_checkpoint, manifest)
        written.append(paths.latest_checkpoint)
    return written


def main(argv: Optional[list[str]] = None) -> int:
    """``python -m prosthesis_agents.safe_format RUN [RUN ...]``: :func:`convert_run_folder`."""
    import argparse
    import sys

    p = argparse.ArgumentParser(prog="python -m prosthesis_agents.safe_format",
                                description="Write the safe files (.pt, .npz) of run folders that hold only SB3's "
                                            "pickles. This unpickles them: only for folders you trust.")
    p.add_argument("runs", nargs="+", metavar="RUN_DIR")
    args = p.parse_args(argv)
    for run in args.runs:
        if not pathlib.Path(run).is_dir():
            print(f"{p.prog}: {run}: no such run folder", file=sys.stderr)
            return 2
        try:
            files = convert_run_folder(pathlib.Path(run))
        except UsageError as exc:
            print(f"{p.prog}: {exc}", file=sys.stderr)
            return 2
        print(f"{run}: wrote {len(files)} file(s)" + "".join(f"\n  {f}" for f in files))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
