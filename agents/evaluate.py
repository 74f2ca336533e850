"""``prosthesis evaluate``: saved policies and the classical controllers, side by side, like for like.

Examples::

    prosthesis evaluate runs/quickstart                          # the run's final model, 20 episodes
    prosthesis evaluate runs/quickstart --controller constant    # beside the paper's passive device
    prosthesis evaluate --controller constant --controller fsm   # classical controllers only
    prosthesis evaluate runs/a runs/b --controller constant --json --plot cmp.png

Every policy — a trained model (its VecNormalize statistics applied to the observation) or a
classical controller from :mod:`prosthesis_agents.baselines` — is an object with
``predict(obs, deterministic=True) -> (action, None)`` and runs through the same episode loop
(:func:`run_episodes`) on the same env with the same episode seeds (episode ``i`` resets with
``seed + i``), so the numbers compare like for like.  A run trained with VecNormalize is refused
when its statistics are missing or do not match (:func:`load_policy`); ``--no-normalize`` evaluates
it on raw observations on purpose.  Actions are deterministic unless
``--stochastic``.

Per episode it records the return, the length, whether it failed (``info["fell"]`` or
``info["over_compressed"]`` on any step), whether the physics failed (``info["physics_error"]``),
every ``info["reward_*"]`` term summed over the episode, and the episode-end metrics: the numeric
entries of ``info["gait_metrics"]`` (or ``info["episode_metrics"]``) of the final step, and the
scalars of :data:`EPISODE_END_KEYS` when the final ``info`` carries them (the drop env's peak
filtered stump deceleration ``peak_stump_decel_g``, its maximum spring compression).  The table
gives mean ± sd (sample standard deviation) over the episodes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import pathlib
import sys
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any, Optional

import numpy as np

from prosthesis_env import strict_json
from prosthesis_env.atomic import atomic_path
from prosthesis_env.errors import UsageError
from prosthesis_env.model.config import ConfigError, load_yaml, parse_assignments

from . import config as cfgmod
from .baselines import BASELINE_NAMES, make_baseline

__all__ = [
    "EPISODE_END_KEYS",
    "EpisodeResult",
    "ObsNormalizer",
    "SB3Policy",
    "LoadedPolicy",
    "load_policy",
    "load_model",
    "load_vecnormalize",
    "run_episode",
    "run_episodes",
    "summarize",
    "format_table",
    "format_number",
    "plot_evaluation",
    "record_video",
    "add_cli",
    "run",
]

#: Scalars of the final ``info`` reported per episode when present.
EPISODE_END_KEYS = ("peak_stump_decel_g", "max_compression_fraction")
#: Dicts of numeric episode metrics an env may put in the final ``info``.
METRIC_DICT_KEYS = ("gait_metrics", "episode_metrics")
#: Per-step ``info`` signals the trajectory plot prefers (the first one present is drawn).
PLOT_SIGNALS = ("stump_decel_g", "stump_accel_axial_g", "stump_accel_g", "compression_fraction")


# ---- one episode ---------------------------------------------------------------------------------


@dataclasses.dataclass
class EpisodeResult:
    """What one episode gave (``trajectory`` only for recorded episodes)."""

    seed: int
    episode_return: float
    length: int
    failed: bool
    physics_error: Optional[str]
    reward_terms: dict[str, float]
    metrics: dict[str, float]
    trajectory: Optional[dict[str, Any]] = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "return": self.episode_return,
            "length": self.length,
            "failed": self.failed,
            "physics_error": self.physics_error,
            "reward_terms": dict(self.reward_terms),
            "metrics": dict(self.metrics),
        }


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating, bool, np.bool_)) and not isinstance(v, str)


def _numeric_leaves(d: Mapping[str, Any], prefix: str = "") -> dict[str, float]:
    out = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(_numeric_leaves(v, f"{prefix}{k}."))
        elif _is_number(v):
            out[f"{prefix}{k}"] = float(v)
    return out


def episode_end_metrics(info: Mapping[str, Any]) -> dict[str, float]:
    """The numeric episode-end metrics of a final ``info`` (see the module docstring)."""
    out: dict[str, float] = {}
    for key in EPISODE_END_KEYS:
        v = info.get(key)
        if _is_number(v):
            out[key] = float(v)
    for key in METRIC_DICT_KEYS:
        d = info.get(key)
        if isinstance(d, Mapping):
            out.update(_numeric_leaves(d))
    return out


def run_episode(env, policy, seed: int, deterministic: bool = True, record: bool = False) -> EpisodeResult:
    """Run one episode of ``policy`` on ``env`` from ``env.reset(seed=seed)``."""
    obs, info = env.reset(seed=int(seed))
    reset = getattr(policy, "reset", None)
    if callable(reset):
        reset()
    ret = 0.0
    length = 0
    failed = False
    physics_error = None
    terms: dict[str, float] = {}
    traj: Optional[dict[str, Any]] = {"time": [], "action": [], "reward": [], "signals": {}} if record else None
    dt = float(getattr(env.unwrapped, "control_period_s", getattr(env.unwrapped, "dt", 1.0)))
    while True:
        action, _ = policy.predict(obs, deterministic=deterministic)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += float(reward)
        length += 1
        for k, v in info.items():
            if k.startswith("reward_") and _is_number(v):
                terms[k] = terms.get(k, 0.0) + float(v)
        if info.get("fell") or info.get("over_compressed"):
            failed = True
        if info.get("physics_error"):
            physics_error = str(info["physics_error"])
        if traj is not None:
            t = info.get("time_s")
            traj["time"].append(float(t) if _is_number(t) else length * dt)
            traj["action"].append(np.asarray(action, dtype=float).reshape(-1).tolist())
            traj["reward"].append(float(reward))
            for k, v in info.items():
                if _is_number(v) and not k.startswith("reward_"):
                    traj["signals"].setdefault(k, [math.nan] * (length - 1)).append(float(v))
                elif k in traj["signals"]:
                    traj["signals"][k].append(math.nan)
            for series in traj["signals"].values():  # keys absent this step
                if len(series) < length:
                    series.append(math.nan)
        if terminated or truncated:
            break
    return EpisodeResult(int(seed), ret, length, failed, physics_error, terms, episode_end_metrics(info), traj)


def run_episodes(env, policy, n: int, seed: int = 0, deterministic: bool = True,
                 record_first: bool = False) -> list[EpisodeResult]:
    """``n`` episodes with seeds ``seed, seed + 1, ...`` (the first one recorded if asked)."""
    return [run_episode(env, policy, seed + i, deterministic, record=record_first and i == 0) for i in range(n)]


# ---- aggregation ---------------------------------------------------------------------------------


def _stats(values: Sequence[float]) -> dict[str, Any]:
    a = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if a.size == 0:
        return {"mean": None, "sd": None, "min": None, "max": None, "n": 0}
    return {
        "mean": float(a.mean()),
        "sd": float(a.std(ddof=1)) if a.size > 1 else 0.0,
        "min": float(a.min()),
        "max": float(a.max()),
        "n": int(a.size),
    }


def summarize(results: Sequence[EpisodeResult]) -> dict[str, Any]:
    """Mean, sd, min, max over the episodes of every number (generic over the keys that appear)."""
    n = len(results)
    term_keys: list[str] = []
    metric_keys: list[str] = []
    for r in results:
        term_keys += [k for k in r.reward_terms if k not in term_keys]
        metric_keys += [k for k in r.metrics if k not in metric_keys]
    n_fail = sum(r.failed for r in results)
    n_phys = sum(r.physics_error is not None for r in results)
    return {
        "episodes": n,
        "return": _stats([r.episode_return for r in results]),
        "length": _stats([r.length for r in results]),
        "failures": {"count": n_fail, "rate": n_fail / n if n else None},
        "physics_errors": {"count": n_phys, "rate": n_phys / n if n else None},
        "reward_terms": {k: _stats([r.reward_terms.get(k, 0.0) for r in results]) for k in term_keys},
        "metrics": {k: _stats([r.metrics.get(k, math.nan) for r in results]) for k in metric_keys},
        "per_episode": [r.to_dict() for r in results],
    }


def format_number(x: Optional[float]) -> str:
    """A table cell's number: 1 decimal from 1000 up, else 3; None is '-'."""
    if x is None:
        return "-"
    return f"{x:.1f}" if abs(x) >= 1000 else f"{x:.3f}"


