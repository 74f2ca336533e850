"""The semi-active prosthesis (prosthesis.kind = semi_active): an MR-damper knee over a passive
foot (docs/physics.md), its finite-state knee controller, and the patient walking on it."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from prosthesis_env.commands.walk import run_walk
from prosthesis_env.config import ConfigError
from prosthesis_env.controllers.knee import FiniteStateKnee, make_knee_controller
from prosthesis_env.gait.walker import WalkConfig, Walker
from prosthesis_env.resources import default_walk_config_path

SEMI = {"prosthesis.kind": "semi_active"}


@pytest.fixture(scope="module")
def semi20():
    out, w, _, _ = run_walk(20.0, "fsm", prosthesis="semi_active")
    return out, w


def test_bad_prosthesis_config_is_refused():
    with pytest.raises(ConfigError, match="kind"):
        WalkConfig.load(default_walk_config_path(), {"prosthesis.kind": "hydraulic"})
    with pytest.raises(ConfigError, match="knee_damping_min"):
        WalkConfig.load(default_walk_config_path(), {**SEMI, "prosthesis.knee_damping_min": 50.0})
    with pytest.raises(ConfigError, match="foot_stiffness"):
        WalkConfig.load(default_walk_config_path(), {**SEMI, "prosthesis.foot_stiffness_n_m_rad_kg": -1.0})
    with pytest.raises(ConfigError, match="unknown knee controller"):
        make_knee_controller("pid", 700.0)


def test_ideal_default_has_no_semi_active_entries():
    w = Walker(WalkConfig.load(default_walk_config_path()), max_seconds=1)
    assert not w.semi_active
    from prosthesis_env.gait import controller as gc

    assert w.gp[gc.I_SEMI_ACTIVE] == 0.0 and w.gp[gc.I_FOOT_STIFFNESS] == 0.0


def test_patient_walks_on_the_semi_active_knee_with_the_fsm(semi20):
    out, _ = semi20
    assert out["prosthesis"] == "semi_active"
    assert not out["fell"] and out["physics_error"] is None and out["seconds"] == pytest.approx(20.0)
    assert 1.0 <= out["speed_m_s"] <= 1.3
    # the knee swings passively: it flexes 50-80 degrees in swing (people: ~60) and takes the stance
    assert 50.0 <= out["rom_knee_deg_r"] <= 80.0
    assert out["corr_knee_r"] >= 0.85


def _series(w):
    s = w.signals()
    h = w.h
    return s, h


def test_knee_damper_never_does_positive_work(semi20):
    """τ_damper·θ̇ ≤ 0 at every step: the knee torque less the (conservative) extension-assist
    spring; θ̇ from the semi-implicit stepper's own update (q_{n+1} = q_n + h v_{n+1})."""
    _, w = semi20
    s, h = _series(w)
    k_assist = w.knee_extension_assist  # the spring as fitted to the patient
    q = s["knee_r"]
    qd = np.diff(q) / h
    tau_d = s["tau_knee_r"][1:] - k_assist * (0.0 - q[1:])
    power = tau_d * qd
    assert power.max() <= 1e-6 * np.abs(power).max()
    assert power.min() < -1.0  # it does dissipate (the test can fail)


def test_passive_foot_and_knee_do_no_net_work_over_strides(semi20):
    _, w = semi20
    s, h = _series(w)
    ev = w.events()
    hs = ev[(ev[:, 1] == 0) & (ev[:, 2] == 0), 0]
    idx = np.searchsorted(s["time"], hs[hs > 3.0])
    assert len(idx) >= 10
    for joint in ("ankle_r", "knee_r"):
        dq = np.diff(s[joint], prepend=s[joint][0])
        work = np.cumsum(s[f"tau_{joint}"] * dq)
        per_stride = np.diff(work[idx])
        # the springs' stored energy differs a little between heel strikes; the damping dominates
        assert per_stride.max() <= 0.5, (joint, per_stride.max())
        assert per_stride.sum() < 0.0, joint


def test_knee_damping_follows_its_lag_and_range():
    cfg = WalkConfig.load(default_walk_config_path(), SEMI)
    w = Walker(cfg, max_seconds=1)
    w.reset()
    lo, hi = w.knee_damping_range
    w.step(knee_damping=5.0)
    assert w.knee_damping == pytest.approx(5.0)
    w.step(knee_damping=25.0)  # one 10 ms control period with the 10 ms lag
    tau = cfg.biped.prosthesis.knee_damper_tau_s
    assert w.knee_damping == pytest.approx(25.0 + (5.0 - 25.0) * math.exp(-cfg.control_dt / tau), rel=1e-9)
    for _ in range(20):
        w.step(knee_damping=1e6)
    assert w.knee_damping == pytest.approx(hi, rel=1e-6)  # clipped to the device's range
    with pytest.raises(ValueError, match="knee damping"):
        w.step(knee_damping=float("nan"))


