"""The training callback of ``prosthesis train``: evaluation, best model, rolling checkpoints, progress.

Both the evaluation and the checkpoint happen at the *start* of a rollout, i.e. right after a PPO
update: the parameters are then exactly those reached after ``num_timesteps`` env steps, so a
checkpoint's step counter and model agree and ``--resume`` loses nothing but the steps since it.

A checkpoint is written in this order, each file atomically: the running statistics
(``checkpoints/ckpt_<step>_vecnormalize.npz``, and SB3's pickle ``..._vecnormalize.pkl``), the model
(``checkpoints/ckpt_<step>.pt``: its weights, optimizer state and ``num_timesteps`` as data; and
SB3's ``ckpt_<step>.zip``), then the manifest ``checkpoints/latest.json`` naming them
(:mod:`prosthesis_agents.safe_format`; a resume loads only the data files).  A kill at any moment
leaves the manifest pointing at the previous complete checkpoint; older checkpoints beyond
``keep_checkpoints`` are deleted only after the manifest moved on.

The evaluation runs :func:`prosthesis_agents.evaluate.run_episodes` (the code path of ``prosthesis evaluate``)
on a separate, un-normalised env with the training VecNormalize's observation statistics copied
and frozen (``training=False``; rewards are the env's own, ``norm_reward=False``), with the same
episode seeds every time, deterministic actions; a new best mean return saves ``best_model.zip``
(+ ``best_vecnormalize.pkl``, ``best_model.json``).
"""

from __future__ import annotations

import csv
import io
import pickle
import sys
import time
from collections.abc import Callable
from typing import Any, Optional

from stable_baselines3.common.callbacks import BaseCallback

from .config import RunConfig, RunPaths, atomic_save, atomic_write_json, atomic_write_text, seed_at
from .episodes import run_episodes, summarize
from .policies import ObsNormalizer, SB3Policy
from .safe_format import save_statistics, save_weights, statistics_file, weights_file

__all__ = ["RunCallback", "save_checkpoint", "write_evaluations", "plot_training_curve"]

EVAL_SEED_OFFSET = 1_000_000  # eval episodes use seed + EVAL_SEED_OFFSET + i (disjoint from evaluate's)


def _wrapper_of(env, cls):
    """The first VecEnv of type ``cls`` in ``env``'s wrapper chain (``.venv``), or None."""
    e = env
    while e is not None:
        if isinstance(e, cls):
            return e
        e = getattr(e, "venv", None)
    return None


def _vecnormalize_of(env):
    from stable_baselines3.common.vec_env import VecNormalize

    return _wrapper_of(env, VecNormalize)


def _save_model_and_stats(model, model_path, vn_path) -> None:
    """The model and its statistics, each as data (``.pt``, ``.npz``: what this package loads,
    :mod:`prosthesis_agents.safe_format`) and in SB3's own pickled form (``.zip``, ``.pkl``: for
    ``PPO.load``); the ``.zip`` last (a finished run's marker)."""
    vn = _vecnormalize_of(model.get_env())
    if vn is not None and vn_path is not None:
        save_statistics(vn, statistics_file(vn_path))
        atomic_save(vn_path, lambda fh: pickle.dump(vn, fh))
    save_weights(model, weights_file(model_path))
    atomic_save(model_path, lambda fh: model.save(fh))


def save_checkpoint(model, paths: RunPaths, keep: int, extra: Optional[dict[str, Any]] = None) -> dict[str, Any]:
    """Write a complete checkpoint at ``model.num_timesteps`` and prune the old ones."""
    step = int(model.num_timesteps)
    paths.checkpoints.mkdir(parents=True, exist_ok=True)
    zip_path, vn_path = paths.checkpoint_files(step)
    has_vn = _vecnormalize_of(model.get_env()) is not None
    _save_model_and_stats(model, zip_path, vn_path if has_vn else None)
    manifest = {
        "step": step,
        "weights": weights_file(zip_path).name,
        "statistics": statistics_file(vn_path).name if has_vn else None,
        "model": zip_path.name,
        "vecnormalize": vn_path.name if has_vn else None,
        "time": time.strftime("%Y-%m-%dT%H:%M:%S"),
        **(extra or {}),
    }
    atomic_write_json(paths.latest_checkpoint, manifest)
    # prune: keep the newest `keep` complete checkpoints (never the one the manifest names)
    stems = sorted({p.stem for p in paths.checkpoints.glob("ckpt_*.zip")}
                   | {p.stem for p in paths.checkpoints.glob("ckpt_*.pt")})
    for stem in stems[:-keep]:
        if stem == zip_path.stem:
            continue
        for suffix in (".zip", ".pt", "_vecnormalize.pkl", "_vecnormalize.npz"):
            try:
                (paths.checkpoints / f"{stem}{suffix}").unlink()
            except FileNotFoundError:
                pass
    for stray in paths.checkpoints.glob(".*.tmp"):  # temporaries of a killed run
        try:
            if time.time() - stray.stat().st_mtime > 5.0:
                stray.unlink()
        except OSError:
            pass
    return manifest