def _cell(s: Mapping[str, Any]) -> str:
    if s.get("n", 1) == 0 or s.get("mean") is None:
        return "-"
    return f"{format_number(s['mean'])} ± {format_number(s['sd'])}"


def format_table(summaries: Mapping[str, Mapping[str, Any]], title: str = "") -> str:
    """Rows: quantities; columns: policies; cells: mean ± sd over the episodes."""
    labels = list(summaries)
    rows: list[tuple[str, list[str]]] = []

    def add(name, fn):
        rows.append((name, [fn(summaries[l]) for l in labels]))

    add("return", lambda s: _cell(s["return"]))
    add("episode length (steps)", lambda s: _cell(s["length"]))
    add("failures (fell / over-compressed)", lambda s: f"{s['failures']['count']}/{s['episodes']}")
    add("physics errors", lambda s: f"{s['physics_errors']['count']}/{s['episodes']}")
    keys: list[str] = []
    for s in summaries.values():
        keys += [k for k in s["reward_terms"] if k not in keys]
    for k in keys:
        add(f"  {k}", lambda s, k=k: _cell(s["reward_terms"][k]) if k in s["reward_terms"] else "-")
    mkeys: list[str] = []
    for s in summaries.values():
        mkeys += [k for k in s["metrics"] if k not in mkeys]
    for k in mkeys:
        add(k, lambda s, k=k: _cell(s["metrics"][k]) if k in s["metrics"] else "-")
    w0 = max([len(r[0]) for r in rows] + [8])
    widths = [max([len(l)] + [len(r[1][i]) for r in rows]) for i, l in enumerate(labels)]
    lines = []
    if title:
        lines.append(title)
    lines.append("  ".join([" " * w0] + [l.rjust(w) for l, w in zip(labels, widths)]))
    lines.append("  ".join(["-" * w0] + ["-" * w for w in widths]))
    for name, cells in rows:
        lines.append("  ".join([name.ljust(w0)] + [c.rjust(w) for c, w in zip(cells, widths)]))
    return "\n".join(lines)


