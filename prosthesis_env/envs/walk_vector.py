"""``ProsthesisWalk-v1`` (and ``-v0``) and ``ProsthesisKnee-v0`` for N patients at once: native
:class:`gymnasium.vector.VectorEnv` s.

``gymnasium.make_vec("prosthesis_env:ProsthesisWalk-v1", num_envs=N,
vectorization_mode="vector_entry_point")`` builds :class:`ProsthesisWalkVectorEnv`
(``ProsthesisKnee-v0``: :class:`ProsthesisKneeVectorEnv`, the same machinery over the knee env).  It
holds N single envs (its ``env_class``: their resets, randomisation, seeds, heel strikes and gait
metrics are theirs) and steps their walkers in one compiled call
(:class:`~prosthesis_env.gait.walk_batch.WalkerBatch`); the observation and reward arithmetic is
the single env's (:mod:`~prosthesis_env.envs.walk_terms`) over the batch, and a derived env's own
terms (the knee's damping command, observation entries, reward and infos) come from its hooks
(``_walker_commands``, ``_observation_extra``, ``_step_extra``), called per env as its ``step``
calls them.  Observations, rewards, terminations, truncations and infos equal those of
``SyncVectorEnv`` over N ``gymnasium.make`` envs step for step (``tests/test_walk_vector.py``).
Reset, seeds, autoreset, render: :class:`~prosthesis_env.envs.vector_base.BatchedVectorEnv`.  How it
is built: docs/vector.md.
"""

from __future__ import annotations

import inspect
from typing import Any, Optional

import numpy as np
from gymnasium.vector import AutoresetMode

from prosthesis_env.gait.controller import S_FELL, S_NEVENTS
from prosthesis_env.gait.walk_batch import WalkerBatch
from prosthesis_env.gait.walk_kernel import SIG
from prosthesis_env.physics.backend import PhysicsError

from .knee_env import ProsthesisKneeEnv
from .vector_base import BatchedVectorEnv, info_column, with_mask
from .walk_env import ProsthesisWalkEnv
from .walk_terms import (
    REWARD_KEYS,
    mean_square_change,
    observations_into,
    period_terms_into,
    reward_terms_into,
    reward_weights,
)

__all__ = ["ProsthesisWalkVectorEnv", "ProsthesisKneeVectorEnv"]

