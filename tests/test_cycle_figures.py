"""The gait-cycle figures of issue 26 (gait/cycle.py) on synthetic series with known answers: one
stance per foot contact (relandings merged, touches in swing not stances), no hop (total vGRF, one
loading per stance), toe clearance in mid-swing, stride-time CV, knee flexion after contact, torque
and work figures; and one short real walk through `prosthesis walk --json`."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from prosthesis_env.gait import normative
from prosthesis_env.gait.cycle import contact, gait_cycle, stances

REPO = Path(__file__).resolve().parents[1]
H = 1e-3
BW = 700.0
MASS = 75.0


def stance_vgrf(s, p1=1.2, valley=0.7, p2=1.1):
    """vGRF (BW) over stance s in [0, 1]: a sine rise to p1 at 20 %, cosine segments to the valley
    at 50 % and p2 at 80 %, a cosine fall to 0."""
    f = np.zeros_like(s)

    def seg(x, a, b, fa, fb):
        return fa + (fb - fa) * 0.5 * (1.0 - np.cos(np.pi * (x - a) / (b - a)))

    k = s < 0.2
    f[k] = p1 * np.sin(0.5 * np.pi * s[k] / 0.2)
    k = (s >= 0.2) & (s < 0.5)
    f[k] = seg(s[k], 0.2, 0.5, p1, valley)
    k = (s >= 0.5) & (s < 0.8)
    f[k] = seg(s[k], 0.5, 0.8, valley, p2)
    k = (s >= 0.8) & (s <= 1.0)
    f[k] = p2 * np.cos(0.5 * np.pi * (s[k] - 0.8) / 0.2)
    return f


def walk(strides_r=None, stance=0.6, valley=0.7, T=8.0):
    """Signals of a gait with heel strikes of r at ``strides_r`` (default every 1 s from 0.05 s),
    l half a stride later; each stance ``stance`` s long; normative joint curves over each stride."""
    t = np.arange(int(round(T / H))) * H
    hs_r = np.asarray(strides_r if strides_r is not None else 0.05 + np.arange(int(T)), float)
    sig = {"time": t}
    # l: half a stride later, and one stance before the first (in contact at t = 0: no heel strike)
    hs_l = np.concatenate([[hs_r[0] - 0.5 * (hs_r[1] - hs_r[0])], hs_r[:-1] + 0.5 * np.diff(hs_r)])
    for side, hs in (("r", hs_r), ("l", hs_l)):
        f = np.zeros_like(t)
        pct = np.zeros_like(t)
        for a, b in zip(hs, np.append(hs[1:], hs[-1] + 1.0)):
            m = (t >= a) & (t <= a + stance)
            f[m] = stance_vgrf((t[m] - a) / stance, valley=valley) * BW
            m = (t >= a) & (t < b)
            pct[m] = 100.0 * (t[m] - a) / (b - a)
        sig[f"grf_y_{side}"] = f
        sig[f"hip_{side}"] = np.radians(normative.curve("hip", pct))
        sig[f"knee_{side}"] = -np.radians(normative.curve("knee", pct))
        sig[f"ankle_{side}"] = np.radians(normative.curve("ankle", pct))
    return sig, hs_r


def test_a_relanding_within_one_contact_is_one_stance():
    """The semi-active walk's sound foot: it lands, unloads to 0 for ~37 ms, lands again."""
    sig, hs = walk()
    f = sig["grf_y_l"]
    t = sig["time"]
    ref = gait_cycle(sig, BW).figures
    for a in hs[:-1] + 0.5:  # each sound stance: 40 ms in the air from 60 ms after its heel strike
        f[(t >= a + 0.06) & (t < a + 0.10)] = 0.0
    c = gait_cycle(sig, BW).figures
    assert c["cycle_strides_l"] == ref["cycle_strides_l"] == 6
    assert c["stance_pct_l"] == pytest.approx(ref["stance_pct_l"], abs=1e-9)
    assert c["relandings_per_stance_l"] == 1 and c["relandings_per_stance_r"] == 0
    assert c["touchdowns_per_stride_l"] == 2
    # one stance per contact, from the first landing: the knee still lands at the normative 4°
    assert c["knee_at_contact_deg_l"] == pytest.approx(ref["knee_at_contact_deg_l"], abs=1e-9)
    # ... where the former 20-ms debounce cut every such contact in two
    old, new = stances(f, H, gap_s=0.02, min_stance_s=0.02)[1:], stances(f, H)[1:]  # [0]: in contact at t = 0
    assert len(new) == 7 and len(old) == 2 * len(new)
    assert contact(f, H).sum() > contact(f, H, debounce_s=0.02).sum()
    # the relanding unloads the foot before 60 % of its stance: every stance breaks the rule
    assert c["early_unloading_pct_l"] == 100 and ref["early_unloading_pct_l"] == 0
    assert c["min_loaded_vgrf_bw_l"] == pytest.approx(0.0, abs=0.05)
    assert ref["min_loaded_vgrf_bw_l"] == pytest.approx(0.7, abs=0.01)


