"""The figure and the video of an evaluation: per-episode returns and episode 0's signals, and
one episode rendered into an MP4 (frame by frame, nothing held in memory)."""

from __future__ import annotations

import pathlib
from collections.abc import Mapping, Sequence
from typing import Any, Optional

import numpy as np

from prosthesis_env.atomic import atomic_path

from .env_factory import make_env
from .episodes import EpisodeResult
from .run_files import unwritable_reason

#: Per-step ``info`` signals the trajectory plot prefers (the first one present is drawn).
PLOT_SIGNALS = ("stump_decel_g", "stump_accel_axial_g", "stump_accel_g", "compression_fraction")


_atomic_path = atomic_path  # the shared implementation (prosthesis_env.atomic)


def check_writable(option: str, path) -> None:
    """``path`` can be written: its folder exists, is a folder and takes a new file, and ``path`` is
    no folder; else a ConfigError naming ``option``, before anything is computed."""
    import os

    from prosthesis_env.config import ConfigError

    p = pathlib.Path(path)
    if str(path).endswith(os.sep) or p.is_dir():
        raise ConfigError(f"{option}: {path} is a folder, not a file name")
    parent = p.parent if str(p.parent) else pathlib.Path(".")
    if not parent.is_dir():
        what = "is a file, not a folder" if parent.exists() else "does not exist"
        raise ConfigError(f"{option}: cannot write {path}: its folder {parent} {what}")
    why = unwritable_reason(parent)
    if why is not None:
        raise ConfigError(f"{option}: cannot write {path}: its folder {parent} {why}")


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
    env = make_env(env_id, env_kwargs, render_mode="rgb_array")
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