_ACC = SIG.index("acc_axial")
_G = 9.81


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

    Infos are Gymnasium's batched dicts (a key's array and its ``_key`` mask); the keys that may
    hold None or a string (``physics_error``, ``heel_strike``, the SIs, ``gait_metrics_time_s``)
    and the leaves of ``gait_metrics`` are object arrays.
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
        first = self.envs[0]
        n, n_act = self.num_envs, first.action_space.shape[0]
        self._batch = WalkerBatch(n)
        self._prev = np.zeros((n, n_act))
        self._ranges = np.zeros((n, 4))
        self._rest = np.ones(n)
        self._step_time = np.ones(n)
        self._v_target = np.zeros(n)
        self._gm = _RowInfos(n)  # each env's last gait metrics, as a batched info
        # the walk's 29 observation entries are computed here over the batch; a derived env's
        # further ones (the knee's 3) and its step terms come from its hooks, per env
        self._n_walk_obs = first._obs_low.shape[0]
        self._obs_extra = first.observation_space.shape[0] > self._n_walk_obs
        self._has_step_extra = type(first)._step_extra is not ProsthesisWalkEnv._step_extra

    # ---- the batch (vector_base.BatchedVectorEnv runs reset, step, autoreset) ---------------

    def _reset_env(self, i: int, infos: dict, seed=None, options=None) -> dict:
        """Reset env ``i`` through the single env (its draws, seeds, walker) and bind its walker."""
        e = self.envs[i]
        obs, info = e.reset(seed=seed, options=options)
        self._batch.bind(i, e.walker)
        self._obs[i] = obs
        self._prev[i] = e._prev_action
        self._ranges[i] = e._device_ranges()
        self._rest[i] = e.walker.rest
        self._step_time[i] = e._step_time
        self._v_target[i] = e._v_target
        self._steps[i] = 0
        self._gm.put(i, e._metrics)
        return self._add_info(infos, info, i)

    def _step_rows(self, rows, a, rewards, terminated, truncated) -> dict:
        """Step the envs ``rows``: the single env's step, the walkers in one call (docs/vector.md)."""
        n = self.num_envs
        envs = self.envs
        batch = self._batch
        arrays = batch.arrays
        sig, cs, dev = arrays["sig"], arrays["cs"], arrays["dev"]
        # the per-env loops run over Python lists: numpy scalars would cost more than the work
        rows_l = rows.tolist()
        act, cmd_b, cmd_k = [False] * n, [0.0] * n, [0.0] * n
        for i in rows_l:
            e = envs[i]
            e._set_commands(a[i])
            dp = e._damper
            cmd_b[i], cmd_k[i] = b, k = e._beta_cmd, e._k_cmd
            act[i] = e._walker.begin_period(k, b, None, dp.tau_s,
                                             np.inf if dp.k_rate_limit is None else dp.k_rate_limit,
                                             **e._walker_commands())
        active = np.array(act)
        batch.step(active, parallel=self.parallel)
        done, status = batch.done.tolist(), batch.status.tolist()
        err, live, times, ns = [None] * n, [False] * n, [0.0] * n, [0] * n
        for i in rows_l:
            w = envs[i]._walker
            if act[i]:
                nd = done[i]
                dst, recorded = w.period_buffer()
                dst[:nd] = sig[i, :nd]
                try:
                    live[i] = w.end_period(status[i], nd, dst, recorded)
                except PhysicsError as exc:
                    err[i] = str(exc)
                ns[i] = nd
            elif w.last_signals is not None:  # a walker that had fallen: the single env reads its last period
                ns[i] = len(w.last_signals)
                sig[i, :ns[i]] = w.last_signals
            times[i] = w.sim.time
        errors = np.array(err, dtype=object)
        alive, time_s, nsig = np.array(live), np.array(times), np.array(ns, dtype=np.int64)
        cmd = np.column_stack((cmd_b, cmd_k))  # β*, k*
        self._steps[rows] += 1
        steps = self._steps.tolist()
        for i in rows_l:
            envs[i]._steps = steps[i]
        fell = np.zeros(n, bool)
        fell[rows] = cs[rows, S_FELL] != 0.0
        failed = fell | (errors != None)  # noqa: E711  (an object array: element-wise)
        terms = np.zeros((n, 3))
        # each env's own reward parameters (a weight or threshold set on one env holds for it)
        comfort, window, weights = np.zeros(n), np.zeros(n), np.zeros((n, 6))
        for i in rows_l:
            e = envs[i]
            comfort[i], window[i], weights[i] = e.comfort_decel_g, e._decel_window(), reward_weights(e)
        period_terms_into(terms, rows, sig, nsig, arrays["events"], cs, comfort, window)
        # heel strikes: only an env with new gait events can have one
        hs = np.full(n, None, dtype=object)
        si_len = np.full(n, None, dtype=object)
        si_time = np.full(n, None, dtype=object)
        asym = np.zeros(n)
        for i in rows[cs[rows, S_NEVENTS] != [envs[i]._n_events_seen for i in rows_l]].tolist():
            hs[i], si = envs[i]._heel_strike()
            if si is not None:
                asym[i] = envs[i]._asymmetry(si)
        for i in rows_l:
            x, y = envs[i]._si
            if x is not None:
                si_len[i] = np.float64(x)
            if y is not None:
                si_time[i] = np.float64(y)
        change = np.zeros(n)
        change[rows] = mean_square_change(a[rows], self._prev[rows])
        parts = np.zeros((n, len(REWARD_KEYS) + 1))
        reward_terms_into(parts, rows, failed, terms[:, 1], terms[:, 0], asym, change, self._v_target, weights)
        rewards[rows] = parts[rows, -1]
        self._prev[rows] = a[rows]
        ok = rows[errors[rows] == None]  # noqa: E711  (after a physics failure: the last observation)
        acc = np.zeros(n)
        has = ok[nsig[ok] > 0]
        acc[has] = sig[has, nsig[has] - 1, _ACC] / _G
        device = np.column_stack((dev[:, 2], cmd[:, 0], dev[:, 0], cmd[:, 1]))
        e0 = envs[0]
        observations_into(self._obs, ok, arrays["q"], arrays["v"], cs, self._rest, acc, self._step_time,
                          self._ranges, device, e0._obs_low, e0._obs_high)
        if self._obs_extra:
            nw = self._n_walk_obs
            for i in ok.tolist():
                self._obs[i, nw:] = envs[i]._observation_extra()
        terminated[rows] = failed[rows] | ~alive[rows]
        if self.max_episode_steps is not None:
            truncated[rows] = self._steps[rows] >= self.max_episode_steps
        ended = (terminated | truncated).tolist()
        obs = self._obs.copy()  # rows of a fresh array: each env's _last_obs (and a fresh `a`: _prev_action)
        for i in rows_l:
            e = envs[i]
            st = steps[i]
            e._prev_action = a[i]
            if err[i] is None:
                e._last_obs = obs[i]
            else:
                self._obs[i] = e._last_obs
            # the single env's refreshes, and GaitMetricsAtEpisodeEnd's at the time limit
            if ended[i] or st % e.metrics_every == 0 or st == e._time_limit:
                e._refresh_metrics()
                self._gm.put(i, e._metrics)
        extras: dict[str, list] = {}
        if self._has_step_extra:  # a derived env's own reward term and infos (the knee's), as its step adds them
            extra_r = np.zeros(n)
            for i in rows_l:
                extra_r[i], extra = envs[i]._step_extra()
                for key, val in extra.items():
                    extras.setdefault(key, []).append((i, val))
            rewards[rows] += extra_r[rows]
        mask = np.zeros(n, bool)
        mask[rows] = True
        info: dict[str, Any] = {}
        for k, key in enumerate(REWARD_KEYS):
            info[key] = parts[:, k].copy()
        for key, vals in extras.items():
            info[key] = info_column(vals, n)
        info.update(
            fell=fell, physics_error=errors, time_s=time_s, speed_m_s=terms[:, 1].copy(),
            target_speed_m_s=self._v_target.copy(), stump_decel_g=terms[:, 2].copy(),
            beta_n_s_m=dev[:, 2].copy(), k_n_m=dev[:, 0].copy(), beta_command_n_s_m=cmd[:, 0].copy(),
            k_command_n_m=cmd[:, 1].copy(), heel_strike=hs, step_length_si=si_len, step_time_si=si_time,
        )
        info = {key: val for k, v in info.items() for key, val in ((k, v), (f"_{k}", mask.copy()))}
        info["gait_metrics"] = self._gm.copy(mask)
        info["_gait_metrics"] = mask.copy()
        gm_time = np.full(n, None, dtype=object)
        for i in rows_l:
            t = envs[i]._metrics_time
            if t is not None:
                gm_time[i] = np.float64(t)
        info["gait_metrics_time_s"] = gm_time
        info["_gait_metrics_time_s"] = mask.copy()
        return info


