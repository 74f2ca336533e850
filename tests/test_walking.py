"""The walking patient: gait bounds, events, metrics, convergence in h, determinism."""

import numpy as np
import pytest

from prosthesis_env.commands.walk import default_walk_config_path, run_walk
from prosthesis_env.gait.metrics import clean_events, gait_metrics, step_table, symmetry_index
from prosthesis_env.gait.walker import WalkConfig, Walker


@pytest.fixture(scope="module")
def walk20():
    out, w, ctrl, _ = run_walk(20.0, "constant")
    return out, w


def test_default_patient_walks_20s_like_a_person(walk20):
    out, _ = walk20
    assert not out["fell"] and out["physics_error"] is None and out["seconds"] == pytest.approx(20.0)
    assert abs(out["speed_m_s"] - 1.2) <= 0.1
    assert 90 <= out["cadence_steps_min"] <= 130
    # (0.75 m before the gait-cycle change; a 1.75 m adult's step at 1.2 m/s is 0.7-0.8 m, Perry &
    # Burnfield; the new cycle walks at 95 steps/min with 0.76 m steps)
    assert 0.6 <= out["step_length_m"] <= 0.8
    peaks = out["peak_torque_n_m_kg"]
    assert max(peaks["hip_r"], peaks["hip_l"]) <= 2.0 + 1e-9
    assert max(peaks["knee_r"], peaks["knee_l"]) <= 1.5 + 1e-9
    assert max(peaks["ankle_r"], peaks["ankle_l"]) <= 2.5 + 1e-9
    assert out["scuffs"] == 0
    assert abs(out["step_length_si"]) <= 0.05
    assert out["lcp_fallbacks"] == 0
    assert out["strides"] >= 10


def test_gait_events_alternate_and_stride_is_sum_of_steps(walk20):
    _, w = walk20
    ev = clean_events(w.events())
    hs = ev.heel_strikes
    sides = hs[:, 1]
    assert np.all(sides[1:] != sides[:-1])  # R, L, R, L ...
    steps = step_table(ev)
    for side in (0, 1):
        own = hs[hs[:, 1] == side][:, 0]
        strides = np.diff(own)
        # each stride = the two step times that make it up
        for a, b, stride in zip(own[:-1], own[1:], strides):
            inside = steps[(steps[:, 0] > a + 1e-9) & (steps[:, 0] <= b + 1e-9)]
            assert len(inside) == 2
            assert inside[:, 3].sum() == pytest.approx(stride, abs=1e-9)
    # toe offs alternate with heel strikes on each side
    for side in (0, 1):
        h = hs[hs[:, 1] == side][:, 0]
        t = ev.toe_offs[ev.toe_offs[:, 1] == side][:, 0]
        merged = np.sort(np.concatenate([h, t]))
        kinds = np.isin(merged, h)
        assert np.all(kinds[1:] != kinds[:-1])


def synthetic_events(step_r, step_l, t_r, t_l, n=12):
    """Raw contact events of an ideal gait: (time, type, side, x)."""
    ev, t, x = [], 0.0, 0.0
    for k in range(n):
        side = k % 2
        t += t_r if side == 0 else t_l
        x += step_r if side == 0 else step_l
        ev.append((t, 0, side, x))
        ev.append((t + 0.5 * (t_r + t_l) + 0.1, 1, side, x + 0.2))  # toe off before the next strike
    return np.array(sorted(ev))


def synthetic_signals(T):
    t = np.arange(0, T, 1e-3)
    z = np.zeros_like(t)
    sig = {k: z.copy() for k in ("acc_axial", "acc_vertical", "socket_force", "tau_hip_r", "tau_knee_r",
                                 "tau_ankle_r", "tau_hip_l", "tau_knee_l", "tau_ankle_l")}
    sig["time"] = t
    sig["com_x"] = 1.2 * t
    return sig


def test_symmetry_index_zero_when_symmetric_and_signed_otherwise():
    ev = synthetic_events(0.65, 0.65, 0.55, 0.55)
    m = gait_metrics(synthetic_signals(8.0), ev, 75.0)
    assert m["step_length_si"] == pytest.approx(0.0, abs=1e-12)
    assert m["step_time_si"] == pytest.approx(0.0, abs=1e-12)
    assert m["cadence_steps_min"] == pytest.approx(60 / 0.55)
    ev = synthetic_events(0.70, 0.60, 0.60, 0.50)  # longer, slower prosthetic steps
    m = gait_metrics(synthetic_signals(8.0), ev, 75.0)
    assert m["step_length_si"] == pytest.approx((0.70 - 0.60) / 0.65)
    assert m["step_time_si"] == pytest.approx((0.60 - 0.50) / 0.55)
    assert symmetry_index(1.0, 2.0) < 0 < symmetry_index(2.0, 1.0)