def test_finite_state_knee_schedule():
    bw = 700.0
    c = FiniteStateKnee(bw)
    p = c.params
    base = {"prosthetic_contact": 0.0, "socket_force_n": 0.0, "knee_angle_rad": -1.0,
            "knee_velocity_rad_s": 3.0, "since_prosthetic_hs_s": 1.0}
    assert c({**base}) == p.swing_extension_damping
    assert c({**base, "knee_angle_rad": -0.1}) == p.terminal_damping  # near extension
    hs = {**base, "prosthetic_contact": 1.0, "since_prosthetic_hs_s": 0.01, "knee_angle_rad": -0.05,
          "knee_velocity_rad_s": -0.5}
    assert c({**hs, "socket_force_n": 0.5 * bw}) == p.stance_damping
    assert c({**hs, "socket_force_n": 1.1 * bw, "since_prosthetic_hs_s": 0.2}) == p.stance_damping
    # unloading in pre-swing releases the knee, and it stays released until a new loading
    assert c({**hs, "socket_force_n": 0.2 * bw, "since_prosthetic_hs_s": 0.5}) == p.swing_flexion_damping
    assert c({**hs, "socket_force_n": 0.3 * bw, "since_prosthetic_hs_s": 0.5}) == p.swing_flexion_damping
    assert c.state == "swing_flexion"
    # still on the ground, the knee turning to extend: released, not back in stance (no touchdown)
    ext = {**hs, "socket_force_n": 0.35 * bw, "since_prosthetic_hs_s": 0.6, "knee_velocity_rad_s": 0.5}
    assert c(ext) == p.terminal_damping  # the knee extending near its stop
    assert c(ext) == p.terminal_damping  # and not back in stance on the next period (it used to be)
    # off the ground and back on: a new stance
    c({**ext, "prosthetic_contact": 0.0, "socket_force_n": 0.0})
    assert c({**ext, "socket_force_n": 0.5 * bw, "since_prosthetic_hs_s": 0.01}) == p.stance_damping


def test_knee_settings_are_fitted_to_the_patient():
    """The fsm's damping levels scale as (m/75)(H/1.75)^1.5 and the extension-assist spring as
    (m/75)(H/1.75) (dynamic similarity, model.biped.knee_fit_factors): exactly the reference
    settings for the default patient, the same for everyone with fit_to_patient off."""
    from prosthesis_env.model.biped import knee_fit_factors

    assert knee_fit_factors(75.0, 1.75) == (1.0, 1.0)
    damp, spring = knee_fit_factors(100.0, 1.90)
    assert damp == pytest.approx((100 / 75) * (1.90 / 1.75) ** 1.5)
    assert spring == pytest.approx((100 / 75) * (1.90 / 1.75))
    ref = FiniteStateKnee(700.0)
    fitted = FiniteStateKnee(700.0, patient=(100.0, 1.90))
    same = make_knee_controller("fsm", 700.0, {"fit_to_patient": False}, patient=(100.0, 1.90))
    for s in FiniteStateKnee.STATES:
        assert ref.damping[s] == getattr(ref.params, f"{s}_damping")
        assert fitted.damping[s] == pytest.approx(damp * ref.damping[s])
        assert same.damping[s] == ref.damping[s]
    big = {**SEMI, "patient.mass_kg": 100.0, "patient.height_m": 1.90}
    w0 = Walker(WalkConfig.load(default_walk_config_path(), SEMI), max_seconds=1)
    w1 = Walker(WalkConfig.load(default_walk_config_path(), big), max_seconds=1)
    w2 = Walker(WalkConfig.load(default_walk_config_path(), {**big, "prosthesis.knee_fit_to_patient": False}),
                max_seconds=1)
    k = w0.config.biped.prosthesis.knee_extension_assist_n_m_rad
    assert w0.knee_extension_assist == k
    assert w1.knee_extension_assist == pytest.approx(spring * k)
    assert w2.knee_extension_assist == k


