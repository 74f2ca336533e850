"""The walking env's per-step arithmetic, for one env and for a batch: observation, the control
period's stump / speed terms and the reward terms.

:func:`period_rows_into` runs them over the rows of a walk period
(:func:`~prosthesis_env.envs.walk_step.walk_period`: one env, or the batched env's N), so the
vector env's observations and rewards are the single env's by construction (docs/vector.md).  The
definitions (units, bounds, the loading window) are the ones in the env's docstring.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from prosthesis_env.devices.device_state import DEV_BETA, DEV_K
from prosthesis_env.devices.mr_damper import value_to_action_compiled as _norm
from prosthesis_env.gait.controller import (
    S_CONTACT_L,
    S_CONTACT_R,
    S_FELL,
    S_NEVENTS,
    S_STANCE,
    S_T,
    S_TOUCH_R,
    S_VCOM,
)
from prosthesis_env.gait.walk_kernel import SIG
from prosthesis_env.model.biped import ACTUATED, IDX

__all__ = ["JOINTS", "REWARD_KEYS", "observation_into", "period_terms", "reward_terms", "reward_weights",
           "period_rows_into", "NPAR"]

#: The seven joints in the observation, in order: the model's actuated coordinates (docs/model.md
#: §2: q1 … q7)
JOINTS = ACTUATED

_G = 9.81
_T, _ACC, _VX = SIG.index("time"), SIG.index("acc_axial"), SIG.index("com_vx")
_NQ = len(IDX)
_PYL = IDX["pylon"]
_JOINT_IDX = np.array([IDX[j] for j in JOINTS])
# entries 0-17 of the observation as indices into concatenate((q, v))
_QV_IDX = np.concatenate((
    [IDX["pelvis"], _NQ + IDX["pelvis"], _NQ + IDX["base_y"], _NQ + IDX["base_x"]],
    _JOINT_IDX, _NQ + _JOINT_IDX,
)).astype(np.int64)
_NOBS = 29


@njit(cache=True)
def observation_into(out, q, v, cs, rest, acc_g, step_time, ranges, device, low, high):
    """The observation (float32 ``out``, 29) of the env's docstring.  ``ranges``: β_min, β_max,
    k_min, k_max; ``device``: β now, β commanded, k now, k commanded; ``acc_g``: the last
    sub-step's filtered axial stump acceleration (g)."""
    obs = np.empty(_NOBS)
    nq = q.shape[0]
    for j in range(18):
        k = _QV_IDX[j]
        obs[j] = q[k] if k < nq else v[k - nq]
    obs[18] = (rest - q[_PYL]) / rest
    obs[19] = -v[_PYL] / rest
    obs[20] = acc_g
    obs[21] = cs[S_CONTACT_R]
    obs[22] = cs[S_CONTACT_L]
    obs[23] = 1.0 if cs[S_STANCE] == 0 else 0.0
    obs[24] = cs[S_T] / step_time
    obs[25] = _norm(device[0], ranges[0], ranges[1])
    obs[26] = _norm(device[1], ranges[0], ranges[1])
    obs[27] = _norm(device[2], ranges[2], ranges[3])
    obs[28] = _norm(device[3], ranges[2], ranges[3])
    for j in range(_NOBS):
        x = obs[j]
        if not np.isfinite(x):
            x = 0.0  # never NaN: a physics blow-up reads as zeros, then clipped
        lo, hi = np.float64(low[j]), np.float64(high[j])
        if x < lo:
            x = lo
        if x > hi:
            x = hi
        out[j] = np.float32(x)




@njit(cache=True)
def period_terms(sig, n, events, cs, comfort_g, window_s):
    """(mean squared stump excess in the loading window, mean CoM speed, peak stump acceleration
    (g)) of a control period's ``n`` sub-steps ``sig[:n]``; ``events``/``cs``: the walker's;
    ``window_s``: the loading window after a prosthetic heel strike (``inf``: every sub-step)."""
    if n == 0:
        vcom = cs[S_VCOM]
        return 0.0, vcom if np.isfinite(vcom) else 0.0, 0.0
    inv_g = 1.0 / _G
    peak = -np.inf
    speed = 0.0
    for s in range(n):
        a = sig[s, _ACC] * inv_g
        if a > peak:
            peak = a
        speed += sig[s, _VX]
    decel = 0.0
    whole = window_s == np.inf  # the whole stride: every sub-step counts
    # most periods lie wholly after the loading window of the latest prosthetic touchdown
    if whole or cs[S_TOUCH_R] >= sig[0, _T] - window_s:
        nev = int(cs[S_NEVENTS])
        for s in range(n):
            if not whole:
                t = sig[s, _T]
                touch = -np.inf  # the latest prosthetic heel strike at or before t
                for e in range(nev):
                    if events[e, 1] == 0 and events[e, 2] == 0 and events[e, 0] <= t:
                        touch = events[e, 0]
                if t - touch >= window_s:
                    continue
            x = sig[s, _ACC] * inv_g - comfort_g
            if x > 0.0:
                decel += x * x
        decel /= n
    return decel, speed / n, peak






