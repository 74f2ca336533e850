"""One control period of the walking task for a set of rows: the step of ``ProsthesisWalk`` and
``ProsthesisKnee``, written once.

:meth:`ProsthesisWalkEnv.step <prosthesis_env.envs.walk_env.ProsthesisWalkEnv.step>` is the case
N = 1 (its walker advanced by its own loop, on any backend: :class:`OneWalker`) and the batched
vector env's step the case of N rows (their walkers in one compiled call: :class:`BatchOfWalkers`),
as the drop's ``drop_period`` serves both drop envs.  :func:`walk_period` owns the period: the
device commands, the physics, the stump / speed terms, heel strikes and SIs, the reward, the
observation, the gait-metric refreshes and the info keys.  :func:`row_info` gives one row's info
as the single env returns it; :func:`batched_info` gives the rows' infos as ``SyncVectorEnv``
batches them (the same arrays, dtypes included).  docs/vector.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from prosthesis_env.gait.controller import S_FELL, S_NEVENTS
from prosthesis_env.gait.walk_batch import WalkerBatch
from prosthesis_env.gait.walk_kernel import NSIG, SIG
from prosthesis_env.physics.backend import PhysicsError

from .walk_terms import (
    REWARD_KEYS,
    mean_square_change,
    observations_into,
    period_terms_into,
    reward_terms_into,
    reward_weights,
)

__all__ = ["OneWalker", "BatchOfWalkers", "PeriodResult", "BatchedInfos", "walk_period", "row_info",
           "batched_info",
           "sync_column"]

_ACC = SIG.index("acc_axial")
_G = 9.81
_NO_SIG = np.zeros((1, 0, NSIG))


class OneWalker:
    """The physics of one row: the walker's own period (``Walker._advance``; any backend)."""

    n = 1

    def advance(self, walkers, rows, active, parallel=False):
        """{row: (status, sub-steps done, signal rows, recorded)} of each active row's period, or
        the PhysicsError a backend raised in it."""
        w = walkers[0]
        if not active[0]:
            return {}
        dst, recorded = w.period_buffer()
        try:
            st, nd = w._advance(w._dev, dst)
        except PhysicsError as exc:  # a backend that raises (the in-house one returns a status)
            return {0: exc}
        return {0: (st, nd, dst, recorded)}

    def stacks(self, walkers):
        """The rows' state as (N, ...) stacks: here views of the one walker's arrays."""
        w = walkers[0]
        sig = w.last_signals
        return {"q": w.sim.q[None], "v": w.sim.v[None], "cs": w.cs[None], "dev": w._dev[None],
                "events": w.events_array[None], "sig": _NO_SIG if sig is None else sig[None]}


class BatchOfWalkers:
    """The physics of N rows: their walkers' states stacked, one compiled call
    (:class:`~prosthesis_env.gait.walk_batch.WalkerBatch`; the in-house backend only)."""

    def __init__(self, n: int):
        self.n = int(n)
        self.batch = WalkerBatch(self.n)

    def bind(self, i: int, w) -> None:
        self.batch.bind(i, w)

    def advance(self, walkers, rows, active, parallel=False):
        batch = self.batch
        batch.step(np.array(active), parallel=parallel)
        sig = batch.arrays["sig"]
        done, status = batch.done.tolist(), batch.status.tolist()
        out = {}
        for i in rows:
            w = walkers[i]
            if active[i]:
                nd = done[i]
                dst, recorded = w.period_buffer()
                dst[:nd] = sig[i, :nd]
                out[i] = (status[i], nd, dst, recorded)
            elif w.last_signals is not None:  # a walker that had fallen: its last period, as one env reads it
                ns = len(w.last_signals)
                sig[i, :ns] = w.last_signals
        return out

    def stacks(self, walkers):
        return self.batch.arrays

    def __getstate__(self):
        # the rows' state lives in the walkers (they pickle themselves); a copy re-binds them
        return {"n": self.n}

    def __setstate__(self, state):
        self.__init__(state["n"])


