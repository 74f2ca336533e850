"""Every ``info`` value as a number, for readers that need one: :class:`NumericInfo`.

The envs' ``info`` keeps what a person reads: None for a value not defined yet, a message in
``physics_error``, ``heel_strike`` as a side name, ``gait_metrics`` as a dict.  torchrl's default
info reader (``default_info_dict_reader()`` with no keys named) asks every value for its dtype and
stacks them into tensors of one shape, so it reads those only through this wrapper:

    from torchrl.envs import GymWrapper
    env = GymWrapper(NumericInfo(gymnasium.make("prosthesis_env:ProsthesisWalk-v1")))
    env.set_info_dict_reader(default_info_dict_reader())

The mapping (one rule per kind, so the key set and every shape stay the same from step to step):

- a number or a numpy array: kept (``np.float64``, ``np.bool_``, …);
- None (not defined yet): NaN;
- ``physics_error``: ``np.bool_`` (True when the step failed; the message stays in the env's own info);
- ``heel_strike``: ``np.int64`` :data:`HEEL_STRIKE_CODES` (0 none, 1 prosthetic, 2 sound);
- ``gait_metrics``: flattened into ``gait_metrics_<key>`` for its documented keys
  (:data:`~prosthesis_env.envs.walk_info.GAIT_METRIC_KEYS`, ``seconds``, ``fell``); its other,
  nested entries are left out.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from .walk_info import GAIT_METRIC_KEYS

__all__ = ["HEEL_STRIKE_CODES", "NumericInfo", "numeric_info"]

#: ``info["heel_strike"]`` as a number
HEEL_STRIKE_CODES = {None: 0, "prosthetic": 1, "sound": 2}
_METRICS = GAIT_METRIC_KEYS + ("seconds", "fell")


def _number(key: str, value):
    if value is None:
        return np.float64(math.nan)
    if isinstance(value, (bool, np.bool_)):
        return np.bool_(value)
    if isinstance(value, (int, float, np.number)):
        return np.float64(value) if isinstance(value, (float, np.floating)) else np.int64(value)
    if isinstance(value, (np.ndarray, list, tuple)):
        return np.asarray(value, dtype=np.float64)
    raise TypeError(f"NumericInfo: info[{key!r}] = {value!r} has no numeric form")


def numeric_info(info: dict) -> dict:
    """A single env's ``info`` with every value a numpy number or array (the module's mapping);
    a vector env's batched info (arrays of values per env) is refused."""
    for key in ("physics_error", "heel_strike"):
        if isinstance(info.get(key), np.ndarray):
            raise TypeError(f"NumericInfo: info[{key!r}] is an array: a vector env's batched info; wrap each "
                            "single env (e.g. in make_vec's wrappers) instead")
    out = {}
    for key, value in info.items():
        if key == "physics_error":
            out[key] = np.bool_(value is not None)
        elif key == "heel_strike":
            out[key] = np.int64(HEEL_STRIKE_CODES[value])
        elif key == "gait_metrics":
            for m in _METRICS:
                out[f"gait_metrics_{m}"] = _number(m, value.get(m))
        else:
            out[key] = _number(key, value)
    return out


class NumericInfo(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """The wrapped env's ``info`` (reset and step) through :func:`numeric_info`."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, numeric_info(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, numeric_info(info)