# ---- trained policies ----------------------------------------------------------------------------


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
    """The statistics file saved with ``model_path``; outside a run folder (``in_run`` false) a
    ``vecnormalize.pkl`` beside a model that has no file of its own."""
    stem, d = model_path.stem, model_path.parent
    own = {"model": d / "vecnormalize.pkl", "best_model": d / "best_vecnormalize.pkl"}.get(
        stem, d / f"{stem}_vecnormalize.pkl")
    if in_run or own.is_file() or not (d / "vecnormalize.pkl").is_file():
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
    if target.is_file():
        return target, target.stem
    if not target.is_dir():
        raise ConfigError(f"evaluate: {target} is neither a run folder nor a model .zip")
    paths = cfgmod.RunPaths(target)
    latest = paths.read_latest_checkpoint()
    ckpt = paths.checkpoints / latest["model"] if latest else None
    if which == "best" and paths.best_model.is_file():
        return paths.best_model, f"{target.name}[best]"
    if which == "checkpoint" and ckpt is not None:
        return ckpt, f"{target.name}[step {latest['step']}]"
    if which in ("final", "best") and paths.model.is_file():
        if which == "best":
            print(f"evaluate: {target} has no best_model.zip; using model.zip", file=sys.stderr)
        return paths.model, target.name
    if ckpt is not None:
        print(f"evaluate: {target} has no {which} model (unfinished run?); using its last checkpoint, "
              f"step {latest['step']}", file=sys.stderr)
        return ckpt, f"{target.name}[step {latest['step']}]"
    raise ConfigError(f"evaluate: {target} holds no model (model.zip, best_model.zip or a checkpoint)")


def load_policy(target: str | os.PathLike, which: str = "final", normalize: bool = True) -> LoadedPolicy:
    """A run folder (``which``: final model.zip, best best_model.zip, checkpoint: the last one) or a
    model ``.zip``, with the VecNormalize statistics saved with it.

    In a run folder whose ``config.yaml`` says ``vecnormalize.enabled: true`` the statistics must be
    there and match (:func:`load_vecnormalize`); a bare model ``.zip`` uses a statistics file beside
    it when there is one.  ``normalize=False`` evaluates on raw observations on purpose."""
    model_path, label = _model_file(pathlib.Path(target), which)
    config = _config_for(model_path)
    model = load_model(model_path, device="cpu")
    vn_path = _vecnormalize_for(model_path, in_run=config is not None)
    enabled = ((config.get("vecnormalize") or {}).get("enabled", True) if config is not None
               else vn_path.is_file())
    normalizer = None
    if not normalize:
        vn_path = None
    elif enabled:
        if not vn_path.is_file():
            raise UsageError(f"evaluate: {vn_path} is missing, and the run was trained with VecNormalize "
                             "(config.yaml: vecnormalize.enabled true); restore it, or pass --no-normalize "
                             "to evaluate on raw observations")
        normalizer = ObsNormalizer.from_vecnormalize(load_vecnormalize(vn_path, model.observation_space.shape))
    else:
        vn_path = None
    return LoadedPolicy(SB3Policy(model, normalizer, name=label), label, model_path, vn_path, config)