@dataclass
class PeriodResult:
    """What :func:`walk_period` leaves for the rows it stepped (arrays over all N rows)."""

    rewards: np.ndarray      # (N,) float64
    terminated: np.ndarray   # (N,) bool
    truncated: np.ndarray    # (N,) bool: the step limit ``truncate_at`` reached
    columns: dict            # info key -> (N,) array: float64, or objects (the values the single env returns)
    extras: dict             # a derived env's infos: key -> [(row, value)]


def walk_period(envs: list, rows, a: np.ndarray, physics, obs: np.ndarray, parallel: bool = False,
                truncate_at: int | None = None) -> PeriodResult:
    """Step the envs ``rows`` (indices into ``envs``) one control period with the clipped actions
    ``a`` (N, n_act); writes their observations into ``obs`` (N, n_obs) and books each env's own
    state (commands, steps, heel strikes, metrics, last observation and action).  ``truncate_at``:
    the episode's step limit (a batched env's; ``TimeLimit`` with ``GaitMetricsAtEpisodeEnd`` for
    the single env): an episode that reaches it is truncated, with fresh gait metrics."""
    n = len(envs)
    rows = np.asarray(rows, dtype=np.int64)
    rows_l = rows.tolist()
    walkers = [e._walker for e in envs]
    # the per-env loops run over Python lists: numpy scalars would cost more than the work
    act, cmd_b, cmd_k = [False] * n, [0.0] * n, [0.0] * n
    for i in rows_l:
        e = envs[i]
        e._set_commands(a[i])
        dp = e._damper
        cmd_b[i], cmd_k[i] = b, k = e._beta_cmd, e._k_cmd
        act[i] = walkers[i].begin_period(k, b, None, dp.tau_s, np.inf if dp.k_rate_limit is None else dp.k_rate_limit,
                                         **e._walker_commands())
    periods = physics.advance(walkers, rows_l, act, parallel)
    err, live, times, ns = [None] * n, [False] * n, [0.0] * n, [0] * n
    for i in rows_l:
        w = walkers[i]
        period = periods.get(i)
        if isinstance(period, PhysicsError):
            err[i] = str(period)
            ns[i] = 0 if w.last_signals is None else len(w.last_signals)
        elif period is not None:
            st, nd, dst, recorded = period
            try:
                live[i] = w.end_period(st, nd, dst, recorded)
            except PhysicsError as exc:
                err[i] = str(exc)
            ns[i] = nd
        elif w.last_signals is not None:
            ns[i] = len(w.last_signals)
        times[i] = w.sim.time
    arrays = physics.stacks(walkers)
    sig, cs, dev = arrays["sig"], arrays["cs"], arrays["dev"]
    errors = np.array(err, dtype=object)
    alive, nsig = np.array(live), np.array(ns, dtype=np.int64)
    cmd = np.column_stack((cmd_b, cmd_k))  # β*, k*
    for i in rows_l:
        envs[i]._steps += 1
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
    asym = np.zeros(n)
    for i in rows[cs[rows, S_NEVENTS] != [envs[i]._n_events_seen for i in rows_l]].tolist():
        hs[i], si = envs[i]._heel_strike()
        if si is not None:
            asym[i] = envs[i]._asymmetry(si)
    change = np.zeros(n)
    change[rows] = mean_square_change(a[rows], np.array([envs[i]._prev_action for i in rows_l]))
    v_target, rest, step_time, ranges = np.zeros(n), np.ones(n), np.ones(n), np.zeros((n, 4))
    for i in rows_l:
        e = envs[i]
        v_target[i], rest[i], step_time[i], ranges[i] = e._v_target, walkers[i].rest, e._step_time, e._device_ranges()
    parts = np.zeros((n, len(REWARD_KEYS) + 1))
    reward_terms_into(parts, rows, failed, terms[:, 1], terms[:, 0], asym, change, v_target, weights)
    rewards = parts[:, -1].copy()
    ok = rows[errors[rows] == None]  # noqa: E711  (after a physics failure: the last observation)
    acc = np.zeros(n)
    has = ok[nsig[ok] > 0]
    acc[has] = sig[has, nsig[has] - 1, _ACC] / _G
    device = np.column_stack((dev[:, 2], cmd[:, 0], dev[:, 0], cmd[:, 1]))
    e0 = envs[rows_l[0]]
    nw = e0._obs_low.shape[0]
    observations_into(obs, ok, arrays["q"], arrays["v"], cs, rest, acc, step_time, ranges, device,
                      e0._obs_low, e0._obs_high)
    if obs.shape[1] > nw:  # a derived env's further entries (the knee's), or the walk's SIs
        for i in ok.tolist():
            obs[i, nw:] = envs[i]._observation_extra()
    terminated = np.zeros(n, bool)
    terminated[rows] = failed[rows] | ~alive[rows]
    truncated = np.zeros(n, bool)
    if truncate_at is not None:
        truncated[rows] = [envs[i]._steps >= truncate_at for i in rows_l]
    ended = (terminated | truncated).tolist()
    for i in rows_l:
        e = envs[i]
        e._prev_action = a[i]
        if err[i] is None:
            e._last_obs = obs[i].copy()
        else:
            obs[i] = e._last_obs
        # the metric refreshes: at an end, every metrics_every steps and at the registered limit
        st = e._steps
        if ended[i] or st % e.metrics_every == 0 or st == e._time_limit:
            e._refresh_metrics()
    extras: dict[str, list] = {}
    for i in rows_l:  # a derived env's own reward term and infos (the knee's)
        r, extra = envs[i]._step_extra()
        if extra or r:
            rewards[i] += r
        for key, val in extra.items():
            extras.setdefault(key, []).append((i, val))
    columns = {key: parts[:, k] for k, key in enumerate(REWARD_KEYS)}
    si_len, si_time, gm_time = (np.full(n, None, dtype=object) for _ in range(3))
    fell_obj = np.full(n, None, dtype=object)
    for i in rows_l:
        e = envs[i]
        x, y = e._si
        si_len[i] = None if x is None else np.float64(x)
        si_time[i] = None if y is None else np.float64(y)
        gm_time[i] = None if e._metrics_time is None else np.float64(e._metrics_time)
        fell_obj[i] = np.bool_(fell[i])
    columns.update(
        fell=fell_obj, physics_error=errors, time_s=np.array(times), speed_m_s=terms[:, 1].copy(),
        target_speed_m_s=v_target, stump_decel_g=terms[:, 2].copy(),
        beta_n_s_m=dev[:, 2].copy(), k_n_m=dev[:, 0].copy(), beta_command_n_s_m=cmd[:, 0].copy(),
        k_command_n_m=cmd[:, 1].copy(), heel_strike=hs, step_length_si=si_len, step_time_si=si_time,
    )
    columns["gait_metrics_time_s"] = gm_time
    return PeriodResult(rewards, terminated, truncated, columns, extras)