class ProsthesisKneeVectorEnv(ProsthesisWalkVectorEnv):
    """``ProsthesisKnee-v0`` for N patients: :class:`ProsthesisWalkVectorEnv`'s machinery over N
    :class:`~prosthesis_env.envs.knee_env.ProsthesisKneeEnv` (its arguments; the semi-active
    walkers in the same compiled call, the knee damper in each row's device state).  The knee's
    damping command, its 3 observation entries, ``reward_knee`` and its infos are the knee env's
    own (its hooks, per env); everything else is the walk's (docs/vector.md).  Only
    ``backend="lcp"``, as the knee env itself."""

    env_class = ProsthesisKneeEnv
    env_ids = {"v0": "ProsthesisKnee-v0"}  # the knee env stays on the v0 gait (knee_env's Version History)


class _RowInfos:
    """A batched info dict (leaves: object arrays, ``_key`` masks) whose rows are replaced one
    env at a time: each env's last gait metrics, which change every few hundred steps."""

    def __init__(self, n: int):
        self.n = n
        self.tree: dict[str, Any] = {}

    def put(self, i: int, d: dict) -> None:
        _clear_row(self.tree, i)
        _put_row(self.tree, i, d, self.n)

    def copy(self, mask: np.ndarray) -> dict:
        return with_mask(self.tree, mask)


def _clear_row(tree: dict, i: int) -> None:
    for key, val in tree.items():
        if key.startswith("_"):
            val[i] = False
        elif isinstance(val, dict):
            _clear_row(val, i)
        else:
            val[i] = None


def _put_row(tree: dict, i: int, d: dict, n: int) -> None:
    for key, val in d.items():
        if key.startswith("_"):
            continue  # the env's own bookkeeping (_nested)
        if isinstance(val, dict):
            _put_row(tree.setdefault(key, {}), i, val, n)
        else:
            tree.setdefault(key, np.full(n, None, dtype=object))[i] = val
        tree.setdefault(f"_{key}", np.zeros(n, bool))[i] = True
