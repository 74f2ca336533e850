"""The episode loop every policy runs through, and the aggregation of its episodes.

A policy is an object with ``predict(obs, deterministic=True) -> (action, None)`` (a trained model,
:class:`prosthesis_agents.policies.SB3Policy`, or a classical controller of
:mod:`prosthesis_agents.baselines`); :func:`run_episodes` runs it on an env with the episode seeds
``seed + i``, so every caller (``prosthesis evaluate``, the training callback, the sweep, the quick
start) measures like for like.

Per episode it records the return, the length, whether it failed (``info["fell"]`` or
``info["over_compressed"]`` on any step), whether the physics failed (``info["physics_error"]``),
every ``info["reward_*"]`` term summed over the episode, and the episode-end metrics: the numeric
entries of ``info["gait_metrics"]`` (or ``info["episode_metrics"]``) of the final step, and the
scalars of :data:`EPISODE_END_KEYS` when the final ``info`` carries them (the drop env's peak
filtered stump deceleration ``peak_stump_decel_g``, its maximum spring compression).  The table
gives mean ± sd (sample standard deviation) over the episodes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Optional

import numpy as np

from .runlock import check_stop

#: Scalars of the final ``info`` reported per episode when present.
EPISODE_END_KEYS = ("peak_stump_decel_g", "max_compression_fraction")
#: Dicts of numeric episode metrics an env may put in the final ``info``.
METRIC_DICT_KEYS = ("gait_metrics", "episode_metrics")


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


def run_episode(env, policy, seed: int, deterministic: bool = True, record: bool = False,
                on_info: Optional[Callable[[Mapping[str, Any]], None]] = None) -> EpisodeResult:
    """Run one episode of ``policy`` on ``env`` from ``env.reset(seed=seed)``; ``on_info``, if
    given, sees every step's ``info`` (what a caller measures beyond the episode's result)."""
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
        check_stop()  # a stop signal while training (prosthesis_agents.runlock): a safe point
        action, _ = policy.predict(obs, deterministic=deterministic)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += float(reward)
        length += 1
        if on_info is not None:
            on_info(info)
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
                 record_first: bool = False,
                 on_info: Optional[Callable[[Mapping[str, Any]], None]] = None) -> list[EpisodeResult]:
    """``n`` episodes with seeds ``seed, seed + 1, ...`` (the first one recorded if asked;
    ``on_info``: :func:`run_episode`'s)."""
    return [run_episode(env, policy, seed + i, deterministic, record=record_first and i == 0, on_info=on_info)
            for i in range(n)]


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


def format_number(x: Optional[float], like: Optional[float] = None) -> str:
    """A table cell's number: 1 decimal from 100 up, else 3; None is '-'.  ``like``: the number
    whose size picks the decimals (a mean's, for its sd or interval: ``1286.2 ± 45.3``)."""
    if x is None:
        return "-"
    size = x if like is None else like
    return f"{x:.1f}" if abs(size) >= 100 else f"{x:.3f}"


def _cell(s: Mapping[str, Any]) -> str:
    if s.get("n", 1) == 0 or s.get("mean") is None:
        return "-"
    return f"{format_number(s['mean'])} ± {format_number(s['sd'], like=s['mean'])}"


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
