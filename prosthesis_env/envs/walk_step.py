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

from prosthesis_env.devices.device_state import DEV_BETA, DEV_K
from prosthesis_env.gait.controller import S_FELL, S_NEVENTS
from prosthesis_env.gait.walk_batch import WalkerBatch
from prosthesis_env.gait.walk_kernel import NSIG, SIG
from prosthesis_env.physics.backend import PhysicsError

from .walk_terms import NPAR, PAR_BETA_CMD, PAR_K_CMD, PAR_V_TARGET, REWARD_KEYS, period_rows_into, reward_weights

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
    # the rows' scalars for the compiled arithmetic, each env's own (a weight or threshold set on one
    # env holds for it), and their heel strikes: only an env with new gait events can have one
    nact = a.shape[1]
    block = np.zeros((n, NPAR + nact + 1 + len(REWARD_KEYS) + 1 + 3))  # one allocation, sliced
    par, prev = block[:, :NPAR], block[:, NPAR:NPAR + nact]
    asym = block[:, NPAR + nact]
    parts = block[:, NPAR + nact + 1:NPAR + nact + 2 + len(REWARD_KEYS)]
    terms = block[:, NPAR + nact + 2 + len(REWARD_KEYS):]
    hs = [None] * n
    ncs = cs[:, S_NEVENTS].tolist()
    for i in rows_l:
        e = envs[i]
        e._steps += 1
        par[i] = (cmd_b[i], cmd_k[i], e.comfort_decel_g, e._decel_window(), e._v_target, walkers[i].rest,
                  e._step_time, *e._device_ranges(), *reward_weights(e), err[i] is not None)
        prev[i] = e._prev_action
        if ncs[i] != e._symmetry.n_events_seen:
            hs[i], si = e._symmetry.update(e._walker, e.asymmetry_steps)
            if si is not None:
                asym[i] = e._asymmetry(si)
    nsig = np.array(ns, dtype=np.int64)
    e0 = envs[rows_l[0]]
    nw = e0._obs_low.shape[0]
    period_rows_into(rows, par, a, prev, asym, sig, nsig, arrays["events"], arrays["q"], arrays["v"], cs, dev,
                     e0._obs_low, e0._obs_high, obs, parts, terms)
    rewards = parts[:, -1].copy()
    fell = cs[:, S_FELL] != 0.0
    errors = np.array(err, dtype=object)
    ok = [i for i in rows_l if err[i] is None]
    if obs.shape[1] > nw:  # a derived env's further entries (the knee's), the walk's SIs, the fitting's
        for i in ok:
            obs[i, nw:] = envs[i].observation_tail()
    terminated = np.zeros(n, bool)
    for i in rows_l:
        terminated[i] = fell[i] or err[i] is not None or not live[i]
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
    objects = np.full((5, n), None, dtype=object)  # fell, heel strike, the SIs, the metrics' time
    for i in rows_l:
        e = envs[i]
        x, y = e._symmetry.si
        objects[0, i] = np.bool_(fell[i])
        objects[1, i] = hs[i]
        objects[2, i] = None if x is None else np.float64(x)
        objects[3, i] = None if y is None else np.float64(y)
        objects[4, i] = None if e._metrics_time is None else np.float64(e._metrics_time)
    columns.update(
        fell=objects[0], physics_error=errors, time_s=np.array(times), speed_m_s=terms[:, 1],
        target_speed_m_s=par[:, PAR_V_TARGET], stump_decel_g=terms[:, 2],
        beta_n_s_m=dev[:, DEV_BETA].copy(), k_n_m=dev[:, DEV_K].copy(), beta_command_n_s_m=par[:, PAR_BETA_CMD],
        k_command_n_m=par[:, PAR_K_CMD], heel_strike=objects[1], step_length_si=objects[2], step_time_si=objects[3],
    )
    columns["gait_metrics_time_s"] = objects[4]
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
