"""The whole-body controller's inverse dynamics (gait/wbc.py, a prototype behind ``gait.wbc``): the
accelerations it plans are the ones the stepper then produces under its torques."""

import numpy as np
import pytest

from prosthesis_env.gait import controller as gc
from prosthesis_env.gait.walker import WalkConfig, Walker
from prosthesis_env.gait.wbc import wbc_control
from prosthesis_env.physics.dynamics import forward_kinematics
from prosthesis_env.physics.stepper import model_views


def _walker():
    return Walker(WalkConfig.load(None, {"gait.similarity": 1, "gait.wbc": 1}), max_seconds=1.0)


def _plan_inputs(w):
    """The controller's inputs in ``w``'s current state: (model views, pos, ang, tau, K, B, qref), the
    joint inputs zero but for the pylon's spring–damper."""
    sim = w.sim
    n = len(sim.q)
    model = model_views(*sim.kernel_arrays()[:2])
    pos, ang = np.zeros((n, 2)), np.zeros(n)
    forward_kinematics(model[0], model[1], model[2], model[3], sim.q, pos, ang)
    zeros = np.zeros(n)
    K, B, qref = (a.copy() for a in sim.combine_passive(zeros, zeros, zeros))  # the pylon's spring–damper
    return model, pos, ang, np.zeros(n), K, B, qref


def _plan_and_step(w, phase, stance, t, contacts):
    """One sub-step under the controller's torques: (planned q̈, realised q̈)."""
    sim = w.sim
    n = len(sim.q)
    model, pos, ang, tau, K, B, qref = _plan_inputs(w)
    cs = w.cs.copy()
    cs[gc.S_PHASE], cs[gc.S_STANCE], cs[gc.S_T] = phase, stance, t
    cs[gc.S_VC:gc.S_VC + 4] = contacts
    z = wbc_control(w.gp, cs, model, sim.q, sim.v, pos, ang, sim.center_of_mass()[0], 0.0, sim.h, tau, K, B, qref,
                    np.zeros(n, dtype=np.bool_))[0]  # (z, the task rows, ...): z
    v0 = sim.v.copy()
    sim.step(tau, K, B, qref, include_passive=False)
    return z[:n], (sim.v - v0) / sim.h


def test_in_the_air_the_planned_accelerations_are_the_stepper_s():
    """No contact: A q̈ + H = τ exactly, so the plan and the step agree to the implicit pylon's share."""
    w = _walker()
    w.reset()  # the walk's start: mid-swing, every joint inside its range
    q = w.sim.q.copy()
    q[gc.BY] += 0.3  # every vertex well above the ground
    w.sim.reset(q, np.zeros_like(q))
    planned, real = _plan_and_step(w, gc.PH_SINGLE, 1, 0.2, np.zeros(4))
    assert np.all(np.isfinite(planned))
    np.testing.assert_allclose(real, planned, rtol=0.02, atol=0.05)
    assert planned[gc.BY] < -5.0  # unsupported, it falls


def test_on_the_ground_the_planned_pelvis_motion_is_the_stepper_s():
    """Standing on both feet: after the heel pads settle, the pelvis accelerates as planned (the
    contact model is compliant, the plan's rigid: a few per cent)."""
    w = _walker()
    sim = w.sim
    q = np.zeros_like(sim.q)
    q[gc.PYL] = w.gp[gc.I_SPRING_NOMINAL]
    q[gc.HIP_R], q[gc.ANK_R], q[gc.HIP_L], q[gc.ANK_L] = 0.1, -0.1, -0.1, 0.1
    sim.reset(q, np.zeros_like(q))
    q[gc.BY] -= sim.vertex_positions(q)[:, 1].min() + 5e-4
    sim.reset(q, np.zeros_like(q))
    contacts = np.ones(4)
    for _ in range(150):
        planned, real = _plan_and_step(w, gc.PH_PRESWING, 0, 0.05, contacts)
        contacts = (np.asarray(sim.last_impulses[0]) > 0).astype(float)
    assert contacts.sum() >= 1 and sim.q[gc.BY] > 0.8  # still standing (the load handed to the leading foot)
    for j in (gc.BX, gc.BY, gc.PEL):
        assert real[j] == pytest.approx(planned[j], abs=0.1 + 0.1 * abs(planned[j])), j