# ---- plot and video ------------------------------------------------------------------------------


_atomic_path = atomic_path  # the shared implementation (prosthesis_env.atomic)


def plot_evaluation(results: Mapping[str, Sequence[EpisodeResult]], path, title: str = "") -> None:
    """Per-episode returns (bars per policy) and, for the first (recorded) episode of each policy,
    the action and the key signal (:data:`PLOT_SIGNALS`) against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(results)
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), constrained_layout=True)
    ax = axes[0]
    n = max(len(r) for r in results.values())
    width = 0.8 / max(len(labels), 1)
    for j, label in enumerate(labels):
        rets = [r.episode_return for r in results[label]]
        ax.bar(np.arange(len(rets)) + (j - (len(labels) - 1) / 2) * width, rets, width, label=label)
    ax.set_xlabel("episode (seed offset)")
    ax.set_ylabel("return")
    ax.set_xticks(range(n))
    ax.legend(fontsize="small")
    ax.set_title(title or "evaluation")
    signal = None
    for label in labels:
        tr = results[label][0].trajectory if results[label] else None
        if tr is None:
            continue
        if signal is None:
            signal = next((s for s in PLOT_SIGNALS if s in tr["signals"]), None)
        t = np.asarray(tr["time"])
        a = np.asarray(tr["action"])
        for i in range(a.shape[1]):
            axes[1].plot(t, a[:, i], label=f"{label}" + (f" a[{i}]" if a.shape[1] > 1 else ""))
        y = np.asarray(tr["signals"][signal]) if signal else np.asarray(tr["reward"])
        axes[2].plot(t, y, label=label)
    axes[1].set_ylabel("action (episode 0)")
    axes[1].set_ylim(-1.05, 1.05)
    axes[1].legend(fontsize="small")
    axes[2].set_ylabel(signal or "reward")
    axes[2].set_xlabel("time (s)")
    axes[2].legend(fontsize="small")
    with _atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format=pathlib.Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)


def _env_render_modes(env_id: str) -> list[str]:
    import gymnasium as gym

    spec = gym.spec(env_id)
    ep = spec.entry_point
    if isinstance(ep, str):
        from gymnasium.envs.registration import load_env_creator

        ep = load_env_creator(ep)
    return list(getattr(ep, "metadata", {}).get("render_modes", []))


def record_video(env_id: str, env_kwargs: Mapping[str, Any], policy, seed: int, path,
                 deterministic: bool = True) -> Optional[str]:
    """One episode rendered with ``render_mode="rgb_array"`` into an MP4, frame by frame (nothing
    held in memory).  Returns None on success, else the reason it was skipped (the env does not
    render, no MP4 writer installed, the writer failed)."""
    modes = _env_render_modes(env_id)
    if "rgb_array" not in modes:
        return f"{env_id} does not render (its render_modes: {modes or 'none'}); no video written"
    open_writer = _mp4_writer()
    if open_writer is None:
        return ("no MP4 writer: pip install imageio imageio-ffmpeg (or put ffmpeg on PATH for "
                "matplotlib); no video written")
    env = cfgmod.make_env(env_id, env_kwargs, render_mode="rgb_array")
    fps = int(env.unwrapped.metadata.get("render_fps", 30))
    try:
        with _atomic_path(path) as tmp:
            obs, _ = env.reset(seed=seed)
            if callable(getattr(policy, "reset", None)):
                policy.reset()
            append, close = open_writer(tmp, fps)
            try:
                append(env.render())
                while True:
                    action, _ = policy.predict(obs, deterministic=deterministic)
                    obs, _, term, trunc, _ = env.step(action)
                    append(env.render())
                    if term or trunc:
                        break
            finally:
                close()
    except Exception as exc:  # a writer / codec problem: report it, the evaluation stands
        return f"the MP4 writer failed ({type(exc).__name__}: {exc}); no video written"
    finally:
        env.close()
    return None


def _mp4_writer():
    """``open(path, fps) -> (append(frame), close())`` for the first MP4 writer available, or None."""
    import importlib.util

    if importlib.util.find_spec("imageio") is not None and (
        importlib.util.find_spec("imageio_ffmpeg") is not None or importlib.util.find_spec("av") is not None
    ):
        import imageio.v2 as imageio  # type: ignore

        def open_imageio(path, fps):
            w = imageio.get_writer(path, fps=fps, macro_block_size=1)
            return (lambda f: w.append_data(np.asarray(f))), w.close

        return open_imageio
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import animation

    if not animation.writers.is_available("ffmpeg"):
        return None

    def open_mpl(path, fps):
        import matplotlib.pyplot as plt

        state: dict[str, Any] = {}

        def append(frame):
            frame = np.asarray(frame)
            if not state:
                h, w = frame.shape[:2]
                fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
                ax = fig.add_axes([0, 0, 1, 1])
                ax.axis("off")
                state["im"] = ax.imshow(frame)
                state["fig"] = fig
                state["writer"] = wr = animation.FFMpegWriter(fps=fps)
                wr.setup(fig, path, dpi=100)
            state["im"].set_data(frame)
            state["writer"].grab_frame()

        def close():
            if state:
                state["writer"].finish()
                plt.close(state["fig"])

        return append, close

    return open_mpl


# ---- the command ---------------------------------------------------------------------------------


def add_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help="evaluate saved policies and/or the classical controllers side by side",
        description=textwrap.fill(
            "Run saved PPO policies (a run folder or a model .zip) and/or the classical prosthesis "
            "controllers (--controller) through one episode loop on the same env and episode seeds; "
            "print mean ± sd over the episodes of the return, episode length, failures, physics "
            "errors, every reward_* term and the env's episode-end metrics (gait metrics on the "
            "walking env, peak stump deceleration on the drop env)."
        ),
        epilog="example: prosthesis evaluate runs/quickstart --controller constant --plot eval.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("runs", nargs="*", metavar="RUN_DIR_OR_MODEL",
                   help="run folders (prosthesis train --out) or model .zip files")
    p.add_argument("--controller", action="append", default=[], metavar="NAME",
                   help=f"a baseline to evaluate too (repeatable): {', '.join(BASELINE_NAMES)} (random: uniform "
                        "actions, seeded)")
    p.add_argument("--controller-config", default=None, metavar="FILE.yaml",
                   help="controller parameters (e.g. prosthesis_env/configs/controllers/default.yaml); "
                        "default: built-in")
    p.add_argument("--env", default=None, metavar="ENV_ID",
                   help="environment id (default: the run's env, else ProsthesisDrop-v0)")
    p.add_argument("--set", dest="env_overrides", action="append", default=[], metavar="NAME=VALUE",
                   help="override an env kwarg (repeatable), over the run's env_kwargs")
    p.add_argument("--episodes", type=int, default=20, help="episodes per policy (default 20)")
    p.add_argument("--seed", type=int, default=0, help="episode i resets with seed + i (default 0)")
    p.add_argument("--stochastic", action="store_true", help="sample the trained policies' actions")
    p.add_argument("--load", choices=("final", "best", "checkpoint"), default="final",
                   help="which model of a run folder: final model.zip (default), best_model.zip, "
                        "or the last checkpoint")
    p.add_argument("--no-normalize", dest="normalize", action="store_false",
                   help="evaluate the trained policies on raw observations, without their VecNormalize "
                        "statistics (on purpose: a run trained with VecNormalize refuses to evaluate "
                        "without them otherwise)")
    p.add_argument("--json", action="store_true", help="print the results as JSON instead of a table")
    p.add_argument("--plot", default=None, metavar="FILE.png",
                   help="per-episode returns and episode 0's action and stump signal vs time")
    p.add_argument("--video", default=None, metavar="FILE.mp4",
                   help="render episode 0 of the first policy (envs with render_mode='rgb_array')")
    p.set_defaults(func=run)


def _normalization_note(lp: LoadedPolicy, normalize: bool) -> str:
    """The table footer's account of the observations the policy saw."""
    if lp.policy.normalizer is not None:
        return f" + {lp.vecnormalize_path.name}"
    if not normalize:
        return " on raw observations (--no-normalize: its VecNormalize statistics not applied)"
    if lp.vecnormalize_path is not None:  # statistics of a VecNormalize with norm_obs off
        return f" + {lp.vecnormalize_path.name} (observations not normalised: norm_obs false)"
    return " (trained without VecNormalize)"