def test_metrics_agree_with_hand_computation(walk20):
    out, w = walk20
    ev = w.events()
    # by hand: heel strikes are the touch events that follow >= 0.1 s of flight of that foot
    hs = []
    for side in (0, 1):
        e = ev[ev[:, 2] == side]
        last_lift = -1.0
        for t, typ, _, x in e:
            if typ == 1:
                last_lift = t
            elif t - last_lift >= 0.1 and last_lift >= 0:
                hs.append((t, side, x))
    hs = np.array(sorted(hs))
    hs = hs[hs[:, 0] >= 5.0]  # the metrics window (run_walk analyses t >= 3 s at 20 s)
    d = np.diff(hs, axis=0)
    right = d[hs[1:, 1] == 0]
    m = gait_metrics(w.signals(), ev, 75.0, t_start=5.0)
    assert m["step_length_r_m"] == pytest.approx(right[:, 2].mean(), rel=1e-9)
    assert m["step_time_r_s"] == pytest.approx(right[:, 0].mean(), rel=1e-9)
    s = w.signals()
    k = s["time"] >= 5.0
    dx, dt = s["com_x"][k][-1] - s["com_x"][k][0], s["time"][k][-1] - s["time"][k][0]
    assert m["speed_m_s"] == pytest.approx(dx / dt)
    # the pylon's rate is its length's derivative (semi-implicit Euler: q' = q + h v'), not a copy of it
    rate, length = s["pylon_rate"][k], s["q_pylon"][k]
    np.testing.assert_allclose(np.diff(length) / np.diff(s["time"][k]), rate[1:], rtol=1e-6, atol=1e-9)
    assert np.ptp(rate) > 0.05 and "pylon" not in s


@pytest.fixture(scope="module")
def walks_h():
    """12-s walks of the default patient at h = 1 ms and 0.5 ms: (gait_metrics, cycle figures)."""
    from prosthesis_env.gait.cycle import gait_cycle

    out = {}
    for h in (1e-3, 5e-4):
        cfg = WalkConfig.load(default_walk_config_path(), {"h": h})
        w = Walker(cfg, max_seconds=13)
        w.reset()
        assert w.run(12.0)
        s = w.signals()
        out[h] = (gait_metrics(s, w.events(), 75.0, t_start=4.0),
                  gait_cycle(s, w.model.total_mass * 9.81, h, t_start=4.0).figures)
    return out


def test_stump_deceleration_converges_in_h(walks_h):
    a, b = (walks_h[h][0]["peak_stump_decel_g_mean"] for h in (1e-3, 5e-4))
    assert abs(a - b) / b < 0.05


def test_grf_peaks_converge_in_h(walks_h):
    """A compliant heel pad makes the landing a loading: the raw vGRF at the physics rate converges
    as h halves (a rigid collision's peak doubles)."""
    for sd in ("r", "l"):
        a, b = (walks_h[h][1][f"raw_grf_peak_bw_{sd}"] for h in (1e-3, 5e-4))
        assert abs(a - b) / b < 0.15, (sd, a, b)
        a, b = (walks_h[h][1][f"grf_first_peak_bw_{sd}"] for h in (1e-3, 5e-4))
        assert abs(a - b) / b < 0.05, (sd, a, b)


def test_default_walk_has_a_human_gait_cycle(walk20):
    """The gait-cycle targets of docs/walking.md (Winter; Perry & Burnfield), as a gait lab measures
    them (gait.cycle, the figures `prosthesis walk --json` prints)."""
    out, _ = walk20
    assert 14 <= out["double_support_pct"] <= 26
    assert out["flight_pct"] < 0.5
    for sd in ("r", "l"):
        assert 55 <= out[f"stance_pct_{sd}"] <= 66, sd
        assert out[f"touchdowns_per_stride_{sd}"] == pytest.approx(1.0), sd
        assert 0.95 <= out[f"grf_first_peak_bw_{sd}"] <= 1.4, sd
        assert 50 <= out[f"grf_time_to_first_peak_ms_{sd}"] <= 250, sd
        assert 0.5 <= out[f"grf_valley_bw_{sd}"] <= 0.95, sd
        assert out[f"loading_rate_bw_s_{sd}"] <= 30, sd
        assert out[f"raw_grf_peak_bw_{sd}"] <= 2.5, sd
    assert out["corr_hip_l"] >= 0.85 and out["corr_knee_l"] >= 0.85 and out["corr_ankle_l"] >= 0.6
    assert 8 <= out["knee_stance_flexion_deg_l"] <= 30
    # the stump's largest deceleration of a stride is the prosthetic loading, not an artefact
    assert out["stump_peak_in_window_fraction"] >= 0.9