EVAL_COLUMNS = ("timesteps", "mean_return", "std_return", "mean_length", "failure_rate",
                "physics_error_rate", "wall_time_s")


def write_evaluations(paths: RunPaths, history: list[dict[str, Any]]) -> None:
    """``evaluations.json`` (full rows) and ``evaluations.csv`` (main columns + reward terms)."""
    atomic_write_json(paths.evaluations_json, history)
    term_keys: list[str] = []
    for row in history:
        term_keys += [k for k in row.get("reward_terms", {}) if k not in term_keys]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(EVAL_COLUMNS) + term_keys)
    for row in history:
        w.writerow([row.get(c) for c in EVAL_COLUMNS] + [row.get("reward_terms", {}).get(k) for k in term_keys])
    atomic_write_text(paths.evaluations_csv, buf.getvalue())


def plot_training_curve(paths: RunPaths, history: list[dict[str, Any]], baselines: Optional[dict] = None,
                        title: str = "") -> None:
    """``training_curve.png``: evaluation mean return (± sd) against env steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    if not history:
        return
    x = np.array([r["timesteps"] for r in history], dtype=float)
    m = np.array([r["mean_return"] for r in history], dtype=float)
    s = np.array([r["std_return"] for r in history], dtype=float)
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    ax.plot(x, m, "o-", label="PPO, deterministic (mean over the eval episodes)")
    ax.fill_between(x, m - s, m + s, alpha=0.12, label="± sd over the episodes")
    for name, value in (baselines or {}).items():
        ax.axhline(value, ls="--", lw=1, color="gray")
        ax.annotate(f"{name} (classical)", (x[0], value), fontsize="small", va="bottom", color="gray")
    ax.set_xlabel("env steps")
    ax.set_ylabel("mean episode return")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    paths.root.mkdir(parents=True, exist_ok=True)
    atomic_save(paths.curve, lambda fh: fig.savefig(fh, format="png", dpi=110))
    plt.close(fig)


class RunCallback(BaseCallback):
    """Evaluation every ``eval_freq`` steps, checkpoints every ``checkpoint_freq`` steps, a progress
    line (when no progress bar), all keyed on ``model.num_timesteps`` so they continue across a
    resume."""

    def __init__(
        self,
        cfg: RunConfig,
        paths: RunPaths,
        make_eval_env: Callable[[], Any],
        history: list[dict[str, Any]],
        best_mean: Optional[float],
        last_checkpoint_step: int,
        total_timesteps: int,
        progress_line: bool = True,
        baselines: Optional[dict[str, float]] = None,
    ):
        super().__init__(verbose=0)
        self.cfg = cfg
        self.paths = paths
        self._make_eval_env = make_eval_env
        self._eval_env = None
        self.history = history
        self.best_mean = best_mean
        self.last_checkpoint_step = last_checkpoint_step
        self.total = total_timesteps
        self.progress_line = progress_line
        self.baselines = baselines or {}
        self._t0 = time.time()
        self._step0: Optional[int] = None
        self._last_print = 0.0
        # where the wall time goes (time_split): rollouts, of which the envs' share comes from a
        # TimedVecEnv under the model's env; evaluations + checkpoints; the rest is PPO's updates
        self.rollout_seconds = 0.0
        self.eval_seconds = 0.0
        self._rollout_t: Optional[float] = None

    # -- evaluation --------------------------------------------------------------------------------

    @property
    def last_eval_step(self) -> Optional[int]:
        return int(self.history[-1]["timesteps"]) if self.history else None

    def evaluate(self) -> dict[str, Any]:
        """Evaluate the current policy now; record it; save the best model."""
        if self._eval_env is None:
            self._eval_env = self._make_eval_env()
        step = int(self.model.num_timesteps)
        vn = _vecnormalize_of(self.model.get_env())
        policy = SB3Policy(self.model, ObsNormalizer.from_vecnormalize(vn))
        t = time.time()
        results = run_episodes(self._eval_env, policy, self.cfg.eval_episodes,
                               seed=seed_at(self.cfg.seed, EVAL_SEED_OFFSET), deterministic=True)
        s = summarize(results)
        row = {
            "timesteps": step,
            "mean_return": s["return"]["mean"],
            "std_return": s["return"]["sd"],
            "mean_length": s["length"]["mean"],
            "failure_rate": s["failures"]["rate"],
            "physics_error_rate": s["physics_errors"]["rate"],
            "wall_time_s": round(time.time() - self._t0, 2),
            "eval_seconds": round(time.time() - t, 2),
            "reward_terms": {k: v["mean"] for k, v in s["reward_terms"].items()},
            "metrics": {k: v["mean"] for k, v in s["metrics"].items()},
        }
        self.history = [r for r in self.history if r["timesteps"] < step] + [row]
        if self.best_mean is None or row["mean_return"] > self.best_mean:
            self.best_mean = row["mean_return"]
            _save_model_and_stats(self.model, self.paths.best_model, self.paths.best_vecnormalize)
            atomic_write_json(self.paths.best_info, {k: row[k] for k in ("timesteps", "mean_return", "std_return",
                                                                         "failure_rate")})
            row["new_best"] = True
        write_evaluations(self.paths, self.history)
        plot_training_curve(self.paths, self.history, self.baselines,
                            title=f"{self.cfg.env_id}: PPO evaluation ({self.cfg.eval_episodes} episodes)")
        self.logger.record("eval/mean_return", row["mean_return"])
        self.logger.record("eval/failure_rate", row["failure_rate"])
        return row

    def checkpoint(self) -> dict[str, Any]:
        m = save_checkpoint(self.model, self.paths, self.cfg.keep_checkpoints,
                            extra={"best_mean_return": self.best_mean})
        self.last_checkpoint_step = m["step"]
        return m

    def _due(self, freq: int, last: Optional[int], step: int) -> bool:
        if freq <= 0:
            return False
        if last is None:
            return True
        return step // freq > last // freq

    # -- SB3 hooks ---------------------------------------------------------------------------------

    def _on_training_start(self) -> None:
        self._step0 = int(self.model.num_timesteps)
        self._t0 = time.time()

    def time_split(self, total_seconds: float) -> dict[str, float]:
        """Seconds of ``total_seconds`` (the ``learn`` call) in rollouts (env / policy forward and
        buffer), PPO updates, and evaluations + checkpoints."""
        from .vec import TimedVecEnv

        timed = _wrapper_of(self.model.get_env(), TimedVecEnv) if self.model is not None else None
        out = {"total_s": total_seconds, "rollout_s": self.rollout_seconds, "eval_checkpoint_s": self.eval_seconds,
               "update_s": max(total_seconds - self.rollout_seconds - self.eval_seconds, 0.0)}
        if timed is not None:
            out["rollout_env_s"] = timed.env_seconds
            out["rollout_policy_s"] = max(self.rollout_seconds - timed.env_seconds, 0.0)
        return out

    def _on_rollout_start(self) -> None:
        t = time.time()
        try:
            self._evaluate_and_checkpoint_if_due()
        finally:
            self.eval_seconds += time.time() - t
            self._rollout_t = time.time()

    def _evaluate_and_checkpoint_if_due(self) -> None:
        step = int(self.model.num_timesteps)
        if self._due(self.cfg.eval_freq, self.last_eval_step, step):
            row = self.evaluate()
            self._say(f"[eval] step {step}: mean return {row['mean_return']:.3f} ± {row['std_return']:.3f}, "
                      f"failures {row['failure_rate']:.0%}" + ("  (new best)" if row.get("new_best") else ""))
        if step > self.last_checkpoint_step and self._due(self.cfg.checkpoint_freq, self.last_checkpoint_step, step):
            self.checkpoint()

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        if self._rollout_t is not None:
            self.rollout_seconds += time.time() - self._rollout_t
            self._rollout_t = None
        if not self.progress_line:
            return
        now = time.time()
        step = int(self.model.num_timesteps)
        if now - self._last_print < 2.0 and step < self.total:
            return
        self._last_print = now
        done = step - (self._step0 or 0)
        fps = done / max(now - self._t0, 1e-9)
        buf = self.model.ep_info_buffer
        ep = (sum(e["r"] for e in buf) / len(buf)) if buf else float("nan")
        last = self.history[-1]["mean_return"] if self.history else float("nan")
        remaining = max(self.total - step, 0) / fps if fps > 0 else float("nan")
        self._say(f"[train] step {step}/{self.total} ({100.0 * step / self.total:.0f}%)  {fps:.0f} steps/s  "
                  f"ETA {remaining:.0f} s  train ep return {ep:.3f}  last eval {last:.3f}  "
                  f"best {self.best_mean if self.best_mean is not None else float('nan'):.3f}")

    def _say(self, msg: str) -> None:
        print(msg, file=sys.stdout, flush=True)

    def close(self) -> None:
        if self._eval_env is not None:
            self._eval_env.close()
            self._eval_env = None