#: the info keys of a step after the reward terms, in the order the single env returns them (then
#: ``gait_metrics``, from each env's own metrics, ``gait_metrics_time_s`` and a derived env's extras)
_TAIL = ("fell", "physics_error", "time_s", "speed_m_s", "target_speed_m_s", "stump_decel_g", "beta_n_s_m",
         "k_n_m", "beta_command_n_s_m", "k_command_n_m", "heel_strike", "step_length_si", "step_time_si")


def row_info(res: PeriodResult, i: int, metrics: dict) -> dict:
    """Row ``i``'s info, as the single env returns it (numpy scalars, None, strings, a metrics dict)."""
    cols = res.columns
    info: dict[str, Any] = {key: cols[key][i] for key in REWARD_KEYS}
    for key in _TAIL:
        info[key] = cols[key][i]
    info["gait_metrics"] = metrics
    info["gait_metrics_time_s"] = cols["gait_metrics_time_s"][i]
    for key, vals in res.extras.items():
        info[key] = next(v for r, v in vals if r == i)
    return info


class BatchedInfos:
    """A period's infos over its rows, batched on demand for any subset of them (``SyncVectorEnv``
    batches an ended episode's step info apart from the others' in ``SAME_STEP`` autoreset)."""

    def __init__(self, res: PeriodResult, n: int, metrics: dict, tree_cache: dict | None = None):
        self.res, self.n, self.metrics, self.tree_cache = res, n, metrics, tree_cache

    def batch(self, rows) -> dict:
        return batched_info(self.res, [int(i) for i in rows], self.n, self.metrics, self.tree_cache)