def test_sound_ankle_plantarflexed_at_toe_off(walk20):
    # released in pre-swing (sound_preswing_*), the unloading sound foot plantarflexes as a person's
    # does (-17 deg measured; the v0 gait's left the ground about neutral, -1 deg)
    out, _ = walk20
    assert out["ankle_toe_off_deg_l"] <= -6


def test_step_time_symmetric(walk20):
    # +3.4 % measured (the v0 gait: +10 %, its prosthetic step longer in time)
    out, _ = walk20
    assert abs(out["step_time_si"]) <= 0.05


def test_walking_is_deterministic():
    runs = []
    for _ in range(2):
        w = Walker(WalkConfig.load(default_walk_config_path()), max_seconds=3)
        w.reset(rng=np.random.default_rng(3), angle_noise=0.05, speed_noise=0.05)
        w.run(2.0)
        runs.append(np.concatenate([w.sim.q, w.sim.v, w.signals()["acc_axial"]]))
    assert np.array_equal(runs[0], runs[1])


def test_fsm_controller_walks_and_changes_phases():
    out, w, ctrl, _ = run_walk(10.0, "fsm")
    assert not out["fell"]
    assert 90 <= out["cadence_steps_min"] <= 130


def test_damper_lag_follows_first_order():
    w = Walker(WalkConfig.load(default_walk_config_path()), max_seconds=2)
    w.reset()
    w.step(k=None, beta=500.0, damper_tau=0.015)
    w.step(k=None, beta=2000.0, damper_tau=0.015)  # one 10 ms period after a step command
    _, beta = w.device_state
    expected = 2000.0 + (500.0 - 2000.0) * np.exp(-0.010 / 0.015)
    assert beta == pytest.approx(expected, rel=1e-9)
    with pytest.raises(ValueError, match="finite"):
        w.step(k=None, beta=float("nan"))


def test_walk_takes_the_patient_override_paths_of_every_command():
    a = WalkConfig.load(None, {"patient.mass_kg": 90.0, "contact.mu": 0.6, "gait.v_target": 1.1})
    b = WalkConfig.load(None, {"biped.patient.mass_kg": 90.0, "biped.contact.mu": 0.6, "gait.v_target": 1.1})
    assert a == b and a.biped.patient.mass_kg == 90.0 and a.biped.contact.mu == 0.6
    with pytest.raises(Exception, match="nonsense"):
        WalkConfig.load(None, {"patient.nonsense": 1.0})


def test_run_is_step_by_step_with_the_controller_on_each_observation():
    # Walker.run (what `prosthesis walk` runs) = the period loop by hand: the controller on the
    # observation before the period, the damper's lag, the callback after every period
    from prosthesis_env.controllers.impedance import make_controller

    cfg = WalkConfig.load(default_walk_config_path())
    a, b = Walker(cfg, max_seconds=3), Walker(cfg, max_seconds=3)
    ca, cb = (make_controller("fsm", a.k_design, a.beta_design) for _ in range(2))
    for w, c in ((a, ca), (b, cb)):
        w.reset()
        c.reset()
    seen = []
    assert a.run(1.5, prosthesis=ca, damper_tau=0.015, each_period=lambda w: seen.append(w.time))
    for _ in range(150):
        assert b.step(*cb(b.observation()), damper_tau=0.015)
    assert np.array_equal(a.sim.q, b.sim.q) and np.array_equal(a.signals()["socket_force"], b.signals()["socket_force"])
    assert len(seen) == 150 and seen[-1] == pytest.approx(1.5)
    # a different lag is a different walk (the argument reaches the damper)
    c = Walker(cfg, max_seconds=3)
    c.reset()
    cc = make_controller("fsm", c.k_design, c.beta_design)
    cc.reset()
    c.run(1.5, prosthesis=cc, damper_tau=0.0)
    assert not np.array_equal(a.signals()["socket_force"], c.signals()["socket_force"])
