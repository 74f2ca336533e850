"""The gait cycle as a gait lab measures it: force-plate contacts, vGRF figures, joint curves.

Functions on plain arrays (the walker's :meth:`~prosthesis_env.gait.walker.Walker.signals`, or the
columns of a ``prosthesis walk --series`` CSV read back with :func:`read_series_csv`), so the same
figures come from the simulation and from its export.

Definitions (per side X ∈ {r, l}; r is the prosthetic side):

* **Contact** of a foot: its vertical GRF above ``CONTACT_THRESHOLD_N`` (20 N, a usual force-plate
  threshold), debounced: a loaded or unloaded run shorter than ``DEBOUNCE_S`` (20 ms) takes the
  state around it (a bounce is not a lift-off, a touch of a few ms not a stance).  **Heel strike**:
  the start of a debounced contact; **toe off**: its end.  A **stride** of X runs from a heel
  strike of X to the next; only complete strides inside the analysed window count, and every
  figure is the mean over them (None where none is complete or the quantity is undefined).
* ``stance_pct_X`` / ``swing_pct_X``: stance (HS → TO) and swing as % of the stride;
  ``double_support_pct`` (both feet in contact) and ``flight_pct`` (neither) as % of the
  prosthetic (r) stride, else of the sound one.
* vGRF figures over each stance, from the vGRF low-passed at ``GRF_FILTER_HZ`` (zero-phase
  2nd-order Butterworth, as force-plate data are), in body weights: ``grf_first_peak_bw_X`` =
  the maximum over the first half of stance, ``grf_second_peak_bw_X`` = over the second half,
  ``grf_valley_bw_X`` = the minimum between the two peaks; ``grf_time_to_first_peak_ms_X`` from
  heel strike; ``loading_rate_bw_s_X`` = the slope of the rising vGRF between 20 % and 80 % of the
  first peak (crossing times interpolated), the average loading rate of Milner et al. (2006, Med
  Sci Sports Exerc 38:323) taken to the first (weight-acceptance) peak as in walking studies;
  ``raw_grf_peak_bw_X`` = the maximum of the *unfiltered* vGRF at the physics rate (a rigid
  collision shows here).  ``touchdowns_per_stride_X``: rising edges of the raw thresholded contact
  (no debounce) per stride: 1 for a clean landing.
* Joint angles in degrees in the clinical convention (hip flexion +, **knee flexion +** — the
  model's knee coordinate is flexion −, so it is negated —, ankle dorsiflexion +).
  ``rom_J_deg_X``: max − min over the stride; curves: each stride resampled to 101 points of its
  normalised cycle (0–100 %, from that side's heel strike), mean and SD over strides;
  ``corr_J_X``: Pearson r of the mean curve with the normative mean (:mod:`.normative`);
  ``knee_stance_flexion_deg_X``: the peak knee flexion in the first 40 % of stance (loading
  response); ``ankle_toe_off_deg_X``: the ankle angle at toe off.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..signals import zero_phase_lowpass
from . import normative

CONTACT_THRESHOLD_N = 20.0
DEBOUNCE_S = 0.02
GRF_FILTER_HZ = 50.0
LOADING_RESPONSE_FRACTION = 0.4
SIDES = ("r", "l")
JOINTS = ("hip", "knee", "ankle")
#: clinical sign of each model coordinate (the model's knee is flexion −)
_SIGN = {"hip": 1.0, "knee": -1.0, "ankle": 1.0}
_PCT = np.linspace(0.0, 100.0, 101)


@dataclass
class CycleAnalysis:
    """``figures``: flat scalars (None where undefined); ``curves``: {"hip_r": (mean, sd), …} over
    ``percent`` (101 points, degrees); ``grf``: {"r": (mean, sd)} vGRF over stance (BW)."""

    figures: dict
    curves: dict = field(default_factory=dict)
    grf: dict = field(default_factory=dict)
    percent: np.ndarray = field(default_factory=lambda: _PCT.copy())


def contact(vgrf: np.ndarray, h: float, threshold: float = CONTACT_THRESHOLD_N,
            debounce_s: float = DEBOUNCE_S) -> np.ndarray:
    """Debounced contact (bool per sample) from a vertical GRF series."""
    c = np.asarray(vgrf) > threshold
    n = max(1, int(round(debounce_s / h)))
    if n <= 1 or len(c) == 0:
        return c
    # short runs take their surroundings' state: unloaded gaps first (bounces), then loaded blips
    for state in (False, True):
        for a, b in _intervals(c == state):
            if b - a < n and a > 0 and b < len(c):
                c[a:b] = not state
    return c


def _intervals(c: np.ndarray):
    """(start, end) sample indices of the True runs, end exclusive."""
    e = np.flatnonzero(np.diff(np.concatenate(([0], c.astype(np.int8), [0]))))
    return list(zip(e[0::2], e[1::2]))


def _crossing(t, f, level):
    """Time the rising series f first reaches ``level`` (linear interpolation), or NaN."""
    k = np.flatnonzero(f >= level)
    if not len(k):
        return np.nan
    i = k[0]
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - f[i - 1]) * (t[i] - t[i - 1]) / (f[i] - f[i - 1]))


def _stance_grf(t, f, raw, bw):
    """vGRF figures of one stance: t, filtered f (N), raw (N) over HS … TO."""
    n = len(f)
    half = max(1, n // 2)
    i1 = int(np.argmax(f[:half]))
    i2 = half + int(np.argmax(f[half:])) if n > half else i1
    p1 = f[i1]
    valley = f[i1:i2 + 1].min() if i2 > i1 else p1
    t20 = _crossing(t[:i1 + 1], f[:i1 + 1], 0.2 * p1)
    t80 = _crossing(t[:i1 + 1], f[:i1 + 1], 0.8 * p1)
    rate = 0.6 * p1 / (t80 - t20) / bw if t80 > t20 else np.nan
    return {"grf_first_peak_bw": p1 / bw, "grf_valley_bw": valley / bw, "grf_second_peak_bw": f[i2] / bw,
            "grf_time_to_first_peak_ms": 1e3 * (t[i1] - t[0]), "loading_rate_bw_s": rate,
            "raw_grf_peak_bw": raw.max() / bw}


def _resample(t, y, a, b):
    return np.interp(a + (b - a) * _PCT / 100.0, t, y)


def _mean(xs):
    xs = [x for x in xs if np.isfinite(x)]
    return float(np.mean(xs)) if xs else float("nan")


def _pearson(a, b):
    if np.std(a) == 0 or np.std(b) == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def gait_cycle(signals: dict, body_weight_n: float, h: float | None = None, t_start: float = 0.0,
               t_end: float | None = None) -> CycleAnalysis:
    """The gait-cycle figures (module docstring) of ``signals`` over [t_start, t_end].

    ``signals``: arrays ``time``, ``grf_y_r``, ``grf_y_l`` (N) and the coordinates ``hip_r``,
    ``knee_r``, ``ankle_r``, ``hip_l``, ``knee_l``, ``ankle_l`` (rad, the model's signs); ``h``: the
    sample period (default: from ``time``)."""
    t = np.asarray(signals["time"], float)
    if h is None:
        h = float(np.median(np.diff(t))) if len(t) > 1 else 1e-3
    if t_end is None:
        t_end = float(t[-1]) if len(t) else 0.0
    bw = float(body_weight_n)
    raw = {s: np.asarray(signals[f"grf_y_{s}"], float) for s in SIDES}
    filt = {s: zero_phase_lowpass(raw[s], h, GRF_FILTER_HZ) for s in SIDES}
    con = {s: contact(raw[s], h) for s in SIDES}
    rawc = {s: raw[s] > CONTACT_THRESHOLD_N for s in SIDES}
    both = con["r"] & con["l"]
    neither = ~con["r"] & ~con["l"]
    ang = {f"{j}_{s}": np.degrees(_SIGN[j] * np.asarray(signals[f"{j}_{s}"], float)) for j in JOINTS for s in SIDES}

    fig: dict = {}
    curves, grf = {}, {}
    strides_of = {}
    for s in SIDES:
        iv = _intervals(con[s])
        strides = []  # (hs index, to index, next hs index)
        for (a, e), (b, _) in zip(iv[:-1], iv[1:]):
            if a > 0 and t[a] >= t_start and t[b] <= t_end:  # a contact at sample 0 is no heel strike
                strides.append((a, e, b))
        strides_of[s] = strides
        fig[f"cycle_strides_{s}"] = len(strides)
        rows = {k: [] for k in ("stance_pct", "swing_pct", "touchdowns_per_stride", "grf_first_peak_bw",
                                "grf_valley_bw", "grf_second_peak_bw", "grf_time_to_first_peak_ms",
                                "loading_rate_bw_s", "raw_grf_peak_bw", "knee_stance_flexion_deg",
                                "ankle_toe_off_deg")}
        for j in JOINTS:
            rows[f"rom_{j}_deg"] = []
        per_curve = {j: [] for j in JOINTS}
        per_grf = []
        for a, e, b in strides:
            stance = 100.0 * (t[e] - t[a]) / (t[b] - t[a])
            rows["stance_pct"].append(stance)
            rows["swing_pct"].append(100.0 - stance)
            rc = rawc[s][a - 1:b].astype(np.int8)
            rows["touchdowns_per_stride"].append(int(np.sum(np.diff(rc) == 1)))
            for k, v in _stance_grf(t[a:e], filt[s][a:e], raw[s][a:e], bw).items():
                rows[k].append(v)
            per_grf.append(_resample(t[a:e], filt[s][a:e] / bw, t[a], t[e - 1]))
            for j in JOINTS:
                y = ang[f"{j}_{s}"]
                rows[f"rom_{j}_deg"].append(y[a:b + 1].max() - y[a:b + 1].min())
                per_curve[j].append(_resample(t[a:b + 1], y[a:b + 1], t[a], t[b]))
            lr = a + max(1, int(LOADING_RESPONSE_FRACTION * (e - a)))
            rows["knee_stance_flexion_deg"].append(ang[f"knee_{s}"][a:lr].max())
            rows["ankle_toe_off_deg"].append(ang[f"ankle_{s}"][e - 1])
        for k, v in rows.items():
            fig[f"{k}_{s}"] = _mean(v)
        for j in JOINTS:
            if per_curve[j]:
                c = np.array(per_curve[j])
                curves[f"{j}_{s}"] = (c.mean(0), c.std(0))
                fig[f"corr_{j}_{s}"] = _pearson(curves[f"{j}_{s}"][0], normative.curve(j, _PCT))
            else:
                fig[f"corr_{j}_{s}"] = float("nan")
        if per_grf:
            g = np.array(per_grf)
            grf[s] = (g.mean(0), g.std(0))
    ref = strides_of["r"] or strides_of["l"]
    fig["double_support_pct"] = _mean([100.0 * both[a:b].mean() for a, _, b in ref])
    fig["flight_pct"] = _mean([100.0 * neither[a:b].mean() for a, _, b in ref])
    return CycleAnalysis(fig, curves, grf)
