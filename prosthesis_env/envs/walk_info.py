"""What ``ProsthesisWalk-v1`` reports of the gait: ``info["gait_metrics"]`` (its keys,
:data:`GAIT_METRIC_KEYS`; the metrics of a walker, NaN as None, copied per info), the stump's
deceleration window (:func:`stump_window_mask`) and the wrapper that refreshes the metrics on a
truncated episode's last step (:class:`GaitMetricsAtEpisodeEnd`).
:mod:`~prosthesis_env.envs.walk_env` re-exports the public names."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from prosthesis_env.gait.metrics import METRIC_SIGNALS, STUMP_WINDOW_S, gait_metrics

#: Keys of ``info["gait_metrics"]`` that are always present (None until they can be computed).
GAIT_METRIC_KEYS = ("distance_m", "speed_m_s", "peak_stump_decel_g_mean", "step_length_si", "step_time_si")


class GaitMetricsAtEpisodeEnd(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Puts fresh gait metrics in the ``info`` of an episode's last step when a wrapper inside
    this one (a ``TimeLimit``) truncates it, so evaluators read final figures whatever
    ``max_episode_steps`` is: ``GaitMetricsAtEpisodeEnd(gymnasium.make(id, max_episode_steps=M))``.
    The env refreshes them itself on termination and on the registration's last step."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if truncated and not terminated and isinstance(info, dict) and "gait_metrics" in info:
            compute = getattr(self.env.unwrapped, "gait_metrics", None)
            if callable(compute):
                info["gait_metrics"] = compute()
                info["gait_metrics_time_s"] = info.get("time_s")
        return obs, reward, terminated, truncated, info


def stump_window_mask(times: np.ndarray, touch_times: np.ndarray, window_s: float = STUMP_WINDOW_S) -> np.ndarray:
    """True for the sub-steps at ``times`` that lie in [HS, HS + window_s) of the most recent
    prosthetic touchdown at or before them (``touch_times`` ascending, as the walker logs them)."""
    times = np.asarray(times, float)
    if not len(touch_times):
        return np.zeros(len(times), bool)
    i = np.searchsorted(touch_times, times, side="right") - 1
    since = times - np.asarray(touch_times, float)[np.maximum(i, 0)]
    return (i >= 0) & (since < window_s)


def _empty_metrics() -> dict:
    """The metrics before any is computed: every documented key (``GAIT_METRIC_KEYS``, ``seconds``,
    ``fell``) is there from the reset on, so an episode that a time limit of the user's own cuts
    before the first refresh still has them."""
    return {**{key: None for key in GAIT_METRIC_KEYS}, "seconds": 0.0, "fell": False}


def _none_for_nan(m: dict) -> dict:
    """NaN (undefined) metrics as None, recursively (so equal infos compare equal)."""
    out = {}
    for k, v in m.items():
        if isinstance(v, dict):
            out[k] = _none_for_nan(v)
        elif isinstance(v, (float, np.floating)) and not math.isfinite(v):
            out[k] = None
        else:
            out[k] = v
    return out


def _copy_metrics(m: dict) -> dict:
    """A copy that shares no mutable object with ``m`` (infos of successive steps must not)."""
    c = dict(m)
    for k in m.get("_nested", ()):
        c[k] = dict(m[k])
    c.pop("_nested", None)
    return c



def _walker_metrics(walker, mass_kg: float, t_start: float) -> dict:
    """The gait metrics of ``walker``'s record so far (:func:`_empty_metrics` before it has walked),
    with its ``seconds`` and ``fell``; ``_nested`` names the dict entries :func:`_copy_metrics` copies."""
    m = _empty_metrics()
    if walker.time > 0.0:
        m.update(_none_for_nan(gait_metrics(walker.signals(METRIC_SIGNALS), walker.events(), mass_kg,
                                            t_start=t_start)))
    m["seconds"] = float(walker.time)
    m["fell"] = bool(walker.fell)
    m["_nested"] = tuple(k for k, v in m.items() if isinstance(v, dict))
    return m
