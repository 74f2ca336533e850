"""What the package's native batched vector envs share: :class:`BatchedVectorEnv`.

A :class:`gymnasium.vector.VectorEnv` holding N single envs of its ``env_class`` (their resets,
seeds and draws are theirs) whose step a subclass runs for all of them at once in one compiled call
(``_step_rows``; ``_reset_env`` resets one env through its single env).  Here: the arguments
(``num_envs``, ``max_episode_steps``, ``autoreset_mode``, ``parallel``, ``render_mode``), the spaces,
per-env seeds (env i seeded ``seed + i``, as ``SyncVectorEnv`` seeds them), ``reset_mask``,
Gymnasium's autoreset modes (``NEXT_STEP``, ``SAME_STEP``), the action check, ``render`` and
``close``, and the batched-info helpers.  The walk's and the knee's (envs/walk_vector.py) and the
drop's (envs/drop_vector.py) are built on it; docs/vector.md.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .checks import count, real_array

__all__ = ["BatchedVectorEnv"]

_AUTORESET_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)
#: the most envs one batched env holds (each holds a walker's record; more is a mistake, not a run)
MAX_NUM_ENVS = 4096


class BatchedVectorEnv(VectorEnv):
    """N envs of ``env_class`` (registered as ``env_id``) stepped together (module docstring).

    Arguments: ``num_envs``; ``max_episode_steps`` (the registration's by default: the episode is
    truncated there, as the ``TimeLimit`` of ``gymnasium.make`` does); ``autoreset_mode``
    ``NEXT_STEP`` (Gymnasium's default) or ``SAME_STEP``; ``parallel``: run the rows on numba's
    threads (``prange``; None: when numba has more than one thread and N ≥ ``parallel_min_envs``,
    never if that is None; ``NUMBA_NUM_THREADS=1`` turns it off: it pays on an idle machine and
    loses when other processes hold the cores, docs/vector.md); ``render_mode`` ``"rgb_array"``:
    ``render()`` gives one frame per env; every other keyword is an argument of the single env, the
    same for every env.

    A subclass gives ``env_class``, ``env_id``, ``_reset_env(i, infos, seed, options)`` (reset env
    ``i``, put its observation in ``self._obs[i]``, add its info to ``infos`` and return them) and
    ``_step_rows(rows, a, rewards, terminated, truncated)`` (step the envs ``rows`` with the
    clipped actions ``a``, fill the three arrays and ``self._obs`` for those rows, return their
    batched info).
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}
    #: the single env each row is, and its registered id (the spec, the time limit)
    env_class: type
    env_id: str
    #: ``parallel=None`` runs the rows on numba's threads from this many envs on (None: never)
    parallel_min_envs: Optional[int] = 8

    def __init__(self, num_envs: int = 1, max_episode_steps: Optional[int] = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, parallel: Optional[bool] = None,
                 render_mode: Optional[str] = None, **env_kwargs: Any):
        num_envs = count("num_envs", num_envs)
        if num_envs > MAX_NUM_ENVS:
            raise ValueError(f"num_envs: at most {MAX_NUM_ENVS} envs in one batched env, got {num_envs}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: None or 'rgb_array' for the vector env, got {render_mode!r}")
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        if self.autoreset_mode not in _AUTORESET_MODES:
            raise ValueError(f"autoreset_mode: one of {[m.value for m in _AUTORESET_MODES]}, got {autoreset_mode!r}")
        if max_episode_steps is None:
            max_episode_steps = gym.spec(self.env_id).max_episode_steps
        if max_episode_steps is not None and (isinstance(max_episode_steps, bool) or int(max_episode_steps) < 1):
            raise ValueError(f"max_episode_steps: expected an int >= 1 or None, got {max_episode_steps!r}")
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        # each env as gymnasium.make leaves it: the registration's spec (its registered limit
        # follows from it), max_episode_steps on no wrapper
        spec = dataclasses.replace(gym.spec(self.env_id), max_episode_steps=None, additional_wrappers=(),
                                   kwargs={**env_kwargs, "render_mode": render_mode}, vector_entry_point=None)
        self.envs = [self.env_class(render_mode=render_mode, **env_kwargs) for _ in range(self.num_envs)]
        for e in self.envs:
            e.spec = spec
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, self.num_envs)
        self.action_space = batch_space(first.action_space, self.num_envs)
        if parallel is None:
            import numba

            m = self.parallel_min_envs
            parallel = m is not None and self.num_envs >= m and numba.get_num_threads() > 1
        self.parallel = bool(parallel)
        self._obs = np.zeros((num_envs, *first.observation_space.shape), np.float32)
        self._steps = np.zeros(num_envs, np.int64)
        self._autoreset = np.zeros(num_envs, bool)
        self._was_reset = np.zeros(num_envs, bool)  # each env reset at least once

    # ---- gymnasium API ---------------------------------------------------------------------

    def reset(self, *, seed: int | list | None = None, options: Optional[dict] = None):
        super().reset(seed=seed if isinstance(seed, (int, np.integer)) else None)
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]  # as SyncVectorEnv seeds its envs
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed: a list of {n} seeds (one per env), got {len(seeds)}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, bool)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,) and mask.any()):
            raise ValueError(f"options['reset_mask']: a bool array of shape ({n},) with a True, got {mask!r}")
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            infos = self._reset_env(i, infos, seed=seeds[i], options=options or None)
        self._autoreset[mask] = False
        self._was_reset |= mask
        return self._obs.copy(), infos

    def step(self, actions):
        if not self._was_reset.all():
            never = np.flatnonzero(~self._was_reset).tolist()
            raise RuntimeError(f"{self._name}: call reset() before step() (envs {never} were never reset)")
        n = self.num_envs
        a = real_array(actions, f"{self._name}: actions (an array of shape {self.action_space.shape})")
        try:
            a = a.reshape(self.action_space.shape)
        except ValueError:
            raise ValueError(f"{self._name}: actions must have shape {self.action_space.shape}, "
                             f"got {np.shape(actions)}") from None
        if not np.isfinite(a).all():
            raise ValueError(f"{self._name}: actions must be finite (numbers in [-1, 1])")
        np.clip(a, -1.0, 1.0, out=a)
        infos: dict[str, Any] = {}
        rewards = np.zeros(n)
        terminated = np.zeros(n, bool)
        truncated = np.zeros(n, bool)
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        stepping = ~self._autoreset if next_step else np.ones(n, bool)
        if next_step:  # last step's ended episodes start over now, with reward 0
            for i in np.flatnonzero(self._autoreset):
                infos = self._reset_env(i, infos)
        rows = np.flatnonzero(stepping)
        info: Any = {}
        if len(rows):
            info = self._step_rows(rows, a, rewards, terminated, truncated)
        ended = terminated | truncated
        # a step's infos as rows (the walk's: envs/walk_step.BatchedInfos) batch any subset as
        # SyncVectorEnv would; a plain batched dict is masked
        rows_of = getattr(info, "batch", None)
        if not next_step and ended.any():
            # SAME_STEP: the ended episodes' last observation and info, then their reset at once
            keep, done = np.flatnonzero(stepping & ~ended), np.flatnonzero(ended)
            if rows_of is not None:
                infos, final = (rows_of(keep) if len(keep) else {}), rows_of(done)
            else:
                infos, final = with_mask(merge_infos(infos, info, stepping), stepping & ~ended), with_mask(info, ended)
            infos["final_obs"] = np.full(n, None, dtype=object)
            for i in done:
                infos["final_obs"][i] = self._obs[i].copy()
            infos["_final_obs"] = ended.copy()
            infos["final_info"] = final
            infos["_final_info"] = ended.copy()
            for i in done:
                infos = self._reset_env(i, infos)
        elif len(rows):
            infos = merge_infos(infos, rows_of(rows) if rows_of is not None else info, stepping)
        self._autoreset = ended if next_step else np.zeros(n, bool)
        return self._obs.copy(), rewards, terminated, truncated, infos

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(f"{self._name}.render() called with render_mode=None")
            return None
        return tuple(e.render() for e in self.envs)

    def close_extras(self, **kwargs):
        for e in self.envs:
            e.close()

    # ---- for the subclasses ----------------------------------------------------------------

    @property
    def _name(self) -> str:
        return type(self).__name__

    def _reset_env(self, i: int, infos: dict, seed=None, options=None) -> dict:
        raise NotImplementedError

    def _step_rows(self, rows, a, rewards, terminated, truncated) -> dict:
        raise NotImplementedError

    def _add_info(self, vector_infos: dict, env_info: dict, env_num: int) -> dict:
        # Gymnasium's, but an array made for numbers takes a later None or string as objects
        for key, value in env_info.items():
            arr = vector_infos.get(key)
            if (isinstance(arr, np.ndarray) and arr.dtype != object and not isinstance(value, dict)
                    and (value is None or isinstance(value, str))):
                vector_infos[key] = arr.astype(object)
        return super()._add_info(vector_infos, env_info, env_num)


