"""The drop env's control period, compiled, for one env and for a batch: the damper, the physics
sub-steps, the accelerometer, the episode's bookkeeping, the reward terms and the observation.

:class:`~prosthesis_env.envs.drop_env.ProsthesisDropEnv` runs :func:`drop_period` on its own arrays,
the batched :class:`~prosthesis_env.envs.drop_vector.ProsthesisDropVectorEnv` runs it on every row
of the stacked arrays in one call (:func:`drop_periods`); :func:`step_info` turns the results
into the step's info for both.  So the vector env's observations, rewards and infos are the
single env's by construction (docs/vector.md).  The definitions (units, bounds, the reward terms)
are those of the env's docstring.

Each env's state is a few arrays (the names of :data:`PERIOD_ARRAYS`): its LCP backend's
(:meth:`~prosthesis_env.physics.lcp_backend.LcpBackend.kernel_arrays`, ``q``, ``v``, the
impulses, the solver's counters), and the env's own ``config`` (constants of the episode: the
``C_*`` slots), ``state`` (what changes: the damper, the time, the accelerometer filter, the
impact, compression, peak and energy bookkeeping, the action: the ``S_*`` slots), ``obs`` (the
last valid observation) and ``out`` (the period's results: the ``O_*`` slots).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from prosthesis_env.devices.mr_damper import damper_step
from prosthesis_env.devices.mr_damper import unit_to_value_compiled as _value
from prosthesis_env.devices.mr_damper import value_to_action_compiled as _norm
from prosthesis_env.model.drop_multibody import PYLON
from prosthesis_env.physics.backend import step_failure_message
from prosthesis_env.physics.stepper import (
    C_STEPS,
    FAILED,
    NONFINITE,
    STATUS_NAMES,
    add_counts,
    model_views,
    step_n_views,
    ws_views,
)
from prosthesis_env.signals import biquad_step

__all__ = ["REWARD_KEYS", "PERIOD_ARRAYS", "drop_period", "drop_periods", "observation_into", "step_info",
           "physics_error_message"]

#: The reward terms in the order they are summed (env docstring, Rewards)
REWARD_KEYS = ("reward_alive", "reward_deceleration", "reward_compression", "reward_action_rate",
               "reward_settling", "reward_failure")

#: :func:`drop_period`'s per-env arrays, in its argument order (the batch stacks each)
PERIOD_ARRAYS = ("mf", "mi", "wsf", "wsi", "q", "v", "pn", "pt", "plim", "pn_sum", "pt_sum", "counts",
                 "total_counts", "stats", "config", "state", "obs", "out")

# ---- config: constants of the episode -------------------------------------------------------------
C_H, C_G, C_DM, C_L0, C_D1, C_NSUB = 0, 1, 2, 3, 4, 5  # step (s), g, spring rest offset, l0, d1, sub-steps
C_TAU, C_BETA_MIN, C_BETA_MAX, C_K_RATE, C_K_MIN, C_K_MAX = 6, 7, 8, 9, 10, 11  # damper (k rate: inf = none)
C_FILTER = 12  # 5 slots: the accelerometer's biquad (signals.LowPass2.coefficients)
C_GAP_TOL, C_ERP, C_EXPLICIT, C_MAX_PIVOTS, C_LCP_TOL = 17, 18, 19, 20, 21  # the LCP backend's
C_COMFORT, C_SOFT_LIMIT, C_LIMIT = 22, 23, 24  # g; compression fractions
C_WEIGHTS = 25  # 6 slots: alive, deceleration, compression, action rate, settling, failure
C_NACT, C_LOAD, C_HEIGHT = 31, 32, 33  # action entries; the episode's m1 (kg) and drop height (m)
NCONFIG = 34

# ---- state: what a period changes ---------------------------------------------------------------------
S_BETA, S_BETA_CMD, S_K, S_K_CMD = 0, 1, 2, 3  # the damper now and commanded
S_TIME = 4  # s since the release (the backend's time)
S_FILTER = 5  # 2 slots: the accelerometer filter's state (z1, z2)
S_ACCEL = 7  # m/s², the filtered stump acceleration (the filter's output)
S_CONTACT = 8  # 1.0 while the sole touches the ground (normal impulse > 0 in the last sub-step)
S_IMPACT = 9  # s, the time of the first impact (NaN before it)
S_COMPRESSION, S_MAX_COMPRESSION = 10, 11
S_PEAK = 12  # g, the peak filtered stump acceleration since the impact
S_DISSIPATED = 13  # J, by the damper
S_ACTION, S_PREV = 14, 16  # 2 slots each: the action (clipped), the previous one (the action-rate term)
NSTATE = 18

# ---- out: the period's results ----------------------------------------------------------------------------
O_TERMS = 0  # 6 slots: the reward terms (REWARD_KEYS)
O_REWARD, O_DONE, O_OVER, O_STATUS, O_STEP_PEAK = 6, 7, 8, 9, 10  # sum; sub-steps done; over-compressed;
NOUT = 11  # the stepper's failure status (0: none); the period's peak filtered stump acceleration (g)

NOBS = 13


@njit(cache=True)
def observation_into(obs, q, v, config, state, low, high):
    """The observation (float32 ``obs``, 13) of the env's docstring: NaN reads 0, every entry
    clipped to [``low``, ``high``] (what ``np.clip(np.nan_to_num(x), low, high)`` gives)."""
    x = np.empty(NOBS)
    l0, g = config[C_L0], config[C_G]
    t = state[S_TIME]
    x[0] = (config[C_DM] - q[1]) / l0
    x[1] = -v[1] / l0
    x[2] = v[0] + v[1]
    x[3] = state[S_ACCEL] / g
    x[4] = q[0] - config[C_D1]
    x[5] = v[0]
    x[6] = state[S_CONTACT]
    b_lo, b_hi, k_lo, k_hi = config[C_BETA_MIN], config[C_BETA_MAX], config[C_K_MIN], config[C_K_MAX]
    x[7] = _norm(state[S_BETA], b_lo, b_hi)
    x[8] = _norm(state[S_BETA_CMD], b_lo, b_hi)
    x[9] = _norm(state[S_K], k_lo, k_hi)
    x[10] = _norm(state[S_K_CMD], k_lo, k_hi)
    impact = state[S_IMPACT]
    x[11] = 0.0 if np.isnan(impact) else t - impact
    x[12] = t
    for j in range(NOBS):
        y = x[j]
        if np.isnan(y):
            y = 0.0
        lo, hi = np.float64(low[j]), np.float64(high[j])
        if y < lo:
            y = lo
        if y > hi:
            y = hi
        obs[j] = np.float32(y)


@njit(cache=True)
def drop_period(mf, mi, wsf, wsi, q, v, pn, pt, plim, pn_sum, pt_sum, counts, total_counts, stats, config, state,
                obs, out, low, high):
    """One control period of one env (the env docstring's step): the damper commanded from
    ``state[S_ACTION:]``, then ``config[C_NSUB]`` sub-steps of the damper's lag and rate limit
    (``devices.mr_damper.damper_step``), its impedance on the stump coordinate, one step of the LCP
    stepper (``physics.stepper.step_n_views``: ``step_n_kernel`` as ``LcpBackend.step`` runs it, its
    counters kept), the accelerometer filter (``signals.biquad_step``), the contact, impact, compression,
    energy and reward sums; it stops at the sub-step that over-compresses the spring or fails.
    The reward terms, their sum and the period's results go to ``out``, the observation to ``obs``
    (left as it was after a physics failure: the last valid one)."""
    n = q.shape[0]
    zeros = np.zeros(n)
    K = np.zeros(n)
    B = np.zeros(n)
    qref = np.zeros(n)
    h, g, dm, l0 = config[C_H], config[C_G], config[C_DM], config[C_L0]
    qref[PYLON] = dm
    b_lo, b_hi = config[C_BETA_MIN], config[C_BETA_MAX]
    nact = int(config[C_NACT])
    state[S_BETA_CMD] = _value(state[S_ACTION], b_lo, b_hi)
    if nact == 2:
        state[S_K_CMD] = _value(state[S_ACTION + 1], config[C_K_MIN], config[C_K_MAX])
    tau, k_rate = config[C_TAU], config[C_K_RATE]
    coef = config[C_FILTER:C_FILTER + 5]
    fstate = state[S_FILTER:S_FILTER + 2]
    gap_tol, erp, explicit = config[C_GAP_TOL], config[C_ERP], config[C_EXPLICIT] != 0.0
    max_pivots, lcp_tol = int(config[C_MAX_PIVOTS]), config[C_LCP_TOL]
    comfort, soft, limit = config[C_COMFORT], config[C_SOFT_LIMIT], config[C_LIMIT]
    model = model_views(mf, mi)  # once a period: LcpBackend.step's step_n_kernel unpacks them every call
    ws = ws_views(wsf, wsi)
    decel_sum = 0.0
    compression_sum = 0.0
    settle_sum = 0.0
    step_peak = -np.inf
    done = 0
    over = False
    status = 0
    for _s in range(int(config[C_NSUB])):
        beta, k = damper_step(state[S_BETA], state[S_BETA_CMD], state[S_K], state[S_K_CMD], h, tau, b_lo, b_hi,
                              k_rate)
        state[S_BETA] = beta
        state[S_K] = k
        K[PYLON] = k
        B[PYLON] = beta
        v1_before = v[0] + v[1]
        for c in range(counts.shape[0]):
            counts[c] = 0
        st = step_n_views(model, ws, q, v, zeros, K, B, qref, zeros, h, gap_tol, erp, explicit, max_pivots,
                          lcp_tol, 1, pn, pt, plim, pn_sum, pt_sum, counts, stats)
        add_counts(total_counts, counts)
        state[S_TIME] += counts[C_STEPS] * h
        if st >= FAILED:  # FAILED, NONFINITE, NOT_SPD: the step failed (LcpBackend raises PhysicsError)
            status = st
            break
        finite = True
        for j in range(n):
            if not (np.isfinite(q[j]) and np.isfinite(v[j])):
                finite = False
        if not finite:  # defensive: the stepper reports a non-finite state itself
            status = NONFINITE
            break
        done += 1
        v1 = v[0] + v[1]
        acc = biquad_step((v1 - v1_before) / h, coef, fstate)
        state[S_ACCEL] = acc
        accel_g = acc / g
        contact = pn[0] > 0.0
        state[S_CONTACT] = 1.0 if contact else 0.0
        if contact and np.isnan(state[S_IMPACT]):
            state[S_IMPACT] = state[S_TIME]
        impacted = not np.isnan(state[S_IMPACT])
        compression = (dm - q[1]) / l0
        state[S_COMPRESSION] = compression
        state[S_DISSIPATED] += h * beta * v[1] * v[1]
        if accel_g > step_peak:
            step_peak = accel_g
        x = accel_g - comfort
        if x > 0.0:
            decel_sum += x * x
        x = compression - soft
        if x > 0.0:
            compression_sum += x * x
        if impacted:
            settle_sum += v1 * v1
        if compression > state[S_MAX_COMPRESSION]:
            state[S_MAX_COMPRESSION] = compression
        if impacted and accel_g > state[S_PEAK]:
            state[S_PEAK] = accel_g
        if compression > limit:
            over = True
            break
    failed = over or status != 0
    nd = max(done, 1)
    w = config[C_WEIGHTS:C_WEIGHTS + 6]
    change = 0.0
    for j in range(nact):
        d = state[S_ACTION + j] - state[S_PREV + j]
        change += d * d
        state[S_PREV + j] = state[S_ACTION + j]
    change /= nact
    alive = 0.0 if failed else w[0]
    dec = -w[1] * decel_sum / nd
    comp = -w[2] * compression_sum / nd
    rate = -w[3] * change
    settle = -w[4] * settle_sum / nd
    fail = -w[5] if failed else 0.0
    out[O_TERMS] = alive
    out[O_TERMS + 1] = dec
    out[O_TERMS + 2] = comp
    out[O_TERMS + 3] = rate
    out[O_TERMS + 4] = settle
    out[O_TERMS + 5] = fail
    out[O_REWARD] = 0.0 + alive + dec + comp + rate + settle + fail
    out[O_DONE] = done
    out[O_OVER] = 1.0 if over else 0.0
    out[O_STATUS] = status
    out[O_STEP_PEAK] = step_peak
    if status == 0:
        observation_into(obs, q, v, config, state, low, high)


@njit(cache=True)
def _row(i, mf, mi, wsf, wsi, q, v, pn, pt, plim, pn_sum, pt_sum, counts, total_counts, stats, config, state, obs,
         out, low, high):
    drop_period(mf[i], mi[i], wsf[i], wsi[i], q[i], v[i], pn[i], pt[i], plim[i], pn_sum[i], pt_sum[i], counts[i],
                total_counts[i], stats[i], config[i], state[i], obs[i], out[i], low, high)


@njit(cache=True)
def _drop_periods_serial(active, *rest):
    for i in range(active.shape[0]):
        if active[i]:
            _row(i, *rest)


@njit(cache=True, parallel=True)
def _drop_periods_parallel(active, *rest):
    for i in prange(active.shape[0]):  # rows share nothing: numba's threads take them in any order
        if active[i]:
            _row(i, *rest)


def drop_periods(active: np.ndarray, arrays: dict, low: np.ndarray, high: np.ndarray, parallel: bool = False) -> None:
    """:func:`drop_period` for every row ``i`` with ``active[i]`` of the stacked ``arrays`` (the
    names of :data:`PERIOD_ARRAYS`, each (N, ...)), in one compiled call (``parallel``: the rows on
    numba's threads)."""
    kernel = _drop_periods_parallel if parallel else _drop_periods_serial
    kernel(active, *(arrays[name] for name in PERIOD_ARRAYS), low, high)


def physics_error_message(status: int, time_s: float) -> str:
    """``info["physics_error"]`` of a failed period: ``LcpBackend.step``'s PhysicsError message."""
    return step_failure_message(STATUS_NAMES[int(status)], time_s)


def _maybe(values: np.ndarray, has: np.ndarray) -> np.ndarray:
    """An object array: ``np.float64`` where ``has``, None elsewhere."""
    out = np.empty(values.shape[0], dtype=object)  # None-filled
    for j, (x, h) in enumerate(zip(values.tolist(), has.tolist())):
        if h:
            out[j] = np.float64(x)
    return out


def step_info(config: np.ndarray, state: np.ndarray, out: np.ndarray) -> dict[str, np.ndarray]:
    """The step's info (the env docstring's keys) of the envs whose rows ``config``, ``state``,
    ``out`` (each (m, ...)) hold after :func:`drop_period`: one array per key, a row per env; the
    keys that may be None or a string (``physics_error``, ``impact_time_s``, ``stump_decel_g``,
    ``peak_stump_decel_g``) are object arrays holding ``np.float64``, a string or None.  Row ``j``
    of each array is what ``numpy_info`` of the single env's info dict holds."""
    m = state.shape[0]
    info: dict[str, np.ndarray] = {key: out[:, O_TERMS + k].copy() for k, key in enumerate(REWARD_KEYS)}
    errors = np.empty(m, dtype=object)  # None-filled
    for j, code in enumerate(out[:, O_STATUS].tolist()):
        if code != 0.0:
            errors[j] = physics_error_message(int(code), float(state[j, S_TIME]))
    impact = state[:, S_IMPACT]
    impacted = ~np.isnan(impact)
    info.update(
        over_compressed=out[:, O_OVER] != 0.0,
        physics_error=errors,
        time_s=state[:, S_TIME].copy(),
        impact_time_s=_maybe(impact, impacted),
        contact=state[:, S_CONTACT] != 0.0,
        compression_fraction=state[:, S_COMPRESSION].copy(),
        max_compression_fraction=state[:, S_MAX_COMPRESSION].copy(),
        stump_decel_g=_maybe(out[:, O_STEP_PEAK], out[:, O_DONE] > 0),
        peak_stump_decel_g=_maybe(state[:, S_PEAK], impacted),
        beta_n_s_per_m=state[:, S_BETA].copy(),
        k_n_per_m=state[:, S_K].copy(),
        dissipated_energy_j=state[:, S_DISSIPATED].copy(),
        load_mass_kg=config[:, C_LOAD].copy(),
        drop_height_m=config[:, C_HEIGHT].copy(),
    )
    return info

