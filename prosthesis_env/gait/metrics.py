"""Gait events and per-stride metrics, from foot contacts and the recorded signals.

Definitions (per side X ∈ {R, L}; R is the prosthetic side):

* **Heel strike** of X: the foot touches the ground after at least ``min_swing_s`` in the air;
  **toe off**: it leaves after at least ``min_stance_s`` on the ground.  Shorter contacts or
  flights are debounced (a touch during swing is a **scuff** and counted as such).
* **Step length** X: heel-strike x of X minus the previous heel-strike x of the other foot;
  **step time** X: time from the other foot's heel strike to X's.  A stride (HS_X → next HS_X)
  lasts the sum of its two step times.  **Stance time** X: HS_X → TO_X; **swing time**: TO_X → HS_X.
* **Symmetry index** SI = (X_R − X_L) / (0.5 (X_R + X_L)) of each quantity's means (0 = symmetric,
  positive = larger on the prosthetic side); reported as a fraction (×100 for percent).
* **Cadence**: steps per minute = 60 / mean step time.  **Speed**: centre-of-mass displacement over
  the analysed window divided by its duration.
* **Stump acceleration**: what an accelerometer in the socket would read: the socket point's
  acceleration by finite difference at the physics rate, low-pass filtered (2nd-order Butterworth,
  30 Hz), along the pylon and vertical, in g.  (The raw one-step difference of a velocity–impulse
  scheme is an impulse divided by h and grows as h shrinks.)
* **Stump deceleration at the prosthetic heel strike** (``peak_stump_decel_g_mean``, ``_sd``): per
  prosthetic stride, the peak axial deceleration in the loading window [HS, HS + ``STUMP_WINDOW_S``)
  after the prosthetic heel strike (0–200 ms: the loading response, when the prosthesis takes the
  weight; the env's deceleration reward uses the same window).  The whole stride's peak is
  ``peak_stump_decel_stride_g_mean`` / ``_sd``, and ``stump_peak_in_window_fraction`` the share of
  prosthetic strides whose stride peak lies in the window (a peak outside it is the other foot's
  landing passing through the pelvis, or swing).  Strides run from one prosthetic heel strike to
  the next.
* **Peak joint torque** (N·m/kg): the largest |torque| after a centred 20 ms moving average (as
  inverse-dynamics torques from motion capture are smoothed; a 1-ms impulse at an impact is not a
  peak, and the average never exceeds a saturated torque's limit).
* **Socket force**: the prosthesis spring–damper force along the pylon (N, compression +); its
  peak per stride and peak loading rate (N/s, after the same 30 Hz filter).
* **Prosthetic knee** (``peak_knee_flexion_deg_r_mean``, when the signals carry ``knee_r``): the
  mean over prosthetic strides of the knee's peak flexion (degrees; swing: ~60° in people).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..signals import STUMP_ACCEL_FILTER_HZ, zero_phase_lowpass

G = 9.81
#: s: the loading window after a prosthetic heel strike in which the stump deceleration is measured
STUMP_WINDOW_S = 0.2


def _moving_average(x, dt, window_s=0.02):
    k = max(1, int(round(window_s / dt)) | 1)  # odd
    if len(x) < k:
        return x
    pad = np.pad(x, (k // 2, k // 2), mode="edge")
    c = np.cumsum(np.concatenate([[0.0], pad]))
    return (c[k:] - c[:-k]) / k


def symmetry_index(right: float, left: float) -> float:
    """SI = (X_R − X_L) / (0.5 (X_R + X_L)); NaN if the mean is zero or either is NaN."""
    mean = 0.5 * (right + left)
    if not np.isfinite(mean) or mean == 0:
        return float("nan")
    return float((right - left) / mean)


@dataclass
class GaitEvents:
    """Debounced heel strikes and toe offs: arrays of (time s, side 0=R 1=L, x m)."""

    heel_strikes: np.ndarray
    toe_offs: np.ndarray
    scuffs: int


def clean_events(events: np.ndarray, min_swing_s: float = 0.1, min_stance_s: float = 0.1) -> GaitEvents:
    """Debounce raw contact transitions (time, type 0=touch/1=lift, side, x) into gait events.

    Per foot: contact intervals [touch, lift]; intervals closer than ``min_swing_s`` merge (the
    foot never really left); an interval shorter than ``min_stance_s`` is a scuff, not a step.
    """
    hs, to = [], []
    scuffs = 0
    for side in (0, 1):
        ev = events[events[:, 2] == side]
        ev = ev[np.argsort(ev[:, 0], kind="stable")]
        intervals = []  # [t_touch, x_touch, t_lift, x_lift]
        for t, typ, _, x in ev:
            if typ == 0:
                intervals.append([t, x, np.inf, np.nan])
            elif intervals and intervals[-1][2] == np.inf:
                intervals[-1][2], intervals[-1][3] = t, x
        merged = []
        for iv in intervals:
            if merged and iv[0] - merged[-1][2] < min_swing_s:
                merged[-1][2], merged[-1][3] = iv[2], iv[3]
            else:
                merged.append(list(iv))
        for iv in merged:
            if iv[2] - iv[0] < min_stance_s:
                scuffs += 1
                continue
            hs.append((iv[0], side, iv[1]))
            if np.isfinite(iv[2]):
                to.append((iv[2], side, iv[3]))
    hs = np.array(sorted(hs), dtype=float).reshape(-1, 3)
    to = np.array(sorted(to), dtype=float).reshape(-1, 3)
    return GaitEvents(hs, to, scuffs)


def _alternating(hs: np.ndarray) -> np.ndarray:
    keep = []
    for e in hs:
        if keep and keep[-1][1] == e[1]:
            keep[-1] = e  # two strikes of one side in a row: keep the later
            continue
        keep.append(e)
    return np.array(keep, dtype=float).reshape(-1, 3)


def step_table(ev: GaitEvents) -> np.ndarray:
    """Rows (time, side, step_length, step_time) for each heel strike after the first."""
    hs = _alternating(ev.heel_strikes)
    rows = []
    for a, b in zip(hs[:-1], hs[1:]):
        rows.append((b[0], b[1], b[2] - a[2], b[0] - a[0]))
    return np.array(rows, dtype=float).reshape(-1, 4)


def stance_swing(ev: GaitEvents):
    """Per side: stance times (HS → next TO) and swing times (TO → next HS)."""
    out = {}
    for side in (0, 1):
        h = ev.heel_strikes[ev.heel_strikes[:, 1] == side][:, 0]
        t = ev.toe_offs[ev.toe_offs[:, 1] == side][:, 0]
        stance = [t[t > x][0] - x for x in h if np.any(t > x)]
        swing = [h[h > x][0] - x for x in t if np.any(h > x)]
        out[side] = (np.array(stance), np.array(swing))
    return out


#: the signals :func:`gait_metrics` reads (a walker can hand over just these)
METRIC_SIGNALS = ("time", "com_x", "acc_axial", "acc_vertical", "socket_force", "tau_hip_r", "tau_knee_r",
                  "tau_ankle_r", "tau_hip_l", "tau_knee_l", "tau_ankle_l", "knee_r")


def _strides(t: np.ndarray, hs: np.ndarray):
    """(heel-strike time, sample slice) of each stride [hs_i, hs_i+1) with at least 3 samples."""
    for a, b in zip(hs[:-1], hs[1:]):
        i0, i1 = np.searchsorted(t, (a, b))  # t ascending
        if i1 - i0 >= 3:
            yield float(a), slice(i0, i1)


def _stump_peaks(t: np.ndarray, acc_axial: np.ndarray, hs: np.ndarray) -> np.ndarray:
    rows = []
    for a, k in _strides(t, hs):
        acc = acc_axial[k]
        i = int(np.argmax(acc))
        w = t[k] < a + STUMP_WINDOW_S
        rows.append((a, acc[w].max() / G, acc[i] / G, t[k][i] - a))
    return np.array(rows, dtype=float).reshape(-1, 4)


def stump_peaks(signals: dict, events: np.ndarray, t_start: float = 0.0, t_end: float | None = None) -> np.ndarray:
    """One row per prosthetic stride of [t_start, t_end] (the strides of :func:`gait_metrics`):
    heel-strike time (s), the peak axial stump deceleration in the loading window (g), the
    stride's peak (g), and when the stride's peak comes after the heel strike (s)."""
    t = signals["time"]
    if t_end is None:
        t_end = float(t[-1]) if len(t) else 0.0
    hs = clean_events(events).heel_strikes
    hr = hs[(hs[:, 1] == 0) & (hs[:, 0] >= t_start) & (hs[:, 0] <= t_end)][:, 0]
    return _stump_peaks(t, signals["acc_axial"], hr)


def gait_metrics(signals: dict, events: np.ndarray, mass_kg: float, t_start: float = 0.0,
                 t_end: float | None = None) -> dict:
    """Per-stride gait metrics over [t_start, t_end] (see the module docstring for definitions)."""
    t = signals["time"]
    if t_end is None:
        t_end = float(t[-1]) if len(t) else 0.0
    ev = clean_events(events)
    win = lambda a: a[(a[:, 0] >= t_start) & (a[:, 0] <= t_end)]  # noqa: E731
    ev_w = GaitEvents(win(ev.heel_strikes), win(ev.toe_offs), ev.scuffs)
    steps = step_table(ev_w)
    out: dict = {"strides": 0}
    m = (t >= t_start) & (t <= t_end)
    if m.sum() > 1:
        out["speed_m_s"] = float((signals["com_x"][m][-1] - signals["com_x"][m][0]) / (t[m][-1] - t[m][0]))
        out["distance_m"] = float(signals["com_x"][m][-1] - signals["com_x"][m][0])
    per = {}
    for side, name in ((0, "r"), (1, "l")):
        s = steps[steps[:, 1] == side]
        per[f"step_length_{name}_m"] = float(s[:, 2].mean()) if len(s) else float("nan")
        per[f"step_time_{name}_s"] = float(s[:, 3].mean()) if len(s) else float("nan")
    ss = stance_swing(ev_w)
    for side, name in ((0, "r"), (1, "l")):
        st, sw = ss[side]
        per[f"stance_time_{name}_s"] = float(st.mean()) if len(st) else float("nan")
        per[f"swing_time_{name}_s"] = float(sw.mean()) if len(sw) else float("nan")
    out.update(per)
    out["step_length_m"] = float(steps[:, 2].mean()) if len(steps) else float("nan")
    out["cadence_steps_min"] = float(60.0 / steps[:, 3].mean()) if len(steps) else float("nan")
    for q in ("step_length", "step_time"):
        out[f"{q}_si"] = symmetry_index(per[f"{q}_r_{'m' if q == 'step_length' else 's'}"],
                                        per[f"{q}_l_{'m' if q == 'step_length' else 's'}"])
    out["stance_time_si"] = symmetry_index(per["stance_time_r_s"], per["stance_time_l_s"])
    out["swing_time_si"] = symmetry_index(per["swing_time_r_s"], per["swing_time_l_s"])
    out["scuffs"] = int(ev.scuffs)
    # per-stride peaks, strides delimited by prosthetic heel strikes
    hr = ev_w.heel_strikes[ev_w.heel_strikes[:, 1] == 0][:, 0]
    stump = _stump_peaks(t, signals["acc_axial"], hr)
    peaks_ax, peaks_win = stump[:, 2].tolist(), stump[:, 1].tolist()
    in_win = (stump[:, 3] < STUMP_WINDOW_S).tolist()
    peaks_vy, peaks_f, rates, knee = [], [], [], []
    dt = float(t[1] - t[0]) if len(t) > 1 else 1e-3
    for _, k in _strides(t, hr):
        peaks_vy.append(signals["acc_vertical"][k].max() / G)
        f = signals["socket_force"][k]
        peaks_f.append(f.max())
        rates.append(np.max(np.diff(zero_phase_lowpass(f, dt, STUMP_ACCEL_FILTER_HZ))) / dt)
        if "knee_r" in signals:  # the prosthetic knee's peak (swing) flexion of the stride
            knee.append(np.degrees(-signals["knee_r"][k].min()))
    out["strides"] = len(peaks_ax)
    if knee:
        out["peak_knee_flexion_deg_r_mean"] = float(np.mean(knee))
    if peaks_ax:
        out["peak_stump_decel_g_mean"] = float(np.mean(peaks_win))
        out["peak_stump_decel_g_sd"] = float(np.std(peaks_win))
        out["peak_stump_decel_stride_g_mean"] = float(np.mean(peaks_ax))
        out["peak_stump_decel_stride_g_sd"] = float(np.std(peaks_ax))
        out["stump_peak_in_window_fraction"] = float(np.mean(in_win))
        out["peak_stump_vertical_accel_g_mean"] = float(np.mean(peaks_vy))
        out["peak_socket_force_n_mean"] = float(np.mean(peaks_f))
        out["peak_socket_loading_rate_n_s_mean"] = float(np.mean(rates))
    # joint torques smoothed like inverse-dynamics torques from motion capture (a centred 20 ms
    # moving average: a low-pass that never overshoots a saturated torque), so a 1-ms impulsive
    # spike at an impact is not a "peak"
    out["peak_torque_n_m_kg"] = {
        j: float(np.abs(_moving_average(signals[f"tau_{j}"], dt)[m]).max() / mass_kg) if m.any() else float("nan")
        for j in ("hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")
    }
    return out