def with_mask(tree: dict, mask: np.ndarray) -> dict:
    """A copy of a batched info with every ``_key`` mask and-ed with ``mask`` (keys left out where
    no env has them)."""
    out: dict[str, Any] = {}
    for key, val in tree.items():
        if key.startswith("_"):
            continue
        m = tree.get(f"_{key}")
        m = mask.copy() if m is None else m & mask
        if not m.any():
            continue
        out[key] = with_mask(val, mask) if isinstance(val, dict) else val.copy()
        out[f"_{key}"] = m
    return out


def merge_infos(a: dict, b: dict, b_mask: np.ndarray) -> dict:
    """Two batched infos over disjoint envs as one (``b``'s keys hold for ``b_mask``)."""
    if not a:
        return b
    out = dict(a)
    for key, val in b.items():
        if key.startswith("_"):
            continue
        if key not in a:
            out[key], out[f"_{key}"] = val, b[f"_{key}"]
        elif isinstance(val, dict):
            out[key] = merge_infos(a[key], val, b_mask)
            out[f"_{key}"] = a[f"_{key}"] | b[f"_{key}"]
        else:
            arr = a[key] if a[key].dtype == val.dtype else a[key].astype(object)
            arr = arr.copy()
            arr[b_mask] = val[b_mask]
            out[key], out[f"_{key}"] = arr, a[f"_{key}"] | b[f"_{key}"]
    return out


def info_column(values: list, n: int) -> np.ndarray:
    """A batched info's array of ``values``, (row, value) pairs: numpy scalars of one type in their
    dtype (0 elsewhere), anything else (None, a string) as objects (None elsewhere)."""
    t = type(values[0][1])
    if issubclass(t, np.generic) and all(type(v) is t for _, v in values):
        arr = np.zeros(n, dtype=t)
    else:
        arr = np.full(n, None, dtype=object)
    for i, v in values:
        arr[i] = v
    return arr
