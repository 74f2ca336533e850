"""``ProsthesisWalk-v1`` (and ``-v0``) and ``ProsthesisKnee-v0`` for N patients at once: native
:class:`gymnasium.vector.VectorEnv` s.

``gymnasium.make_vec("prosthesis_env:ProsthesisWalk-v1", num_envs=N,
vectorization_mode="vector_entry_point")`` builds :class:`ProsthesisWalkVectorEnv`
(``ProsthesisKnee-v0``: :class:`ProsthesisKneeVectorEnv`, the same machinery over the knee env).  It
holds N single envs (its ``env_class``: their resets, randomisation, seeds, heel strikes and gait
metrics are theirs) and steps their walkers in one compiled call
(:class:`~prosthesis_env.gait.walk_batch.WalkerBatch`); the step is the single env's own,
:func:`~prosthesis_env.envs.walk_step.walk_period`, over N rows, and a derived env's own terms
(the knee's damping command, observation entries, reward and infos) come from its hooks
(``_walker_commands``, ``_observation_extra``, ``_step_extra``).  Observations, rewards,
terminations, truncations and infos equal those of ``SyncVectorEnv`` over N ``gymnasium.make`` envs
step for step, dtypes included (``tests/test_walk_vector.py``).
Reset, seeds, autoreset, render: :class:`~prosthesis_env.envs.vector_base.BatchedVectorEnv`.  How it
is built: docs/vector.md.
"""

from __future__ import annotations

import inspect
from typing import Any, Optional

from gymnasium.vector import AutoresetMode

from .knee_env import ProsthesisKneeEnv
from .vector_base import BatchedVectorEnv
from .walk_env import ProsthesisWalkEnv
from .walk_step import BatchedInfos, BatchOfWalkers, walk_period

__all__ = ["ProsthesisWalkVectorEnv", "ProsthesisKneeVectorEnv"]


class ProsthesisWalkVectorEnv(BatchedVectorEnv):
    """N walking patients stepped together (module docstring; docs/vector.md).

    Arguments: ``num_envs``; ``max_episode_steps`` (the registration's 2000 by default: the
    episode is truncated there, as the ``TimeLimit`` of ``gymnasium.make`` does, with fresh gait
    metrics in its last info); ``autoreset_mode`` ``NEXT_STEP`` (Gymnasium's default) or
    ``SAME_STEP``; ``parallel``: run the rows on numba's threads (``prange``; None: when numba
    has more than one thread and N ≥ 8; ``NUMBA_NUM_THREADS=1`` turns it off: it pays on an idle
    machine and loses when other processes hold the cores, docs/vector.md);
    every other keyword is an argument of the single env (``env_id``'s, ``env_class``), the same for every env
    (``randomize`` draws each env's own patient), except ``backend``: only ``"lcp"`` batches (any
    other is refused with a ValueError; ``vectorization_mode="sync"`` or ``"async"`` runs
    ``ProsthesisWalk-v1``'s ``backend="pybullet"`` envs).  ``render_mode`` ``"rgb_array"``: ``render()``
    gives one frame per env.

    Infos are Gymnasium's batched dicts (a key's array and its ``_key`` mask), batched as
    ``SyncVectorEnv`` batches them (:func:`~prosthesis_env.envs.walk_step.batched_info`).
    """

    #: the single env each row is, and its registered ids by gait (the spec, the time limit)
    env_class: type = ProsthesisWalkEnv
    env_ids = {"default": "ProsthesisWalk-v1", "v0": "ProsthesisWalk-v0"}

    def __init__(self, num_envs: int = 1, max_episode_steps: Optional[int] = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, parallel: Optional[bool] = None,
                 render_mode: Optional[str] = None, **env_kwargs: Any):
        # the id whose spec the rows carry: the one registered with this gait
        # (an unknown gait is refused by the single env, naming it)
        own = inspect.signature(self.env_class).parameters["gait"].default  # the single env's default gait
        self.env_id = self.env_ids.get(env_kwargs.get("gait", own), self.env_ids[own])
        backend = env_kwargs.get("backend", "lcp")
        if backend != "lcp":
            raise ValueError(
                f"{type(self).__name__}: backend={backend!r} cannot be batched: this vector env steps its "
                "walkers in one compiled call of the in-house LCP loop (backend='lcp' only); for "
                f"backend={backend!r} use gymnasium.make_vec(..., vectorization_mode=\"sync\") or "
                f"vectorization_mode=\"async\" (one {self.env_id} env per patient)")
        super().__init__(num_envs, max_episode_steps, autoreset_mode, parallel, render_mode, **env_kwargs)
        self._physics = BatchOfWalkers(self.num_envs)
        self._metrics_cache: dict = {}  # the rows' batched gait metrics while none is refreshed

    # ---- the batch (vector_base.BatchedVectorEnv runs reset, step, autoreset) ---------------

    def _reset_env(self, i: int, infos: dict, seed=None, options=None) -> dict:
        """Reset env ``i`` through the single env (its draws, seeds, walker) and bind its walker."""
        e = self.envs[i]
        obs, info = e.reset(seed=seed, options=options)
        self._physics.bind(i, e.walker)
        self._obs[i] = obs
        self._steps[i] = 0
        return self._add_info(infos, info, i)

    def _step_rows(self, rows, a, rewards, terminated, truncated) -> dict:
        """Step the envs ``rows``: the single env's period (envs/walk_step.py), the walkers in one call."""
        envs = self.envs
        res = walk_period(envs, rows, a, self._physics, self._obs, parallel=self.parallel,
                          truncate_at=self.max_episode_steps)
        rewards[rows] = res.rewards[rows]
        terminated[rows] = res.terminated[rows]
        truncated[rows] = res.truncated[rows]
        self._steps[rows] += 1
        rows_l = rows.tolist()
        return BatchedInfos(res, self.num_envs, {i: envs[i]._metrics for i in rows_l}, self._metrics_cache)

    def __setstate__(self, state):
        # a copy's walkers are its own: its batch takes their state again, row by row
        self.__dict__.update(state)
        self._metrics_cache = {}
        for i, e in enumerate(self.envs):
            if e.walker is not None:
                self._physics.bind(i, e.walker)


class ProsthesisKneeVectorEnv(ProsthesisWalkVectorEnv):
    """``ProsthesisKnee-v0`` for N patients: :class:`ProsthesisWalkVectorEnv`'s machinery over N
    :class:`~prosthesis_env.envs.knee_env.ProsthesisKneeEnv` (its arguments; the semi-active
    walkers in the same compiled call, the knee damper in each row's device state).  The knee's
    damping command, its 3 observation entries, ``reward_knee`` and its infos are the knee env's
    own (its hooks, per env); everything else is the walk's (docs/vector.md).  Only
    ``backend="lcp"``, as the knee env itself."""

    env_class = ProsthesisKneeEnv
    env_ids = {"v0": "ProsthesisKnee-v0"}  # the knee env stays on the v0 gait (knee_env's Version History)