def test_the_package_gait_wbc_walks_the_default_patient_as_measured():
    """The whole-body controller's package gait (configs/gait/wbc.yaml, round 5) on the default
    patient, 10 s on the ideal kind: no fall, the joint curves a person's, even steps, a clear swing
    (docs/walking.md, "Round 5": the figures it meets and the ones it does not)."""
    from prosthesis_env.commands.walk import run_walk
    from prosthesis_env.resources import gait_config_path

    m, *_ = run_walk(10.0, prosthesis="ideal", config=gait_config_path("wbc"))
    assert not m["fell"]
    # the sound hip and knee against the adult curves (0.75 / 0.61 before round 5; 0.97 / 0.96 now)
    assert m["corr_hip_l"] >= 0.9 and m["corr_knee_l"] >= 0.9
    assert 55.0 <= m["knee_peak_flexion_deg_l"] <= 68.0
    # the sound knee lands near extension and yields (11.0° and 7.8° measured: the bands' edges)
    assert m["knee_at_contact_deg_l"] <= 12.0 and m["knee_loading_flexion_deg_l"] >= 5.0
    assert 14.0 <= m["double_support_pct"] <= 26.0
    assert abs(m["step_time_si"]) <= 0.05
    assert abs(m["step_length_si"]) <= 0.05  # 2.9 % measured (33 % before the stride-mean placement)
    # the lowest foot point clears 1 cm in mid-swing on both sides (the feet dragged before round 4)
    assert m["min_toe_clearance_m_l"] > 0.01 and m["min_toe_clearance_m_r"] > 0.01  # 1.1 / 1.5 cm measured
    # no flight; since round 6 the landing's dip is shallower (the 0.6-BW target is not met)
    assert m["min_total_vgrf_bw"] > 0.3
    assert m["loading_rate_bw_s_l"] < 45.0  # ~50 BW/s before round 6 (the target is 20)


def test_the_device_kinds_keep_their_joints_under_the_whole_body_controller():
    """On a device kind the controller plans with the device's knee and ankle as the device set them
    (passive): their inputs are left as they were, the patient's joints get explicit torques."""
    w = _walker()
    w.reset()
    sim = w.sim
    n = len(sim.q)
    model, pos, ang, tau, K, B, qref = _plan_inputs(w)
    K[gc.KNEE_R], B[gc.KNEE_R], qref[gc.KNEE_R], tau[gc.KNEE_R] = 3.0, 7.0, -0.1, 0.5  # a device's law
    K[gc.ANK_R], B[gc.ANK_R], qref[gc.ANK_R], tau[gc.ANK_R] = 40.0, 2.0, 0.0, 0.0
    before = [a[[gc.KNEE_R, gc.ANK_R]].copy() for a in (tau, K, B, qref)]
    passive = np.zeros(n, dtype=np.bool_)
    passive[gc.KNEE_R] = passive[gc.ANK_R] = True
    wbc_control(w.gp, w.cs.copy(), model, sim.q, sim.v, pos, ang, sim.center_of_mass()[0], 1.0, sim.h, tau, K, B,
                qref, passive)
    for a, b in zip((tau, K, B, qref), before):
        np.testing.assert_array_equal(a[[gc.KNEE_R, gc.ANK_R]], b)
    for j in (gc.HIP_R, gc.HIP_L, gc.KNEE_L, gc.ANK_L):
        assert K[j] == 0.0 and B[j] == 0.0 and np.isfinite(tau[j])


def test_the_convergence_script_compares_h_and_h_over_2():
    """scripts/convergence.py (docs/walking.md, its h/2 table): both walks, each figure, a verdict."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, str(root / "scripts" / "convergence.py"), "--patients", "75:1.75",
                          "--seconds", "2"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "h = 1 / 0.5 ms" in out.stdout
    assert out.stdout.count("| 75 kg / 1.75 m |") == 10  # fell and the nine figures
    assert "| 75 kg / 1.75 m | at_torque_limit_max_pct |" in out.stdout
    assert "at h/2" in out.stdout.splitlines()[-1]
    bad = subprocess.run([sys.executable, str(root / "scripts" / "convergence.py"), "--patients", "75"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode != 0 and "MASS_KG:HEIGHT_M" in bad.stderr


@pytest.mark.parametrize("kind", ["semi_active", "powered"])
def test_a_device_s_leg_starts_in_terminal_swing_its_foot_clear(kind):
    """On a device kind the walk starts later in the prosthetic swing (walker.initial_state): the knee
    near extension, the foot at least 1 cm clear (a toes-up or flexed start landed on a flexed knee
    the device cannot hold), the powered device's phase its late swing."""
    from prosthesis_env.devices.device_state import DEV_FSM_PHASE
    from prosthesis_env.devices.powered_knee_ankle import LATE_SWING
    from prosthesis_env.resources import gait_config_path

    w = Walker(WalkConfig.load(gait_config_path("wbc"), {"prosthesis.kind": kind}), max_seconds=1.0)
    w.reset()
    q = w.sim.q
    assert w.sim.vertex_positions(q)[:2, 1].min() >= 0.01
    assert -0.3 < q[gc.KNEE_R] < 0.0
    assert w.sim.vertex_positions(q)[2:, 1].min() == pytest.approx(1e-4)  # the sound foot on the ground
    if kind == "powered":
        assert w._dev[DEV_FSM_PHASE] == LATE_SWING


