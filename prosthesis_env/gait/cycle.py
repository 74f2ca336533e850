"""The gait cycle as a gait lab measures it: force-plate contacts, vGRF figures, joint curves, effort.

Functions on plain arrays (the walker's :meth:`~prosthesis_env.gait.walker.Walker.signals`, or the
columns of a ``prosthesis walk --series`` CSV read back with :func:`read_series_csv`), so the same
figures come from the simulation and from its export.  docs/walking.md, "The gait cycle", lists
every figure with its unit.

Definitions (per side X ∈ {r, l}; r is the prosthetic side):

* **Contact** of a foot: its vertical GRF above ``CONTACT_THRESHOLD_N`` (20 N, a usual force-plate
  threshold).  **Stance**: one contact of the foot, from its heel strike to the toe off that begins
  its swing.  Contact gaps shorter than ``RELANDING_GAP_S`` (50 ms) are merged into the contact
  around them — a foot that lands, unloads and lands again within one contact is one stance, and
  each such gap is a **relanding** (``relandings_per_stance_X``); then a contact shorter than
  ``MIN_STANCE_S`` (100 ms, as :func:`~prosthesis_env.gait.metrics.clean_events`) is a touch in
  swing (a scuff), not a stance.  A swing shorter than 50 ms is no swing: no person's is under
  300 ms, and the relandings seen in the walks leave the ground for 34–41 ms.  A **stride** of X
  runs from a heel strike of X to the next; only complete strides inside the analysed window count,
  and every figure is the mean over them (None where none is complete or the quantity is
  undefined).  The **span** of the figures over the whole walk (``min_total_vgrf_bw``, torques,
  work) is that of the prosthetic strides (else the sound ones): from the first analysed heel strike
  to the end of the last complete stride.
* ``stance_pct_X`` / ``swing_pct_X``: stance (HS → TO) and swing as % of the stride;
  ``double_support_pct`` (both feet in stance) and ``flight_pct`` (neither) as % of the
  prosthetic (r) stride, else of the sound one.  ``stride_time_s_X``, ``stride_time_cv_pct_X``: the
  mean stride duration and its coefficient of variation (sample SD / mean × 100; people: 1.5–3 %).
* vGRF figures over each stance, from the vGRF low-passed at ``GRF_FILTER_HZ`` (zero-phase
  2nd-order Butterworth, as force-plate data are), in body weights (BW: the model's total weight):
  ``grf_first_peak_bw_X`` = the maximum over the first half of stance, ``grf_second_peak_bw_X`` =
  over the second half, ``grf_valley_bw_X`` = the minimum between the two peaks;
  ``grf_time_to_first_peak_ms_X`` from heel strike; ``loading_rate_bw_s_X`` = the slope of the
  rising vGRF between 20 % and 80 % of the first peak (crossing times interpolated), the average
  loading rate of Milner et al. (2006, Med Sci Sports Exerc 38:323) taken to the first
  (weight-acceptance) peak as in walking studies; ``raw_grf_peak_bw_X`` = the maximum of the
  *unfiltered* vGRF at the physics rate (a rigid collision shows here).
  ``touchdowns_per_stride_X``: rising edges of the raw thresholded contact per stride (relandings
  and touches in swing included): 1 for a clean landing.
* **No hop.**  ``min_total_vgrf_bw``: the minimum of the summed (filtered) vGRF of both feet over
  the span (people's single-support valley: 0.6–0.85 BW).  ``early_unloading_pct_X``: the share of
  stances in which the foot, once its (filtered) vGRF has reached ``LOADED_BW`` (0.5 BW), falls
  below it again before ``LOADED_UNTIL_FRACTION`` (60 %) of its stance, or never reaches it before
  then (one loading per stance: 0 %); ``min_loaded_vgrf_bw_X``: the mean over stances of the
  vGRF's minimum between its first loading peak above 0.5 BW (where it first falls after the
  crossing) and 60 % of stance: the depth of a hop or a relanding, else the mid-stance valley.
* **Swing.**  ``min_toe_clearance_m_X``: per swing, the lowest point of the foot (the lower of its
  heel and toe vertices: the foot's sole is the segment between them) above the ground in
  mid-swing (the middle third of the swing's duration, Perry & Burnfield's mid-swing), the mean
  over strides (m; the compliant sole sits a few mm below 0 when loaded, so a touch reads ≤ 0);
  ``swing_ground_contact_pct_X``: the share of swings in which the raw vGRF exceeds the contact
  threshold at all (a toe or heel touch).
* Joint angles in degrees in the clinical convention (hip flexion +, **knee flexion +** — the
  model's knee coordinate is flexion −, so it is negated —, ankle dorsiflexion +).
  ``rom_J_deg_X``: max − min over the stride; curves: each stride resampled to 101 points of its
  normalised cycle (0–100 %, from that side's heel strike), mean and SD over strides;
  ``corr_J_X``: Pearson r of the mean curve with the adult normative mean (:mod:`.normative`).
  Knee: ``knee_at_contact_deg_X`` = the angle at initial contact; ``knee_loading_flexion_deg_X`` =
  the loading-response flexion *after* contact: the peak knee flexion in the first
  ``LOADING_RESPONSE_FRACTION`` (40 %) of stance minus the angle at contact (a knee that lands
  flexed and only extends scores 0; the normative curve +14.5°, its peak at 14 % of the cycle =
  23 % of stance, which a 20 % window would cut); ``knee_stance_peak_deg_X`` = that peak's angle;
  ``knee_peak_flexion_deg_X`` = the stride's largest flexion (swing).  ``ankle_toe_off_deg_X``:
  the ankle angle at toe off.  ``knee_stance_flexion_deg_X`` is the old name of
  ``knee_stance_peak_deg_X`` (an angle, not a flexion after contact), kept while scripts and tests
  read it.
* **Effort** (the span; torques as recorded, the actuator / device torque at each joint, N·m;
  joint rates from the recorded coordinates, q̇_k = (q_k − q_{k−1}) / h, the stepper's own
  semi-implicit update; per kg of the patient's mass ``mass_kg``):
  ``peak_torque_J_nm_per_kg_X``: max |τ| at the physics rate (unsmoothed; ``peak_torque_n_m_kg``
  of :func:`~prosthesis_env.gait.metrics.gait_metrics` is the 20-ms-averaged one);
  ``max_torque_change_5ms_J_nm_per_kg_X``: the largest change of τ within any 5 ms;
  ``at_torque_limit_J_pct_X``: the share of the span with |τ| ≥ 99.9 % of the joint's limit
  (``torque_limits``, N·m/kg: the gait controller's ``hip/knee/ankle_torque_limit``, which bound
  every actuated joint, the semi-active knee's damper included);
  ``positive_work_J_j_per_stride_X``: ∫ max(τ θ̇, 0) dt per stride (J).
  ``mech_cot_patient``: the mechanical cost of transport, the positive work of the patient's own
  joints — the sound hip, knee and ankle and the residual-limb hip (``hip_r``) — over the span
  divided by body weight × the centre of mass's forward travel (dimensionless; people ≈ 0.05);
  ``mech_cot_prosthesis``: the same of the prosthetic knee and ankle (the device's, or the gait
  controller's on the ideal kind); the pylon's passive spring–damper is in neither.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..signals import zero_phase_lowpass
from . import normative

CONTACT_THRESHOLD_N = 20.0
#: s: contact gaps shorter than this are one contact (a relanding), not a swing
RELANDING_GAP_S = 0.05
#: s: contacts shorter than this (after merging) are touches in swing, not stances
MIN_STANCE_S = 0.1
#: the old debounce (both gaps and blips), kept for callers of :func:`contact` that pass it
DEBOUNCE_S = 0.02
GRF_FILTER_HZ = 50.0
LOADING_RESPONSE_FRACTION = 0.4
#: BW: a foot is loaded above this; it should stay loaded until LOADED_UNTIL_FRACTION of stance
LOADED_BW = 0.5
LOADED_UNTIL_FRACTION = 0.6
#: the middle third of swing: Perry & Burnfield's mid-swing
MID_SWING = (1.0 / 3.0, 2.0 / 3.0)
TORQUE_CHANGE_WINDOW_S = 0.005
AT_LIMIT_FRACTION = 0.999
SIDES = ("r", "l")
JOINTS = ("hip", "knee", "ankle")
#: the patient's own joints (the cost of transport's) and the prosthesis' actuated ones
PATIENT_JOINTS = ("hip_l", "knee_l", "ankle_l", "hip_r")
PROSTHETIC_JOINTS = ("knee_r", "ankle_r")
#: clinical sign of each model coordinate (the model's knee is flexion −)
_SIGN = {"hip": 1.0, "knee": -1.0, "ankle": 1.0}
_PCT = np.linspace(0.0, 100.0, 101)
G = 9.81


@dataclass
class CycleAnalysis:
    """``figures``: flat scalars (None where undefined); ``curves``: {"hip_r": (mean, sd), …} over
    ``percent`` (101 points, degrees); ``grf``: {"r": (mean, sd)} vGRF over stance (BW);
    ``clearance``: {"r": (mean, sd)} the foot's lowest point over swing (m, 101 points of the
    swing); ``total_vgrf``: (time s, summed filtered vGRF in BW) over the span."""

    figures: dict
    curves: dict = field(default_factory=dict)
    grf: dict = field(default_factory=dict)
    percent: np.ndarray = field(default_factory=lambda: _PCT.copy())
    clearance: dict = field(default_factory=dict)
    total_vgrf: tuple = field(default_factory=lambda: (np.zeros(0), np.zeros(0)))


def _intervals(c: np.ndarray):
    """(start, end) sample indices of the True runs, end exclusive."""
    e = np.flatnonzero(np.diff(np.concatenate(([0], np.asarray(c).astype(np.int8), [0]))))
    return list(zip(e[0::2], e[1::2]))


def stances(vgrf: np.ndarray, h: float, threshold: float = CONTACT_THRESHOLD_N, gap_s: float = RELANDING_GAP_S,
            min_stance_s: float = MIN_STANCE_S):
    """The stances of one foot: a list of (start, end, relandings), sample indices (end exclusive).

    Raw contacts (vGRF > ``threshold``) closer than ``gap_s`` are merged (each merged gap is a
    relanding); a merged contact shorter than ``min_stance_s`` is a touch in swing and dropped."""
    c = np.asarray(vgrf) > threshold
    iv = _intervals(c)
    gap_n = gap_s / h
    merged = []  # [start, end, relandings]
    for a, b in iv:
        if merged and a - merged[-1][1] < gap_n:
            merged[-1][1] = b
            merged[-1][2] += 1
        else:
            merged.append([a, b, 0])
    min_n = min_stance_s / h
    # a contact cut by the record's start or end is kept: its length is not known
    return [(a, b, r) for a, b, r in merged if b - a >= min_n or a == 0 or b == len(c)]


def contact(vgrf: np.ndarray, h: float, threshold: float = CONTACT_THRESHOLD_N, debounce_s: float | None = None,
            gap_s: float = RELANDING_GAP_S, min_stance_s: float = MIN_STANCE_S) -> np.ndarray:
    """Stance (bool per sample) from a vertical GRF series: the samples of :func:`stances`.
    ``debounce_s`` (the former single debounce) sets both thresholds when given."""
    if debounce_s is not None:
        gap_s = min_stance_s = debounce_s
    c = np.zeros(len(vgrf), bool)
    for a, b, _ in stances(vgrf, h, threshold, gap_s, min_stance_s):
        c[a:b] = True
    return c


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
    # one loading per stance: once above LOADED_BW, above it until LOADED_UNTIL_FRACTION of stance
    until = max(1, int(round(LOADED_UNTIL_FRACTION * n)))
    loaded = np.flatnonzero(f[:until] >= LOADED_BW * bw)
    if len(loaded):
        i = loaded[0]
        early = bool(f[i:until].min() < LOADED_BW * bw)
        down = np.flatnonzero(np.diff(f[i:until]) < 0)  # its first loading peak: where it first falls
        low = f[i + down[0]:until].min() / bw if len(down) else f[i:until].min() / bw
    else:
        low, early = np.nan, True
    return {"grf_first_peak_bw": p1 / bw, "grf_valley_bw": valley / bw, "grf_second_peak_bw": f[i2] / bw,
            "grf_time_to_first_peak_ms": 1e3 * (t[i1] - t[0]), "loading_rate_bw_s": rate,
            "raw_grf_peak_bw": raw.max() / bw, "early_unloading_pct": 100.0 * early, "min_loaded_vgrf_bw": low}


def _resample(t, y, a, b):
    return np.interp(a + (b - a) * _PCT / 100.0, t, y)


def _mean(xs):
    xs = [x for x in xs if np.isfinite(x)]
    return float(np.mean(xs)) if xs else float("nan")


def _pearson(a, b):
    if np.std(a) == 0 or np.std(b) == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def _clearance(signals, s):
    """The foot's lowest point above the ground (m): ``toe_clearance_X`` (the CSV) or ``clear_X``
    (the walker), or None."""
    for name in (f"toe_clearance_{s}", f"clear_{s}"):
        if name in signals:
            return np.asarray(signals[name], float)
    return None


def _window_change(x, k):
    """max over i of (max − min) of x[i : i + k + 1]: the largest change within k samples."""
    if len(x) < 2:
        return float("nan")
    k = max(1, min(int(k), len(x) - 1))
    w = np.lib.stride_tricks.sliding_window_view(x, k + 1)
    return float((w.max(axis=1) - w.min(axis=1)).max())


def _effort(signals, fig, span, strides, h, bw, mass_kg, torque_limits):
    """Torque and work figures over the span [i0, i1) (module docstring)."""
    i0, i1 = span
    names = [f"{j}_{s}" for s in SIDES for j in JOINTS]
    work = {}
    for name in names:
        j, s = name.split("_")
        keys = (f"peak_torque_{j}_nm_per_kg_{s}", f"max_torque_change_5ms_{j}_nm_per_kg_{s}",
                f"at_torque_limit_{j}_pct_{s}", f"positive_work_{j}_j_per_stride_{s}")
        tk = f"tau_{name}"
        if tk not in signals or name not in signals or i1 - i0 < 2:
            for k in keys:
                fig[k] = float("nan")
            continue
        tau = np.asarray(signals[tk], float)
        q = np.asarray(signals[name], float)
        seg = tau[i0:i1]
        fig[keys[0]] = float(np.abs(seg).max() / mass_kg)
        fig[keys[1]] = _window_change(seg, round(TORQUE_CHANGE_WINDOW_S / h)) / mass_kg
        lim = (torque_limits or {}).get(j)
        fig[keys[2]] = (float(100.0 * np.mean(np.abs(seg) >= AT_LIMIT_FRACTION * lim * mass_kg))
                        if lim is not None else float("nan"))
        qd = np.zeros_like(q)
        qd[1:] = np.diff(q) / h
        pos = np.maximum(tau * qd, 0.0) * h
        pos[0] = 0.0
        work[name] = float(pos[i0:i1].sum())
        nstr = len(strides)
        fig[keys[3]] = work[name] / nstr if nstr else float("nan")
    com = signals.get("com_x", signals.get("x"))
    dist = float(com[i1 - 1] - com[i0]) if com is not None and i1 - i0 >= 2 else float("nan")
    for key, group in (("mech_cot_patient", PATIENT_JOINTS), ("mech_cot_prosthesis", PROSTHETIC_JOINTS)):
        ok = all(g in work for g in group) and np.isfinite(dist) and dist > 0
        fig[key] = sum(work[g] for g in group) / (bw * dist) if ok else float("nan")


def gait_cycle(signals: dict, body_weight_n: float, h: float | None = None, t_start: float = 0.0,
               t_end: float | None = None, *, mass_kg: float | None = None,
               torque_limits: dict | None = None) -> CycleAnalysis:
    """The gait-cycle figures (module docstring) of ``signals`` over [t_start, t_end].

    ``signals``: arrays ``time``, ``grf_y_r``, ``grf_y_l`` (N) and the coordinates ``hip_r``,
    ``knee_r``, ``ankle_r``, ``hip_l``, ``knee_l``, ``ankle_l`` (rad, the model's signs); optional:
    the joint torques ``tau_hip_r`` … (N·m), ``com_x`` (m), the feet's lowest points ``clear_r``,
    ``clear_l`` or ``toe_clearance_r``, ``toe_clearance_l`` (m) — the figures that need one are NaN
    without it.  ``h``: the sample period (default: from ``time``); ``mass_kg``: the patient's mass
    for the N·m/kg figures (default: body weight / g); ``torque_limits``: {"hip", "knee", "ankle":
    N·m/kg} for ``at_torque_limit_*`` (NaN without it)."""
    t = np.asarray(signals["time"], float)
    if h is None:
        h = float(np.median(np.diff(t))) if len(t) > 1 else 1e-3
    if t_end is None:
        t_end = float(t[-1]) if len(t) else 0.0
    bw = float(body_weight_n)
    mass = float(mass_kg) if mass_kg is not None else bw / G
    raw = {s: np.asarray(signals[f"grf_y_{s}"], float) for s in SIDES}
    filt = {s: zero_phase_lowpass(raw[s], h, GRF_FILTER_HZ) for s in SIDES}
    st = {s: stances(raw[s], h) for s in SIDES}
    con = {}
    for s in SIDES:
        con[s] = np.zeros(len(t), bool)
        for a, b, _ in st[s]:
            con[s][a:b] = True
    rawc = {s: raw[s] > CONTACT_THRESHOLD_N for s in SIDES}
    both = con["r"] & con["l"]
    neither = ~con["r"] & ~con["l"]
    ang = {f"{j}_{s}": np.degrees(_SIGN[j] * np.asarray(signals[f"{j}_{s}"], float)) for j in JOINTS for s in SIDES}

    fig: dict = {}
    curves, grf, clear_curves = {}, {}, {}
    strides_of = {}
    for s in SIDES:
        iv = st[s]
        strides = []  # (hs index, to index, next hs index, relandings)
        for (a, e, nrel), (b, _, _) in zip(iv[:-1], iv[1:]):
            if a > 0 and t[a] >= t_start and t[b] <= t_end:  # a contact at sample 0 is no heel strike
                strides.append((a, e, b, nrel))
        strides_of[s] = strides
        fig[f"cycle_strides_{s}"] = len(strides)
        rows = {k: [] for k in ("stance_pct", "swing_pct", "stride_time_s", "touchdowns_per_stride",
                                "relandings_per_stance", "grf_first_peak_bw", "grf_valley_bw",
                                "grf_second_peak_bw", "grf_time_to_first_peak_ms", "loading_rate_bw_s",
                                "raw_grf_peak_bw", "early_unloading_pct", "min_loaded_vgrf_bw",
                                "min_toe_clearance_m", "swing_ground_contact_pct", "knee_at_contact_deg",
                                "knee_loading_flexion_deg", "knee_stance_peak_deg", "knee_peak_flexion_deg",
                                "ankle_toe_off_deg")}
        for j in JOINTS:
            rows[f"rom_{j}_deg"] = []
        per_curve = {j: [] for j in JOINTS}
        per_grf, per_clear = [], []
        clear = _clearance(signals, s)
        for a, e, b, nrel in strides:
            stance = 100.0 * (t[e] - t[a]) / (t[b] - t[a])
            rows["stance_pct"].append(stance)
            rows["swing_pct"].append(100.0 - stance)
            rows["stride_time_s"].append(t[b] - t[a])
            rc = rawc[s][a - 1:b].astype(np.int8)
            rows["touchdowns_per_stride"].append(int(np.sum(np.diff(rc) == 1)))
            rows["relandings_per_stance"].append(nrel)
            for k, v in _stance_grf(t[a:e], filt[s][a:e], raw[s][a:e], bw).items():
                rows[k].append(v)
            per_grf.append(_resample(t[a:e], filt[s][a:e] / bw, t[a], t[e - 1]))
            # swing: [e, b); mid-swing its middle third
            rows["swing_ground_contact_pct"].append(100.0 * bool(rawc[s][e:b].any()))
            if clear is not None and b - e >= 3:
                m0 = e + int(np.floor(MID_SWING[0] * (b - e)))
                m1 = e + int(np.ceil(MID_SWING[1] * (b - e)))
                rows["min_toe_clearance_m"].append(float(clear[m0:m1].min()))
                per_clear.append(_resample(t[e:b], clear[e:b], t[e], t[b - 1]))
            for j in JOINTS:
                y = ang[f"{j}_{s}"]
                rows[f"rom_{j}_deg"].append(y[a:b + 1].max() - y[a:b + 1].min())
                per_curve[j].append(_resample(t[a:b + 1], y[a:b + 1], t[a], t[b]))
            knee = ang[f"knee_{s}"]
            lr = a + max(1, int(LOADING_RESPONSE_FRACTION * (e - a)))
            peak = knee[a:lr].max()
            rows["knee_at_contact_deg"].append(knee[a])
            rows["knee_stance_peak_deg"].append(peak)
            rows["knee_loading_flexion_deg"].append(peak - knee[a])
            rows["knee_peak_flexion_deg"].append(knee[a:b + 1].max())
            rows["ankle_toe_off_deg"].append(ang[f"ankle_{s}"][e - 1])
        for k, v in rows.items():
            fig[f"{k}_{s}"] = _mean(v)
        times = rows["stride_time_s"]
        fig[f"stride_time_cv_pct_{s}"] = (float(100.0 * np.std(times, ddof=1) / np.mean(times))
                                         if len(times) >= 2 else float("nan"))
        fig[f"knee_stance_flexion_deg_{s}"] = fig[f"knee_stance_peak_deg_{s}"]  # the old name (docstring)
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
        if per_clear:
            g = np.array(per_clear)
            clear_curves[s] = (g.mean(0), g.std(0))
    ref = strides_of["r"] or strides_of["l"]
    fig["double_support_pct"] = _mean([100.0 * both[a:b].mean() for a, _, b, _ in ref])
    fig["flight_pct"] = _mean([100.0 * neither[a:b].mean() for a, _, b, _ in ref])
    span = (ref[0][0], ref[-1][2]) if ref else (0, 0)
    total = filt["r"] + filt["l"]
    i0, i1 = span
    fig["min_total_vgrf_bw"] = float(total[i0:i1].min() / bw) if i1 > i0 else float("nan")
    _effort(signals, fig, span, ref, h, bw, mass, torque_limits)
    return CycleAnalysis(fig, curves, grf, clearance=clear_curves, total_vgrf=(t[i0:i1], total[i0:i1] / bw))