def test_a_touch_in_swing_is_not_a_stance():
    sig, hs = walk()
    t = sig["time"]
    for a in hs:  # a 12-ms touch of 0.2 BW in the middle of each prosthetic swing
        m = (t >= a + 0.79) & (t < a + 0.802)
        sig["grf_y_r"][m] = 0.2 * BW
    c = gait_cycle(sig, BW).figures
    ref = gait_cycle(walk()[0], BW).figures
    assert c["cycle_strides_r"] == ref["cycle_strides_r"] == 7
    assert c["stance_pct_r"] == pytest.approx(ref["stance_pct_r"], abs=1e-9)
    assert c["swing_ground_contact_pct_r"] == 100 and ref["swing_ground_contact_pct_r"] == 0
    assert c["swing_ground_contact_pct_l"] == 0
    assert c["touchdowns_per_stride_r"] == 2 and c["relandings_per_stance_r"] == 0


def test_min_total_vgrf_and_one_loading_per_stance():
    # stance 0.6 s, strides of 1 s: single support holds each foot's valley alone
    c = gait_cycle(walk(valley=0.3)[0], BW).figures
    assert c["min_total_vgrf_bw"] == pytest.approx(0.3, abs=0.005)
    for s in ("r", "l"):  # the 0.3-BW valley at 50 % of stance breaks "> 0.5 BW until 60 %"
        assert c[f"early_unloading_pct_{s}"] == 100
        assert c[f"min_loaded_vgrf_bw_{s}"] == pytest.approx(0.3, abs=0.005)
    c = gait_cycle(walk(valley=0.7)[0], BW).figures
    assert c["min_total_vgrf_bw"] == pytest.approx(0.7, abs=0.005)
    assert c["early_unloading_pct_r"] == 0 and c["early_unloading_pct_l"] == 0


def test_min_toe_clearance_is_taken_in_mid_swing():
    sig, hs = walk()
    t = sig["time"]
    for s in ("r", "l"):
        con = contact(sig[f"grf_y_{s}"], H)
        clear = np.full_like(t, -0.002)  # loaded: the compliant sole 2 mm in
        # swings: from each toe off to the next heel strike
        off = np.flatnonzero(np.diff(con.astype(int)) == -1) + 1
        on = np.flatnonzero(np.diff(con.astype(int)) == 1) + 1
        for a in off:
            later = on[on > a]
            if not len(later):
                continue
            b = later[0]
            u = (np.arange(a, b) - a) / (b - a)
            # 6 cm arch with a dip to 2 cm at mid-swing; lower (0) at toe off and heel strike
            clear[a:b] = 0.06 * np.sin(np.pi * u) - 0.04 * np.exp(-(((u - 0.5) / 0.05) ** 2))
        sig[f"clear_{s}"] = clear if s == "r" else clear + 0.01
    c = gait_cycle(sig, BW).figures
    assert c["min_toe_clearance_m_r"] == pytest.approx(0.02, abs=2e-4)
    assert c["min_toe_clearance_m_l"] == pytest.approx(0.03, abs=2e-4)
    # the CSV's name for the same signal
    csv = {k: v for k, v in sig.items() if not k.startswith("clear_")}
    csv["toe_clearance_r"], csv["toe_clearance_l"] = sig["clear_r"], sig["clear_l"]
    assert gait_cycle(csv, BW).figures["min_toe_clearance_m_r"] == c["min_toe_clearance_m_r"]
    assert np.isnan(gait_cycle(walk()[0], BW).figures["min_toe_clearance_m_r"])  # no signal: undefined


def test_stride_time_cv():
    durations = np.array([1.00, 1.04, 0.98, 1.02, 0.96, 1.03, 0.99])
    hs = 0.05 + np.concatenate([[0.0], np.cumsum(durations)])
    c = gait_cycle(walk(hs, T=8.2)[0], BW).figures
    assert c["cycle_strides_r"] == len(durations)
    cv = 100 * np.std(durations, ddof=1) / np.mean(durations)
    assert cv == pytest.approx(2.862, abs=0.001)  # people: 1.5-3 %
    assert c["stride_time_cv_pct_r"] == pytest.approx(cv, abs=0.01)
    assert c["stride_time_s_r"] == pytest.approx(np.mean(durations), abs=1e-3)
    assert gait_cycle(walk()[0], BW).figures["stride_time_cv_pct_r"] == pytest.approx(0.0, abs=1e-9)


