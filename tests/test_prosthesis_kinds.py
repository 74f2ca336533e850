"""The prosthesis kinds' laws: ``ideal`` (the gait controller drives the prosthetic knee and ankle,
the v0 / v1 envs' arrangement), ``powered`` (the device's own per-phase impedance controller,
devices/powered_knee_ankle.py) and ``semi_active`` (an MR knee that can only dissipate)."""

import math

import numpy as np
import pytest

from prosthesis_env.devices import powered_knee_ankle as pka
from prosthesis_env.devices.device_state import DEV_FSM_PHASE
from prosthesis_env.errors import ConfigError
from prosthesis_env.gait import controller as gc
from prosthesis_env.gait.walker import WalkConfig, Walker
from prosthesis_env.model.biped import IDX, BipedConfig

BW = 75.0 * 9.81


def _packed(**kw):
    return pka.ImpedanceFSM(fit_to_patient=False, **kw).vector(75.0, 1.75, BW)


def test_the_default_kind_is_the_ideal_arrangement():
    assert BipedConfig().prosthesis.kind == "ideal"
    w = Walker(WalkConfig())
    assert w.gp[gc.I_POWERED] == 0.0 and w.gp[gc.I_SEMI_ACTIVE] == 0.0


@pytest.mark.parametrize("phase", range(4))
def test_each_phase_writes_its_impedance_law(phase):
    fsm = pka.ImpedanceFSM(fit_to_patient=False)
    f = _packed()
    n = 10
    tau, K, B, qref = np.full(n, 9.0), np.zeros(n), np.zeros(n), np.zeros(n)
    knee, ankle = IDX["knee_r"], IDX["ankle_r"]
    pka.powered_joints(f, 0, float(phase), knee, ankle, tau, K, B, qref)
    assert (K[knee], B[knee]) == (fsm.knee_k[phase], fsm.knee_b[phase])
    assert qref[knee] == pytest.approx(-math.radians(fsm.knee_eq_deg[phase]))  # the model's knee: flexion -
    assert (K[ankle], B[ankle]) == (fsm.ankle_k[phase], fsm.ankle_b[phase])
    assert qref[ankle] == pytest.approx(math.radians(fsm.ankle_eq_deg[phase]))
    assert tau[knee] == tau[ankle] == 0.0 and tau[0] == 9.0  # no other joint touched
    # the law: tau = K (qref - q) - B qdot, for the joint at any state
    q, qd = -0.3, 1.2
    want = -fsm.knee_k[phase] * (q - (-math.radians(fsm.knee_eq_deg[phase]))) - fsm.knee_b[phase] * qd
    assert K[knee] * (qref[knee] - q) - B[knee] * qd == pytest.approx(want)


def test_the_phase_exits_on_load_and_angles():
    f, r = _packed(), math.radians
    ES, LS, ESW, LSW = range(4)
    step = pka.fsm_phase_step
    assert step(f, 0, ES, 0.30 * BW, r(5), 0.0, r(4)) == ES  # loaded, ankle not yet dorsiflexed 6 deg
    assert step(f, 0, ES, 0.30 * BW, r(5), 0.0, r(7)) == LS
    assert step(f, 0, LS, 0.20 * BW, r(5), 0.0, r(0)) == LS
    assert step(f, 0, LS, 0.10 * BW, r(5), 0.0, r(0)) == ESW  # unloaded: toe-off
    assert step(f, 0, ESW, 0.0, r(55), r(10), r(0)) == ESW  # still flexing fast
    assert step(f, 0, ESW, 0.0, r(55), r(1), r(0)) == LSW  # past 50 deg, the flexion turning
    assert step(f, 0, LSW, 0.0, r(40), -r(100), r(0)) == LSW
    assert step(f, 0, LSW, 0.0, r(25), -r(100), r(0)) == ES  # extended below 30 deg
    assert step(f, 0, LSW, 0.5 * BW, r(40), 0.0, r(0)) == ES  # loaded