#: The reward terms in the order they are summed (env docstring, Rewards)
REWARD_KEYS = ("reward_alive", "reward_speed", "reward_deceleration", "reward_asymmetry", "reward_impedance_rate",
               "reward_failure")


def reward_weights(env) -> np.ndarray:
    """``env``'s weights in the order of :func:`reward_terms`' ``weights`` (the asymmetry slot 1: its
    ``asym`` comes weighted, length and time each by its own weight: ``ProsthesisWalkEnv._asymmetry``)."""
    return np.array([env.alive_weight, env.speed_weight, env.deceleration_weight, 1.0,
                     env.impedance_rate_weight, env.failure_penalty], dtype=np.float64)


@njit(cache=True)
def reward_terms(failed, speed, decel, asym, change, target_speed, weights):
    """The six ``reward_*`` terms (``REWARD_KEYS``) and their sum, summed in that order;
    ``weights`` from :func:`reward_weights`."""
    alive = 0.0 if failed else weights[0]
    d = speed - target_speed
    sp = -weights[1] * (d * d) if np.isfinite(speed) else 0.0
    dec = -weights[2] * decel
    asy = -weights[3] * asym
    imp = -weights[4] * change
    fail = -weights[5] if failed else 0.0
    return alive, sp, dec, asy, imp, fail, 0.0 + alive + sp + dec + asy + imp + fail




#: the per-row scalars :func:`period_rows_into` reads, columns of its ``par`` (N, NPAR)
(PAR_BETA_CMD, PAR_K_CMD, PAR_COMFORT, PAR_WINDOW, PAR_V_TARGET, PAR_REST, PAR_STEP_TIME, PAR_RANGES,
 PAR_WEIGHTS, PAR_ERROR) = (0, 1, 2, 3, 4, 5, 6, 7, 11, 17)  # RANGES: 4 columns; WEIGHTS: 6
NPAR = 18


@njit(cache=True)
def period_rows_into(rows, par, a, prev, asym, sig, nsig, events, q, v, cs, dev, low, high, obs, parts, terms):
    """A walk period's arithmetic for each env ``i`` in ``rows``, in one compiled call: the stump /
    speed terms (:func:`period_terms`), the reward terms and their sum (:func:`reward_terms`, into
    ``parts[i]``) and, where the physics did not fail, the observation (:func:`observation_into`,
    into ``obs[i]``).  ``par[i]``: the row's scalars (``PAR_*``); ``a``, ``prev``: its action and the
    previous one; ``asym``: its asymmetry penalty; the state stacks as the batch holds them."""
    nact = a.shape[1]
    device = np.empty(4)
    for i in rows:
        p = par[i]
        d, s, pk = period_terms(sig[i], nsig[i], events[i], cs[i], p[PAR_COMFORT], p[PAR_WINDOW])
        terms[i, 0] = d
        terms[i, 1] = s
        terms[i, 2] = pk
        change = 0.0
        for j in range(nact):
            x = a[i, j] - prev[i, j]
            change += x * x
        change /= nact
        failed = cs[i, S_FELL] != 0.0 or p[PAR_ERROR] != 0.0
        r = reward_terms(failed, s, d, asym[i], change, p[PAR_V_TARGET], p[PAR_WEIGHTS:PAR_WEIGHTS + 6])
        for k in range(7):
            parts[i, k] = r[k]
        if p[PAR_ERROR] == 0.0:  # after a physics failure the env returns its last observation
            acc = sig[i, nsig[i] - 1, _ACC] / _G if nsig[i] > 0 else 0.0
            device[0] = dev[i, DEV_BETA]
            device[1] = p[PAR_BETA_CMD]
            device[2] = dev[i, DEV_K]
            device[3] = p[PAR_K_CMD]
            observation_into(obs[i], q[i], v[i], cs[i], p[PAR_REST], acc, p[PAR_STEP_TIME],
                             p[PAR_RANGES:PAR_RANGES + 4], device, low, high)
