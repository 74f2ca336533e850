"""The training envs as one SB3 ``VecEnv``: SB3's own (``SubprocVecEnv``, ``DummyVecEnv``) or the
env's native batched vector env through :class:`BatchedVecEnv` (``vec_env`` in the run config;
docs/vector.md).
"""

from __future__ import annotations

import time
from typing import Any, Optional

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper

from .runlock import defer_stop

__all__ = ["BatchedVecEnv", "make_batched_vec_env", "has_batched_env", "infos_of_envs", "TimedVecEnv",
           "close_vec_env"]


def has_batched_env(env_id: str) -> bool:
    """Whether ``env_id``'s registration has a native batched vector env: a ``VectorEnv`` class
    as its vector entry point (a factory function there is a fallback, e.g. a SyncVectorEnv)."""
    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    import prosthesis_env  # noqa: F401  (registers the ids)

    ep = gym.spec(env_id.split(":")[-1]).vector_entry_point
    creator = load_env_creator(ep) if isinstance(ep, str) else ep
    return isinstance(creator, type) and issubclass(creator, gym.vector.VectorEnv)


def _full_id(env_id: str) -> str:
    return env_id if ":" in env_id else f"prosthesis_env:{env_id}"


def infos_of_envs(infos: dict, n: int) -> list[dict]:
    """Each env's own info dict out of a Gymnasium batched info (the keys its ``_key`` mask has).
    Key by key, not env by env: one pass over each array (this runs every step)."""
    out: list[dict] = [{} for _ in range(n)]
    for key, val in infos.items():
        if key.startswith("_"):
            continue
        mask = infos.get(f"_{key}")
        rows = range(n) if mask is None else np.flatnonzero(mask).tolist()
        items = infos_of_envs(val, n) if isinstance(val, dict) else (val.tolist() if val.dtype == object else list(val))
        for i in rows:
            out[i][key] = items[i]
    return out


class BatchedVecEnv(VecEnv):
    """A Gymnasium vector env in ``SAME_STEP`` autoreset mode as an SB3 ``VecEnv``: on an episode
    end the info carries ``terminal_observation`` and ``TimeLimit.truncated`` and the
    observation is the next episode's first, as SB3's own vec envs do.  ``seed(s)`` seeds env i
    with s + i at the next reset (the seeds SB3 gives its envs)."""

    def __init__(self, venv):
        from gymnasium.vector import AutoresetMode

        if venv.metadata.get("autoreset_mode") != AutoresetMode.SAME_STEP:
            raise ValueError("BatchedVecEnv: the vector env must autoreset in SAME_STEP mode")
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: Optional[np.ndarray] = None

    def reset(self):
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        obs, infos = self.venv.reset(seed=seed, options=self._options[0] or None)
        self.reset_infos = infos_of_envs(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.venv.action_space.shape)

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        dones = terminated | truncated
        out = infos_of_envs(infos, self.num_envs)
        cut = (truncated & ~terminated).tolist()
        if dones.any():
            final = infos_of_envs(infos["final_info"], self.num_envs)
            for i in np.flatnonzero(dones).tolist():
                self.reset_infos[i] = out[i]  # what the reset gave, as SB3's envs keep it
                out[i] = final[i]
                out[i]["terminal_observation"] = infos["final_obs"][i]
        for i in range(self.num_envs):
            out[i]["TimeLimit.truncated"] = cut[i]  # on every step, as DummyVecEnv does
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def _envs(self, indices):
        return [self.venv.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(e, attr_name) for e in self._envs(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for e in self._envs(indices):
            setattr(e, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [getattr(e, method_name)(*method_args, **method_kwargs) for e in self._envs(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._envs(indices)]  # the batched env's envs are bare

    def get_images(self):
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs


def make_batched_vec_env(env_id: str, env_kwargs: dict, n_envs: int):
    """``n_envs`` envs of ``env_id`` in its native batched vector env, monitored (``VecMonitor``:
    the episode returns SB3 logs)."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import VecMonitor

    from .config import env_constructor_kwargs

    venv = gym.make_vec(_full_id(env_id), num_envs=n_envs, vectorization_mode="vector_entry_point",
                        autoreset_mode="SameStep", **env_constructor_kwargs(env_id, env_kwargs))
    return VecMonitor(BatchedVecEnv(venv))


class TimedVecEnv(VecEnvWrapper):
    """Adds up the wall time spent inside the envs' steps (``step_async`` + ``step_wait``: within the
    rollouts; the first ``reset``, before them, is not counted: under load a worker's first reset can
    take seconds), so ``train`` can tell the rollout's env time from the policy's (docs/vector.md).

    Every call into the envs is also one exchange that a stop signal never interrupts
    (:func:`prosthesis_agents.runlock.defer_stop`): SIGTERM or Ctrl-C in the middle of a
    SubprocVecEnv's sends and receives would leave the trainer waiting on a pipe no worker writes;
    it is raised when the exchange is complete (``step_async`` and ``step_wait`` are one)."""

    def __init__(self, venv: VecEnv):
        super().__init__(venv)
        self.env_seconds = 0.0

    def reset(self):
        with defer_stop():
            return self.venv.reset()

    def step_async(self, actions):
        t = time.perf_counter()
        with defer_stop(raise_pending=False):  # raised after step_wait: the workers are stepping
            self.venv.step_async(actions)
        self.env_seconds += time.perf_counter() - t

    def step_wait(self):
        t = time.perf_counter()
        with defer_stop():
            out = self.venv.step_wait()
        self.env_seconds += time.perf_counter() - t
        return out

    def get_attr(self, attr_name, indices=None):
        with defer_stop():
            return self.venv.get_attr(attr_name, indices)

    def set_attr(self, attr_name, value, indices=None):
        with defer_stop():
            return self.venv.set_attr(attr_name, value, indices)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        with defer_stop():
            return self.venv.env_method(method_name, *method_args, indices=indices, **method_kwargs)

    def env_is_wrapped(self, wrapper_class, indices=None):
        with defer_stop():
            return self.venv.env_is_wrapped(wrapper_class, indices)

    def close(self) -> None:
        close_vec_env(self.venv)


def close_vec_env(venv, timeout_s: float = 10.0) -> None:
    """Close ``venv``; a SubprocVecEnv in its chain is closed with a deadline: results it still
    waits for are read only while they come, each worker gets ``close`` and ``timeout_s`` to exit,
    then is terminated (then killed).  Never blocks on a pipe."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    e = venv
    while e is not None and not isinstance(e, SubprocVecEnv):
        e = getattr(e, "venv", None)
    if e is not None and not e.closed:
        deadline = time.monotonic() + timeout_s
        for remote in e.remotes:
            try:
                if e.waiting and remote.poll(max(deadline - time.monotonic(), 0.0)):
                    remote.recv()
                remote.send(("close", None))
            except (OSError, EOFError):  # a worker that is gone
                pass
        e.waiting = False
        for process in e.processes:
            process.join(max(deadline - time.monotonic(), 0.1))
            if process.is_alive():
                process.terminate()
                process.join(2.0)
            if process.is_alive():
                process.kill()
                process.join(2.0)
        for remote in e.remotes:
            remote.close()
        e.closed = True
    venv.close()