def batched_info(res: PeriodResult, rows, n: int, metrics, tree_cache: dict | None = None) -> dict:
    """The rows' infos batched as ``SyncVectorEnv`` batches the single envs' (Gymnasium's
    ``VectorEnv._add_info``: a key's array takes the type of its first row's value, its ``_key``
    mask marks the rows); ``metrics``: the rows' gait-metrics dicts, by row; ``tree_cache``: a dict
    the caller keeps, so that metrics unchanged since the last step are not batched again."""
    rows = list(rows)
    mask = np.zeros(n, bool)
    mask[rows] = True
    out: dict[str, Any] = {}

    def put(key, col):
        out[key] = col
        out[f"_{key}"] = mask.copy()

    cols = res.columns
    for key in (*REWARD_KEYS, *_TAIL):
        col = cols[key]
        if col.dtype == np.float64:  # numbers in every row: float64, zeros elsewhere (sync_column's rule)
            arr = np.zeros(n)
            arr[rows] = col[rows]
            put(key, arr)
        else:
            put(key, sync_column([col[i] for i in rows], rows, n))
    put("gait_metrics", _metrics_tree(tree_cache, [metrics[i] for i in rows], rows, n))
    put("gait_metrics_time_s", sync_column([cols["gait_metrics_time_s"][i] for i in rows], rows, n))
    asked = set(rows)
    for key, vals in res.extras.items():
        vals = [(r, v) for r, v in vals if r in asked]
        if vals:
            put(key, sync_column([v for _, v in vals], [r for r, _ in vals], n))
    return out


def sync_column(values: list, rows: list, n: int) -> np.ndarray:
    """``values`` (of the envs ``rows``, in order) as Gymnasium's ``VectorEnv._add_info`` batches
    them: an array of the first value's type (a number's: zeros elsewhere; an array's shape; else
    objects, None elsewhere), each value put in its row."""
    first = values[0]
    t = type(first)
    if t in (int, float, bool) or issubclass(t, np.number):
        arr = np.zeros(n, dtype=t)
    elif isinstance(first, np.ndarray):
        arr = np.zeros((n, *first.shape), dtype=first.dtype)
    else:
        arr = np.full(n, None, dtype=object)
    for i, v in zip(rows, values):
        arr[i] = v
    return arr


def _metrics_tree(cache: dict | None, dicts: list, rows: list, n: int) -> dict:
    """:func:`_sync_tree` of the rows' metrics, from ``cache`` while the same dicts are asked for
    (an env's metrics dict is replaced, never changed, at each refresh); a fresh copy each time."""
    if cache is None:
        return _sync_tree(dicts, rows, n)
    key = (tuple(rows), tuple(map(id, dicts)))
    if cache.get("key") != key:
        # the dicts themselves are kept too, so that their ids cannot be reused while cached
        cache.update(key=key, dicts=dicts, tree=_sync_tree(dicts, rows, n))
    return _copy_tree(cache["tree"])


def _copy_tree(tree: dict) -> dict:
    return {k: _copy_tree(v) if isinstance(v, dict) else v.copy() for k, v in tree.items()}


def _sync_tree(dicts: list, rows: list, n: int) -> dict:
    """Nested dicts (one per row) batched as ``_add_info`` batches them, key by key."""
    out: dict[str, Any] = {}
    keys: dict[str, None] = {}
    for d in dicts:
        keys.update(dict.fromkeys(d))
    for key in keys:
        if key.startswith("_"):
            continue  # the env's own bookkeeping (walk_info._copy_metrics leaves it out)
        have = [(r, d[key]) for r, d in zip(rows, dicts) if key in d]
        m = np.zeros(n, bool)
        m[[r for r, _ in have]] = True
        if isinstance(have[0][1], dict):
            out[key] = _sync_tree([v for _, v in have], [r for r, _ in have], n)
        else:
            out[key] = sync_column([v for _, v in have], [r for r, _ in have], n)
        out[f"_{key}"] = m
    return out
