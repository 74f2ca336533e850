"""Gait-cycle analysis (gait/cycle.py) on synthetic signals with known answers; the stump window
metric; normative tables; the --series CSV and strict --json of a short real walk."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from prosthesis_env.commands.walk import torque_limits
from prosthesis_env.gait import normative
from prosthesis_env.gait.cycle import gait_cycle
from prosthesis_env.gait.metrics import STUMP_WINDOW_S, gait_metrics
from prosthesis_env.gait.series import SERIES_COLUMNS, cycle_from_csv, read_series_csv, write_series_csv
from prosthesis_env.physics.stepper import C_STEPS

REPO = Path(__file__).resolve().parents[1]
H = 1e-3
BW = 750.0
STRIDE = 1.0


def _seg(s, a, b, fa, fb):
    """Half-cosine from (a, fa) to (b, fb): zero slope at both ends."""
    return fa + (fb - fa) * 0.5 * (1.0 - np.cos(np.pi * (s - a) / (b - a)))


def stance_vgrf(s, p1=1.2, valley=0.7, p2=1.1):
    """vGRF (BW) over stance s in [0, 1]: sine rise to p1 at 20 %, valley at 50 %, p2 at 80 %,
    sine fall to 0 (a non-zero slope at both ends, so the 20 N threshold costs ~2 ms)."""
    f = np.zeros_like(s)
    k = s < 0.2
    f[k] = p1 * np.sin(0.5 * np.pi * s[k] / 0.2)
    k = (s >= 0.2) & (s < 0.5)
    f[k] = _seg(s[k], 0.2, 0.5, p1, valley)
    k = (s >= 0.5) & (s < 0.8)
    f[k] = _seg(s[k], 0.5, 0.8, valley, p2)
    k = (s >= 0.8) & (s <= 1.0)
    f[k] = p2 * np.cos(0.5 * np.pi * (s[k] - 0.8) / 0.2)
    return f


def synthetic_walk(stance_r=0.6, stance_l=0.6, strides=6, t0_r=0.05, bounce_l=False):
    """Signals of an ideal gait: r heel strikes at t0_r + k, l half a stride later."""
    t = np.arange(int(round((strides + 0.3) / H))) * H
    sig = {"time": t}
    for side, t0, st in (("r", t0_r, stance_r), ("l", t0_r + 0.5, stance_l)):
        f = np.zeros_like(t)
        for k in range(-1, strides + 1):
            hs = t0 + k * STRIDE
            m = (t >= hs) & (t <= hs + st)
            f[m] = stance_vgrf((t[m] - hs) / st) * BW
            if bounce_l and side == "l" and k >= 0:
                # a 5 ms touch at 3 BW, 8 ms in the air, then the stance starts
                b = (t >= hs - 0.013) & (t < hs - 0.008)
                f[b] = 3.0 * BW
        sig[f"grf_y_{side}"] = f
        pct = 100.0 * (((t - t0) / STRIDE) % 1.0)
        sig[f"hip_{side}"] = np.radians(normative.curve("hip", pct))
        sig[f"knee_{side}"] = -np.radians(normative.curve("knee", pct))  # the model's knee: flexion -
        sig[f"ankle_{side}"] = np.radians(normative.curve("ankle", pct))
    sig["hip_r"] = 0.3 * np.sin(2 * np.pi * (t - t0_r))  # a prosthetic hip of known ROM
    return sig


def test_stance_double_support_and_flight_shares():
    c = gait_cycle(synthetic_walk(0.6, 0.6), BW, t_start=0.0).figures
    assert c["cycle_strides_r"] == 6 and c["cycle_strides_l"] == 5
    # the 20 N threshold shortens each stance by ~2 ms at either end (0.4 % of the stride)
    for s in ("r", "l"):
        assert c[f"stance_pct_{s}"] == pytest.approx(60.0, abs=0.5)
        assert c[f"swing_pct_{s}"] == pytest.approx(40.0, abs=0.5)
        assert c[f"touchdowns_per_stride_{s}"] == 1
    assert c["double_support_pct"] == pytest.approx(20.0, abs=0.6)
    assert c["flight_pct"] == 0.0
    c = gait_cycle(synthetic_walk(0.45, 0.45), BW).figures
    assert c["double_support_pct"] == 0.0
    assert c["flight_pct"] == pytest.approx(10.0, abs=0.6)
    c = gait_cycle(synthetic_walk(0.62, 0.55), BW).figures  # a shorter sound stance
    assert c["stance_pct_r"] == pytest.approx(62.0, abs=0.5) and c["stance_pct_l"] == pytest.approx(55.0, abs=0.5)
    assert c["double_support_pct"] == pytest.approx(17.0, abs=0.6)  # overlaps of 12 % and 5 %


def test_vgrf_peaks_valley_and_loading_rate():
    c = gait_cycle(synthetic_walk(0.6, 0.6), BW).figures
    t1 = 0.2 * 0.6  # s to the first peak
    # F = p1 sin(pi t / (2 t1)) on the rise: crossings of 20 % and 80 % of p1 in closed form
    t20, t80 = (2 * t1 / np.pi) * np.arcsin(0.2), (2 * t1 / np.pi) * np.arcsin(0.8)
    rate = 0.6 * 1.2 / (t80 - t20)
    for s in ("r", "l"):
        assert c[f"grf_first_peak_bw_{s}"] == pytest.approx(1.2, abs=0.005)
        assert c[f"grf_valley_bw_{s}"] == pytest.approx(0.7, abs=0.005)
        assert c[f"grf_second_peak_bw_{s}"] == pytest.approx(1.1, abs=0.005)
        assert c[f"grf_time_to_first_peak_ms_{s}"] == pytest.approx(1e3 * t1, abs=3.0)
        assert c[f"loading_rate_bw_s_{s}"] == pytest.approx(rate, rel=0.02)
        assert c[f"raw_grf_peak_bw_{s}"] == pytest.approx(1.2, abs=1e-3)
    assert rate == pytest.approx(12.98, abs=0.01)  # the synthetic loading rate itself


def test_a_bounce_counts_as_a_touchdown_but_not_as_a_stance():
    c = gait_cycle(synthetic_walk(0.6, 0.6, bounce_l=True), BW).figures
    assert c["touchdowns_per_stride_l"] == 2 and c["touchdowns_per_stride_r"] == 1
    assert c["raw_grf_peak_bw_l"] == pytest.approx(3.0)
    # merged: the 8 ms in the air does not split the stance; it starts at the bounce, a relanding
    assert c["stance_pct_l"] == pytest.approx(61.3, abs=0.5)
    assert c["cycle_strides_l"] == 5
    assert c["relandings_per_stance_l"] == 1 and c["relandings_per_stance_r"] == 0


def test_joint_curves_rom_and_normative_correlation():
    ca = gait_cycle(synthetic_walk(0.6, 0.6), BW)
    c = ca.figures
    pct = np.linspace(0, 100, 101)
    for j in ("hip", "knee", "ankle"):
        mean, sd = ca.curves[f"{j}_l"]
        assert mean.shape == sd.shape == (101,)
        # the 20 N threshold detects heel strike ~2 ms (0.2 % of the cycle, <= 0.7° here) late
        np.testing.assert_allclose(mean, normative.curve(j, pct), atol=1.0)
        assert np.all(sd < 1e-6)  # identical strides
        assert c[f"corr_{j}_l"] == pytest.approx(1.0, abs=1e-3)  # knee sign: flexion +
    assert c["rom_knee_deg_l"] == pytest.approx(normative.KNEE_MEAN.max() - normative.KNEE_MEAN.min(), abs=0.1)
    assert c["rom_hip_deg_r"] == pytest.approx(np.degrees(0.6), abs=1e-3)
    assert c["corr_hip_r"] < 0.95  # a sine is not the normative hip
    # loading response: the first 40 % of stance = 24 % of the cycle holds the normative peak
    # (18.5° at 14 %); the knee lands at 4.0° (~0.2 % of the cycle late: 20 N threshold), so it
    # flexes 14.5° after contact
    assert c["knee_stance_peak_deg_l"] == pytest.approx(18.5, abs=0.1)
    assert c["knee_stance_flexion_deg_l"] == c["knee_stance_peak_deg_l"]  # the old name, kept
    assert c["knee_at_contact_deg_l"] == pytest.approx(4.0, abs=0.3)
    assert c["knee_loading_flexion_deg_l"] == pytest.approx(14.5, abs=0.4)
    assert c["knee_peak_flexion_deg_l"] == pytest.approx(63.0, abs=0.1)
    # toe off at 60 % of the cycle (the last loaded sample, ~2 ms early): -12.7° at 60 %, -7.0° at 58 %
    assert -12.7 <= c["ankle_toe_off_deg_l"] <= -11.0
    mean, _ = ca.grf["r"]
    assert mean.shape == (101,) and mean.max() == pytest.approx(1.2, abs=0.01)


def test_undefined_figures_are_nan_not_errors():
    sig = synthetic_walk(0.6, 0.6, strides=1)
    c = gait_cycle(sig, BW, t_start=0.5, t_end=0.9).figures  # no complete stride inside
    assert c["cycle_strides_r"] == 0
    assert np.isnan(c["stance_pct_r"]) and np.isnan(c["double_support_pct"]) and np.isnan(c["corr_knee_l"])


def _events(hs_r, hs_l, stance=0.6):
    ev = []
    for side, hs in ((0, hs_r), (1, hs_l)):
        for k, t in enumerate(hs):
            ev.append((t, 0, side, 0.7 * k))
            ev.append((t + stance, 1, side, 0.7 * k + 0.2))
    return np.array(sorted(ev))


def test_stump_peak_in_the_loading_window_vs_the_stride():
    t = np.arange(0, 6.0, H)
    hs_r = 0.2 + np.arange(5) * 1.1
    hs_l = hs_r + 0.55
    acc = np.zeros_like(t)

    def bump(tc, g):
        acc[:] = np.maximum(acc, g * 9.81 * np.exp(-0.5 * ((t - tc) / 0.005) ** 2))

    # strides 0-1: 2 g at 100 ms (in the window), 3 g at 500 ms (the sound landing, outside)
    # strides 2-3: 3.5 g at 50 ms and 1 g at 500 ms; stride 4 is incomplete (no next strike)
    for k, (g_in, g_out) in enumerate([(2.0, 3.0), (2.0, 3.0), (3.5, 1.0), (3.5, 1.0), (9.0, 9.0)]):
        bump(hs_r[k] + (0.1 if k < 2 else 0.05), g_in)
        bump(hs_r[k] + 0.5, g_out)
    z = np.zeros_like(t)
    sig = {"time": t, "acc_axial": acc, "acc_vertical": z, "socket_force": z, "com_x": 1.2 * t}
    sig.update({f"tau_{j}": z for j in ("hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")})
    m = gait_metrics(sig, _events(hs_r, hs_l), 75.0)
    assert STUMP_WINDOW_S == 0.2
    assert m["strides"] == 4
    assert m["peak_stump_decel_g_mean"] == pytest.approx((2.0 + 2.0 + 3.5 + 3.5) / 4, rel=1e-6)
    assert m["peak_stump_decel_g_sd"] == pytest.approx(0.75, rel=1e-6)
    assert m["peak_stump_decel_stride_g_mean"] == pytest.approx((3.0 + 3.0 + 3.5 + 3.5) / 4, rel=1e-6)
    assert m["peak_stump_decel_stride_g_sd"] == pytest.approx(0.25, rel=1e-6)
    assert m["stump_peak_in_window_fraction"] == pytest.approx(0.5)


def test_normative_tables():
    p = normative.PERCENT
    assert p.shape == (51,) and p[0] == 0 and p[-1] == 100
    for j in normative.JOINTS:
        mean, sd = normative.band(j, p)
        assert mean.shape == sd.shape == (51,) and np.all(sd > 0)
        assert normative.curve(j, 37.0) == pytest.approx(normative.band(j, 37.0)[0])
        assert mean[0] == pytest.approx(mean[-1], abs=2.5)  # a cycle
    # adults' curves (Winter; Perry & Burnfield), not children's: the knee lands near extension,
    # flexes 10-20° in loading response, peaks at 60-65° in swing; the hip's range 35-45°
    knee = normative.curve("knee", np.arange(101))
    assert 60 <= knee.max() <= 65 and 68 <= np.argmax(knee) <= 75  # swing flexion peak
    assert knee[0] <= 6 and 10 <= knee[:30].max() - knee[0] <= 20  # loading response after contact
    assert 30 <= knee[60] <= 42  # toe off
    hip = normative.curve("hip", np.arange(101))
    assert 35 <= np.ptp(hip) <= 45 and 18 <= hip[0] <= 25 and 45 <= np.argmin(hip) <= 55
    ankle = normative.curve("ankle", np.arange(101))
    assert -22 <= ankle.min() <= -15 and 60 <= np.argmin(ankle) <= 66  # push-off just after toe off
    assert 8 <= ankle[30:55].max() <= 12  # the ankle rocker's dorsiflexion
    g = normative.grf_shape(np.arange(101))
    assert normative.VGRF_BW.shape == (51,)
    assert 1.05 <= g[:50].max() <= 1.2 and 1.05 <= g[50:].max() <= 1.2 and 0.7 <= g[35:65].min() <= 0.8
    assert 18 <= np.argmax(g[:50]) <= 30 and 70 <= 50 + np.argmax(g[50:]) <= 85
    # the impulse the scaling assumed: a stance carries BW / (2 × 0.6) on average
    assert np.trapezoid(g, dx=0.01) == pytest.approx(1 / 1.2, rel=0.01)
    with pytest.raises(KeyError):
        normative.band("elbow", 10.0)


# ---- a short real walk: smoke tests of keys, the CSV and strict JSON ----------------------------


@pytest.fixture(scope="module")
def walk6():
    from prosthesis_env.commands.walk import run_walk

    out, w, _, _ = run_walk(6.0, "constant")
    return out, w


CYCLE_KEYS = ["double_support_pct", "flight_pct"] + [
    f"{k}_{s}" for s in ("r", "l") for k in (
        "stance_pct", "swing_pct", "grf_first_peak_bw", "grf_valley_bw", "grf_second_peak_bw",
        "grf_time_to_first_peak_ms", "loading_rate_bw_s", "raw_grf_peak_bw", "touchdowns_per_stride",
        "rom_hip_deg", "rom_knee_deg", "rom_ankle_deg", "corr_hip", "corr_knee", "corr_ankle",
        "knee_stance_flexion_deg", "knee_at_contact_deg", "knee_loading_flexion_deg", "ankle_toe_off_deg")]


def test_walk_output_has_the_cycle_figures(walk6):
    out, _ = walk6
    for k in CYCLE_KEYS + ["peak_stump_decel_g_mean", "peak_stump_decel_stride_g_mean",
                           "stump_peak_in_window_fraction"]:
        assert k in out, k
        assert out[k] is None or np.isfinite(out[k]), k
    assert out["cycle_strides_r"] >= 2
    # the window peak is a part of the stride: never above the stride's peak
    assert out["peak_stump_decel_g_mean"] <= out["peak_stump_decel_stride_g_mean"] + 1e-12


def test_series_csv_header_rows_and_round_trip(walk6, tmp_path):
    out, w = walk6
    path = tmp_path / "walk.csv"
    n = write_series_csv(w.signals(), path)
    with open(path) as fh:
        header = fh.readline().strip().split(",")
    assert tuple(header[: len(SERIES_COLUMNS)]) == SERIES_COLUMNS
    assert SERIES_COLUMNS[:3] == ("t_s", "x", "y") and SERIES_COLUMNS[-1] == "tau_ankle_l"
    assert n == int(w.counts[C_STEPS]) == round(6.0 / w.h)
    data = read_series_csv(path)
    assert len(data["t_s"]) == n
    np.testing.assert_allclose(data["stump_accel_axial_g"], w.signals()["acc_axial"] / 9.81, rtol=1e-9, atol=1e-12)
    bw = w.model.total_mass * 9.81
    kw = {"mass_kg": w.config.biped.patient.mass_kg, "torque_limits": torque_limits(w.config)}
    mem = gait_cycle(w.signals(), bw, t_start=1.5, **kw).figures
    csv = cycle_from_csv(path, bw, t_start=1.5, **kw).figures
    np.testing.assert_allclose(data["toe_clearance_r"], w.signals()["clear_r"], rtol=1e-9, atol=1e-12)
    assert np.isfinite(mem["at_torque_limit_hip_pct_r"]) and np.isfinite(mem["mech_cot_patient"])
    assert mem.keys() == csv.keys()
    for k in mem:
        assert csv[k] == pytest.approx(mem[k], rel=1e-6, abs=1e-6, nan_ok=True), k


def _strict(text):
    def refuse(c):
        raise ValueError(f"non-strict JSON constant {c}")

    return json.loads(text, parse_constant=refuse)


def test_cli_walk_json_is_strict_and_series_is_written(tmp_path):
    csv = tmp_path / "s.csv"
    cmd = [sys.executable, "-c", "import sys; from prosthesis_env.cli import main; sys.exit(main())",
           "walk", "--seconds", "0.3", "--json", "--series", str(csv)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert res.returncode == 0, res.stdout + res.stderr
    out = _strict(res.stdout)
    assert out["stance_pct_r"] is None  # 0.3 s: shorter than any stride, so no complete one: null
    assert out["series_rows"] == 300
    assert "NaN" not in res.stdout and "Infinity" not in res.stdout
    with open(csv) as fh:
        assert fh.readline().strip().split(",")[: len(SERIES_COLUMNS)] == list(SERIES_COLUMNS)
        assert sum(1 for _ in fh) == 300
    from prosthesis_env import strict_json

    assert _strict(strict_json.dumps({"a": float("nan"), "b": [np.float64("inf"), 1.5], "c": np.int64(2)})) == {
        "a": None, "b": [None, 1.5], "c": 2}


def test_series_with_the_fsm_controller(tmp_path):
    from prosthesis_env.commands.walk import run_walk

    _, w, _, _ = run_walk(0.5, "fsm")
    assert write_series_csv(w.signals(), tmp_path / "f.csv") == 500