def _unique(label: str, taken: set[str]) -> str:
    out, i = label, 2
    while out in taken:
        out, i = f"{label}#{i}", i + 1
    taken.add(out)
    return out


def run(args: argparse.Namespace) -> int:
    if not args.runs and not args.controller:
        raise ConfigError("evaluate: give a run folder / model .zip and/or --controller NAME")
    if args.episodes < 1:
        raise ConfigError(f"--episodes: must be >= 1, got {args.episodes}")
    if args.seed < 0:
        raise ConfigError(f"--seed: must be >= 0, got {args.seed}")
    import prosthesis_env  # noqa: F401  (registers the env ids)

    loaded = [load_policy(t, args.load, normalize=args.normalize) for t in args.runs]
    # the environment: --env, else the runs' (they must agree), else the drop env
    env_id, env_kwargs = args.env, {}
    run_envs = {(lp.config or {}).get("env_id") for lp in loaded} - {None}
    if env_id is None:
        if len(run_envs) > 1:
            raise ConfigError(f"--env: the runs were trained on different envs {sorted(run_envs)}; pick one")
        env_id = run_envs.pop() if run_envs else "ProsthesisDrop-v0"
    kw_sets = [json.dumps((lp.config or {}).get("env_kwargs") or {}, sort_keys=True) for lp in loaded
               if (lp.config or {}).get("env_id") == env_id]
    if len(set(kw_sets)) > 1:
        print("evaluate: the runs used different env_kwargs; evaluating all on the first run's",
              file=sys.stderr)
    if kw_sets:
        env_kwargs = json.loads(kw_sets[0])
    overrides = cfgmod.yaml_numbers(parse_assignments(args.env_overrides))
    if overrides:
        env_kwargs = cfgmod.deep_merge(env_kwargs, cfgmod.nest_dotted(overrides))
    cfgmod.validate_env(env_id, env_kwargs)
    env = cfgmod.make_env(env_id, env_kwargs)

    policies: list[tuple[str, Any]] = []
    taken: set[str] = set()
    for lp in loaded:
        m = lp.policy.model
        if m.observation_space.shape != env.observation_space.shape or m.action_space.shape != env.action_space.shape:
            raise ConfigError(
                f"evaluate: {lp.model_path} expects observations {m.observation_space.shape} and actions "
                f"{m.action_space.shape}; {env_id} has {env.observation_space.shape} and "
                f"{env.action_space.shape}"
            )
        policies.append((_unique(lp.label, taken), lp.policy))
    for name in args.controller:
        policies.append((_unique(name, taken), make_baseline(name, env, args.controller_config)))

    deterministic = not args.stochastic
    results: dict[str, list[EpisodeResult]] = {}
    for label, policy in policies:
        if isinstance(policy, SB3Policy):
            from stable_baselines3.common.utils import set_random_seed

            set_random_seed(args.seed)  # --stochastic: the same sampled actions on every call
        results[label] = run_episodes(env, policy, args.episodes, args.seed, deterministic,
                                      record_first=bool(args.plot))
    env.close()
    summaries = {label: summarize(r) for label, r in results.items()}

    if args.json:
        out = {
            "env_id": env_id,
            "env_kwargs": cfgmod.plain_data(env_kwargs),
            "episodes": args.episodes,
            "seed": args.seed,
            "deterministic": deterministic,
            "policies": summaries,
            "sources": {lp.label: {"model": str(lp.model_path),
                                   "vecnormalize": str(lp.vecnormalize_path) if lp.vecnormalize_path else None,
                                   "normalized": lp.policy.normalizer is not None}
                        for lp in loaded},
        }
        print(strict_json.dumps(out, indent=2, default=cfgmod.json_default))
    else:
        title = (f"{env_id}: {args.episodes} episodes per policy, seeds {args.seed}..{args.seed + args.episodes - 1}, "
                 f"{'deterministic' if deterministic else 'stochastic'} actions; mean ± sd")
        print(format_table(summaries, title))
        for lp in loaded:
            print(f"  {lp.label}: {lp.model_path}" + _normalization_note(lp, args.normalize))
    sys.stdout.flush()
    out = sys.stderr if args.json else sys.stdout
    if args.plot:
        plot_evaluation(results, args.plot, title=f"{env_id}")
        print(f"plot: {args.plot}", file=out, flush=True)
    if args.video:
        label, policy = policies[0]
        why = record_video(env_id, env_kwargs, policy, args.seed, args.video, deterministic)
        print(f"video: {args.video} ({label}, episode 0)" if why is None else f"video: skipped: {why}",
              file=out if why is None else sys.stderr)
    return 0