def test_walk_command_semi_active_json():
    r = subprocess.run([sys.executable, "-m", "prosthesis_env.cli", "walk", "--prosthesis", "semi_active",
                        "--controller", "fsm", "--seconds", "4", "--json"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["prosthesis"] == "semi_active" and not out["fell"]


def _shank_foot_pendulum(cfg):
    """The prosthetic shank and foot of the biped hanging from a fixed knee axis: the same bodies
    and joint offsets as the model description, the thigh held at a world angle (swing-like)."""
    from prosthesis_env.model.biped import IDX
    from prosthesis_env.model.multibody import Joint, MultibodyModel

    full = cfg.biped.build()
    shank, foot = full.bodies[IDX["knee_r"]], full.bodies[IDX["ankle_r"]]
    ankle = full.joints[IDX["ankle_r"]]
    joints = (Joint("knee", "revolute", -1, (0.0, 0.0)), Joint("ankle", "revolute", 0, ankle.origin))
    return MultibodyModel(name="shank_foot", bodies=(shank, foot), joints=joints, gravity=cfg.biped.gravity)


def _pendulum_reference(model, q0, t_end, b, k_assist, q_assist, k_foot, c_foot):
    """An independent integration (scipy LSODA, rtol 1e-9) of the same double pendulum from its
    Lagrangian, coordinates (shank world angle φ, ankle angle ψ): M(q) q'' = Q − Ṁ q' + ½ q'ᵀ ∂M/∂q q',
    M from the bodies' com Jacobians in closed form."""
    from scipy.integrate import solve_ivp

    (s, f), g = model.bodies, model.gravity
    a = np.array(model.joints[1].origin)
    c1, c2 = np.array(s.com), np.array(f.com)

    def rot(t, p):
        return np.array([np.cos(t) * p[0] - np.sin(t) * p[1], np.sin(t) * p[0] + np.cos(t) * p[1]])

    def perp(t, p):  # d rot(t, p) / dt
        return rot(t + 0.5 * np.pi, p)

    def mass_matrix(q):
        j1 = perp(q[0], c1)
        j2a, j2b = perp(q[0], a) + perp(q[0] + q[1], c2), perp(q[0] + q[1], c2)
        return np.array([
            [s.mass * j1 @ j1 + f.mass * j2a @ j2a + s.inertia + f.inertia, f.mass * j2a @ j2b + f.inertia],
            [f.mass * j2a @ j2b + f.inertia, f.mass * j2b @ j2b + f.inertia]])

    def potential_grad(q):
        dy1 = perp(q[0], c1)[1]
        dy2a, dy2b = (perp(q[0], a) + perp(q[0] + q[1], c2))[1], perp(q[0] + q[1], c2)[1]
        return np.array([g * (s.mass * dy1 + f.mass * dy2a) + k_assist * (q[0] - q_assist),
                         g * f.mass * dy2b + k_foot * q[1]])

    def rhs(_t, y):
        q, v = y[:2], y[2:]
        e = 1e-7  # M depends on ψ only
        dM = (mass_matrix(q + [0.0, e]) - mass_matrix(q - [0.0, e])) / (2 * e)
        dTdq = np.array([0.0, 0.5 * v @ dM @ v])
        Q = -potential_grad(q) + np.array([-b * v[0], -c_foot * v[1]])
        return np.concatenate([v, np.linalg.solve(mass_matrix(q), Q - dM * v[1] @ v + dTdq)])

    ts = np.arange(0.0, t_end + 1e-12, 1e-3)
    sol = solve_ivp(rhs, (0.0, t_end), np.concatenate([q0, [0.0, 0.0]]), t_eval=ts, rtol=1e-9, atol=1e-11,
                    method="LSODA")
    return sol.t, sol.y[0]


@pytest.mark.parametrize("b", [1.5, 8.0])
def test_knee_swing_with_fixed_damping_follows_a_passive_double_pendulum(b):
    """The semi-active knee's joint inputs (semi_active_joints: the damper b, the extension-assist
    spring, the passive foot) on the stepper swing the shank and foot like a passive double
    pendulum integrated independently; first order in h."""
    from prosthesis_env.gait import controller as gc
    from prosthesis_env.physics.lcp_backend import LcpBackend

    cfg = WalkConfig.load(default_walk_config_path(), SEMI)
    w = Walker(cfg, max_seconds=0.1)
    model = _shank_foot_pendulum(cfg)
    thigh = 0.6  # the thigh's world angle (flexed forward, as in swing): the shank hangs at knee -0.6
    q0_knee, t_end = -1.3, 0.6
    n = 10
    tau, K, B, qref = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    gc.semi_active_joints(w.gp, np.zeros(n), b, tau, K, B, qref)
    kn, ak = gc.KNEE_R, gc.ANK_R
    assert tau[kn] == 0.0 and tau[ak] == 0.0 and B[kn] == b and qref[ak] == 0.0
    t_ref, knee_ref = _pendulum_reference(model, np.array([thigh + q0_knee, 0.0]), t_end, b, K[kn],
                                          thigh + qref[kn], K[ak], B[ak])
    errors = []
    for h in (1e-3, 5e-4):
        sim = LcpBackend(model, h=h)
        sim.reset(np.array([thigh + q0_knee, 0.0]))
        Kc, Bc, rc = np.array([K[kn], K[ak]]), np.array([B[kn], B[ak]]), np.array([thigh + qref[kn], qref[ak]])
        every = int(round(1e-3 / h))
        knee = [sim.q[0]]
        for _ in range(int(round(t_end / h))):
            sim.step(np.zeros(2), Kc, Bc, rc)
            if len(knee) * every <= round(sim.time / h):
                knee.append(sim.q[0])
        knee = np.array(knee[:len(t_ref)])
        errors.append(np.abs(knee - knee_ref[:len(knee)]).max())
    assert np.ptp(knee_ref) > 0.3  # it does swing
    assert errors[0] < 0.01, errors  # 2.6e-3 rad (b = 1.5) and 3.7e-4 (b = 8) measured at 1 ms
    assert errors[1] < 0.6 * errors[0], errors  # converging at first order