def test_knee_flexion_after_contact_not_the_angle_at_contact():
    sig, hs = walk()
    t = sig["time"]
    # the sound knee: lands 20° flexed, flexes a further 12° (to 32° at 15 % of its stance), then
    # extends; the prosthetic knee lands 19° flexed and only extends (the walk)
    for s, (at_ic, extra) in (("l", (20.0, 12.0)), ("r", (19.0, 0.0))):
        con = contact(sig[f"grf_y_{s}"], H)
        knee = np.full_like(t, at_ic)
        on = np.flatnonzero(np.diff(con.astype(int)) == 1) + 1
        for a in on:
            u = (t[a:a + 600] - t[a]) / 0.6  # fraction of the 0.6-s stance
            bump = extra * np.sin(np.pi * np.clip(u / 0.3, 0, 1))  # peak at 15 % of stance
            knee[a:a + 600] = at_ic + bump - 15.0 * np.clip((u - 0.3) / 0.4, 0, 1)
        sig[f"knee_{s}"] = -np.radians(knee)
    c = gait_cycle(sig, BW).figures
    assert c["knee_loading_flexion_deg_l"] == pytest.approx(12.0, abs=0.01)
    assert c["knee_at_contact_deg_l"] == pytest.approx(20.0, abs=0.01)
    assert c["knee_stance_peak_deg_l"] == pytest.approx(32.0, abs=0.01)
    assert c["knee_loading_flexion_deg_r"] == pytest.approx(0.0, abs=1e-9)
    assert c["knee_at_contact_deg_r"] == pytest.approx(19.0, abs=1e-9)


def _effort_walk():
    sig, hs = walk()
    t = sig["time"]
    w = 2 * np.pi  # the stride: 1 s
    z = np.zeros_like(t)
    for j in ("hip", "knee", "ankle"):
        for s in ("r", "l"):
            sig[f"tau_{j}_{s}"] = z.copy()
            sig[f"{j}_{s}"] = z.copy()
    # sound hip: τ = A sin ωt, θ = B sin ωt: the positive work per stride is A·B exactly
    A, B = 80.0, 0.4
    sig["tau_hip_l"], sig["hip_l"] = A * np.sin(w * t), B * np.sin(w * t)
    # residual hip: a torque saturated at its 2 N·m/kg limit, |τ| = L where |sin| >= L / A2
    A2, L = 2.0 * 2.0 * MASS, 2.0 * MASS
    sig["tau_hip_r"] = np.clip(A2 * np.sin(w * t), -L, L)
    # sound knee: a trapezoid of 2 N·m/kg per stride, up and down in 10 ms: 1 N·m/kg within any 5 ms
    u = t % 1.0
    ramp = (np.clip((u - 0.5) / 0.010, 0, 1) - np.clip((u - 0.8) / 0.010, 0, 1)) * 2.0 * MASS
    sig["tau_knee_l"] = ramp
    # prosthetic knee: work of its own (the device's), kept out of the patient's cost
    sig["tau_knee_r"], sig["knee_r"] = 10.0 * np.sin(w * t), 0.5 * np.sin(w * t)
    sig["com_x"] = 1.25 * t
    return sig, A * B, 10.0 * 0.5, A2, L


def test_torque_and_work_figures():
    sig, work_hip, work_knee_r, A2, L = _effort_walk()
    limits = {"hip": 2.0, "knee": 1.5, "ankle": 2.5}
    c = gait_cycle(sig, BW, mass_kg=MASS, torque_limits=limits).figures
    # (θ̇ by backward difference lags by h/2: a first-order error in h·ω, ~0.5 % here)
    assert c["positive_work_hip_j_per_stride_l"] == pytest.approx(work_hip, rel=1e-2)
    assert c["positive_work_knee_j_per_stride_r"] == pytest.approx(work_knee_r, rel=1e-2)
    # the span: the prosthetic strides, 7 of 1 s, 1.25 m each; the patient's joints only
    dist = 7 * 1.25
    assert c["mech_cot_patient"] == pytest.approx(7 * work_hip / (BW * dist), rel=1e-2)
    assert c["mech_cot_prosthesis"] == pytest.approx(7 * work_knee_r / (BW * dist), rel=1e-2)
    share = 100 * (1 - 2 / np.pi * np.arcsin(L / A2))  # of time with |sin| >= 1/2: 66.7 %
    assert c["at_torque_limit_hip_pct_r"] == pytest.approx(share, abs=0.2)
    assert c["at_torque_limit_hip_pct_l"] == 0.0
    assert c["peak_torque_hip_nm_per_kg_r"] == pytest.approx(2.0)
    assert c["peak_torque_hip_nm_per_kg_l"] == pytest.approx(80.0 / MASS, rel=1e-4)
    assert c["max_torque_change_5ms_knee_nm_per_kg_l"] == pytest.approx(1.0, abs=1e-6)
    assert c["peak_torque_knee_nm_per_kg_l"] == pytest.approx(2.0)
    assert c["at_torque_limit_knee_pct_l"] > 0  # 2.0 N·m/kg is above the knee's 1.5
    # without the limits the time at them is undefined, the rest is not
    c = gait_cycle(sig, BW, mass_kg=MASS).figures
    assert np.isnan(c["at_torque_limit_hip_pct_r"]) and np.isfinite(c["mech_cot_patient"])