@pytest.mark.parametrize("ahead", [0.5, -0.5])
def test_a_knee_the_device_drives_swings_from_the_thigh(ahead):
    """A swing leg whose knee is the device's gets one task, its thigh's world angle on its path from
    the toe-off angle (gait/wbc.py, _thigh_swing): a path that started ``ahead`` of the thigh pulls
    it that way (the planned thigh acceleration has the path's sign), and no row asks for the
    ankle's path the hip alone cannot follow."""
    from prosthesis_env.resources import gait_config_path

    w = Walker(WalkConfig.load(gait_config_path("wbc"), {"prosthesis.kind": "semi_active"}), max_seconds=1.0)
    w.reset()
    sim = w.sim
    n = len(sim.q)
    model, pos, ang, tau, K, B, qref = _plan_inputs(w)
    cs = w.cs.copy()
    cs[gc.S_PHASE], cs[gc.S_STANCE], cs[gc.S_TSW] = gc.PH_SINGLE, 1, 0.005  # the path's start: its offset rules
    cs[gc.S_LIFT_THIGH] = sim.q[gc.PEL] + sim.q[gc.HIP_R] + ahead
    passive = np.zeros(n, dtype=np.bool_)
    passive[gc.KNEE_R] = passive[gc.ANK_R] = True
    z, Tm, tv, wt, nt, nz = wbc_control(w.gp, cs, model, sim.q, sim.v, pos, ang, sim.center_of_mass()[0], 1.2,
                                        sim.h, tau, K, B, qref, passive)
    rows = Tm[:nt, :n]
    thigh = [r for r in range(nt) if rows[r, gc.PEL] != 0.0 and rows[r, gc.HIP_R] != 0.0
             and np.count_nonzero(rows[r]) == 2]
    assert len(thigh) == 1
    assert np.sign(z[gc.PEL] + z[gc.HIP_R]) == np.sign(ahead)
    # no Cartesian row on the prosthetic ankle (it would load the prosthetic knee's coordinate)
    assert not any(rows[r, gc.KNEE_R] != 0.0 and rows[r, gc.HIP_R] != 0.0 for r in range(nt))


def test_the_mr_knee_s_first_swing_is_clear_and_lands_extended():
    """The semi-active patient's first prosthetic swing under the whole-body gait (docs/walking.md,
    "Round 7"): the foot off the ground for the whole swing, the MR knee flexing past 60° (the thigh
    pulled past the placement's line and braked, wbc_thigh_over) and back to extension before the
    touch that is its heel strike (wbc_land_ext: a flexed MR knee cannot take the load).  Measured:
    0.33 s in the air, a ~74° peak (the 50-70° band is not met), ~0° at the touch.  (Round 8: the walk
    goes on; the later swings scuff the toe in mid-swing, so the landing is the first touch after the
    first lift.  Round 9: the thigh raised to keep the toe clear (wbc_toe_clear) flexes the knee
    further, ~83° at its peak; no swing scuffs.)"""
    from prosthesis_env.commands.walk import run_walk
    from prosthesis_env.resources import gait_config_path

    m, w, *_ = run_walk(2.5, controller="fsm", prosthesis="semi_active", config=gait_config_path("wbc"))
    s = w.signals()
    on = s["grf_y_r"] > 0.0
    edges = np.flatnonzero(np.diff(on.astype(int)))
    lift = [e + 1 for e in edges if not on[e + 1]][0]
    land = [e + 1 for e in edges if on[e + 1] and e + 1 > lift][0]
    assert 0.25 < s["time"][land] - s["time"][lift] < 0.45
    knee = -np.degrees(s["knee_r"])
    assert 60.0 < knee[lift:land].max() < 90.0
    assert knee[land] < np.degrees(0.2)


@pytest.mark.parametrize("kind, floor_s", [("semi_active", 5.0), ("powered", 5.0)])
def test_the_default_patient_walks_past_its_first_steps_on_each_device(kind, floor_s):
    """Rounds 8-10 (docs/walking.md): under the wbc gait the default patient walks the whole 12 s on the MR
    knee and ~6.5 s on the powered kind (round 7: ~3 and ~2 s).  A guard against losing that, not a target:
    the issue's is 60 s with no fall (the score over patients is scripts/population.py's "seconds walked")."""
    from prosthesis_env.envs.walk_run import run_walk
    from prosthesis_env.resources import gait_config_path

    m = run_walk(12.0, controller="fsm" if kind == "semi_active" else "constant", prosthesis=kind,
                 config=gait_config_path("wbc"))[0]
    assert m["seconds"] >= floor_s