def test_the_phases_hold_their_least_time_and_a_loaded_swing_is_stance():
    """Late stance is left no sooner than its least time (a heel that touches and bounces off stays in
    stance), and a foot loaded in early swing is back in early stance (its knee would fold under the load)."""
    f, r = _packed(), math.radians
    ES, LS, ESW, LSW = range(4)
    step = pka.fsm_phase_step
    t_ls = pka.ImpedanceFSM().min_time_s[LS]
    assert t_ls > 0.0
    assert step(f, 0, LS, 0.0, r(5), 0.0, r(0), 0.5 * t_ls) == LS  # unloaded, but too soon
    assert step(f, 0, LS, 0.0, r(5), 0.0, r(0), 1.5 * t_ls) == ESW
    assert step(f, 0, ESW, 0.5 * BW, r(20), r(100), r(0), 0.01, 1.0) == ES  # loaded in early swing
    assert step(f, 0, ESW, 0.3 * BW, r(20), r(100), r(0), 0.01) == ESW  # below load_stance_bw
    g = _packed(swing_load_to_stance=False, min_time_s=(0.0, 0.0, 0.0, 0.0))
    assert step(g, 0, ESW, 0.5 * BW, r(20), r(100), r(0), 0.01, 1.0) == ESW  # the OSL's table alone
    assert step(g, 0, LS, 0.0, r(5), 0.0, r(0), 0.001) == ESW
    # a swing's load exits need the load held load_hold_s (the distal mass loads the pylon in the air)
    hold = pka.ImpedanceFSM().load_hold_s
    assert hold > 0.0
    assert step(f, 0, LSW, 0.5 * BW, r(40), 0.0, r(0), 0.1, 0.5 * hold) == LSW
    assert step(f, 0, LSW, 0.5 * BW, r(40), 0.0, r(0), 0.1, hold) == ES
    assert step(f, 0, ESW, 0.5 * BW, r(20), r(100), r(0), 0.01, 0.5 * hold) == ESW


def test_the_device_is_fitted_to_its_patient_and_validated():
    fsm = pka.ImpedanceFSM()
    small, ref = fsm.vector(50.0, 1.50, 50 * 9.81), fsm.vector(75.0, 1.75, BW)
    i = pka.FSM_NAMES.index("knee_k_early_stance")
    assert small[i] / ref[i] == pytest.approx((50 / 75) * (1.50 / 1.75))
    assert ref[i] == pytest.approx(fsm.knee_k[0] * 75.0 / fsm.gains_mass_kg)  # the table is its 60-kg user's
    with pytest.raises(ConfigError, match="gains_mass_kg"):
        pka.ImpedanceFSM(gains_mass_kg=0.0)
    with pytest.raises(ConfigError, match="knee_k"):
        pka.ImpedanceFSM(knee_k=(1.0, 2.0, 3.0))
    with pytest.raises(ConfigError, match="ankle_b"):
        pka.ImpedanceFSM(ankle_b=(0.0, -1.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match="fsm.load_swing_bw"):
        WalkConfig.load(overrides={"biped.prosthesis.fsm.load_swing_bw": -0.1})


def test_a_powered_walker_runs_its_device_phases():
    """On kind powered the walker packs the fitted device, starts it in early swing (the walk starts
    with the prosthetic leg swinging) and its phases follow their order through the first stride
    (the patient does not walk on it yet: docs/walking.md, "The powered knee-ankle")."""
    w = Walker(WalkConfig.load(overrides={"biped.prosthesis.kind": "powered"}))
    assert w.gp[gc.I_POWERED] == 1.0
    f = w.gp[gc.I_FSM:gc.I_FSM + pka.NFSM]
    assert f[pka.FSM_NAMES.index("body_weight")] == pytest.approx(w.model.total_mass * 9.81)
    w.reset()
    assert w._dev[DEV_FSM_PHASE] == pka.EARLY_SWING
    order = [pka.EARLY_SWING]
    for _ in range(150):
        if not w.step():
            break
        ph = int(w._dev[DEV_FSM_PHASE])
        if ph != order[-1]:
            order.append(ph)
    assert order[:5] == [pka.EARLY_SWING, pka.LATE_SWING, pka.EARLY_STANCE, pka.LATE_STANCE, pka.EARLY_SWING]


def test_the_semi_active_knee_never_adds_energy():
    """The MR knee's damper only dissipates: over a walk, the knee's work is no more than what its
    extension-assist spring (conservative) can have stored (tests the device, not the gait)."""
    w = Walker(WalkConfig.load(overrides={"biped.prosthesis.kind": "semi_active"}))
    w.reset()
    w.run(8.0)
    s = w.signals(["tau_knee_r", "knee_r"])
    tau, q = s["tau_knee_r"], s["knee_r"]
    work = np.sum(0.5 * (tau[1:] + tau[:-1]) * np.diff(q))
    k_assist = w.knee_extension_assist
    stored = 0.5 * k_assist * (q.max() - q.min()) ** 2
    assert work <= stored + 1e-6, (work, stored)
    assert work < 0.0  # it dissipates over the walk