# ---- one short real walk: every new figure is in `walk --json`, finite, named with its unit ------

NEW = [
    "min_total_vgrf_bw", "mech_cot_patient", "mech_cot_prosthesis",
    *[f"{k}_{s}" for s in ("r", "l") for k in (
        "relandings_per_stance", "early_unloading_pct", "min_loaded_vgrf_bw", "min_toe_clearance_m",
        "swing_ground_contact_pct", "stride_time_s", "stride_time_cv_pct", "knee_at_contact_deg",
        "knee_loading_flexion_deg", "knee_stance_peak_deg", "knee_peak_flexion_deg")],
    *[f"{q}_{j}_{u}_{s}" for s in ("r", "l") for j in ("hip", "knee", "ankle") for q, u in (
        ("peak_torque", "nm_per_kg"), ("max_torque_change_5ms", "nm_per_kg"), ("at_torque_limit", "pct"),
        ("positive_work", "j_per_stride"))],
]
UNIT = re.compile(r"_(bw|m|pct|s|deg|nm_per_kg|j_per_stride|per_stance)_[rl]$|^mech_cot_|^min_total_vgrf_bw$")


def test_walk_json_has_the_new_figures_with_units(tmp_path):
    csv = tmp_path / "w.csv"
    cmd = [sys.executable, "-c", "import sys; from prosthesis_env.cli import main; sys.exit(main())",
           "walk", "--seconds", "6", "--json", "--series", str(csv)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert res.returncode == 0, res.stdout + res.stderr
    out = json.loads(res.stdout)
    for k in NEW:
        assert k in out, k
        assert isinstance(out[k], (int, float)) and np.isfinite(out[k]), (k, out[k])
        assert UNIT.search(k), k
    # invariants of any walk, not of today's gait
    assert out["cycle_strides_r"] >= 2 and 0 < out["mech_cot_patient"] < 1
    limits = {"hip": 2.0, "knee": 1.5, "ankle": 2.5}  # the default config's (N·m/kg)
    for s in ("r", "l"):
        for k in ("early_unloading_pct", "swing_ground_contact_pct"):
            assert 0 <= out[f"{k}_{s}"] <= 100
        assert out[f"knee_stance_peak_deg_{s}"] == pytest.approx(
            out[f"knee_at_contact_deg_{s}"] + out[f"knee_loading_flexion_deg_{s}"], abs=1e-9)
        assert out[f"knee_loading_flexion_deg_{s}"] >= 0
        for j, lim in limits.items():
            assert 0 <= out[f"at_torque_limit_{j}_pct_{s}"] <= 100
            assert out[f"peak_torque_{j}_nm_per_kg_{s}"] <= lim + 1e-9  # every actuated joint is bounded
            assert out[f"max_torque_change_5ms_{j}_nm_per_kg_{s}"] <= 2 * out[f"peak_torque_{j}_nm_per_kg_{s}"] + 1e-9
    assert out["min_total_vgrf_bw"] > -0.05  # (below 0 only by the 50-Hz filter's undershoot)
    with open(csv) as fh:
        header = fh.readline().strip().split(",")
    assert header[-2:] == ["toe_clearance_r", "toe_clearance_l"]
    # the series' clearance columns give the JSON's figure back (the body weight: the model's total
    # mass × g, as `prosthesis walk` takes it; the figures from 1.5 s, a quarter of the walk)
    from prosthesis_env.commands.walk import default_walk_config_path
    from prosthesis_env.gait.series import cycle_from_csv
    from prosthesis_env.gait.walker import WalkConfig, Walker

    bw = Walker(WalkConfig.load(default_walk_config_path()), max_seconds=1).model.total_mass * 9.81
    c = cycle_from_csv(csv, bw, t_start=1.5).figures
    for s in ("r", "l"):
        assert c[f"min_toe_clearance_m_{s}"] == pytest.approx(out[f"min_toe_clearance_m_{s}"], rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("seconds", [0.5, 6.0])
def test_walk_figure_is_drawn_with_and_without_complete_strides(tmp_path, seconds):
    import warnings

    from prosthesis_env.commands.walk import metrics_start, run_walk
    from prosthesis_env.plots import plot_walk

    _, w, _, frames = run_walk(seconds, record_frames=True)
    path = tmp_path / "walk.png"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no empty legend, no NaN formatting trouble
        plot_walk(w, frames, path, t_start=metrics_start(seconds))
    assert path.stat().st_size > 50_000
