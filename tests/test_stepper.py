"""The velocity–impulse LCP time-stepper: invariants, analytic references, determinism."""

import dataclasses

import numpy as np
import pytest

from prosthesis_env.gait.stand import StandingController
from prosthesis_env.model.biped import IDX, BipedConfig
from prosthesis_env.model.multibody import Body, ContactVertex, Joint, MultibodyModel
from prosthesis_env.physics.backend import PhysicsError, make_backend
from prosthesis_env.physics.lcp_backend import LcpBackend


def without_limits(model):
    joints = tuple(dataclasses.replace(j, lower=None, upper=None) for j in model.joints)
    return dataclasses.replace(model, joints=joints, passive=())


def flight_energy_drift(h, seconds=0.4):
    model = without_limits(BipedConfig().build())
    sim = LcpBackend(model, h=h)
    q = np.zeros(10)
    q[IDX["base_y"]] = 5.0
    q[IDX["pylon"]] = 0.12
    q[IDX["knee_r"]] = -0.3
    v = np.zeros(10)
    v[[IDX["pelvis"], IDX["hip_r"], IDX["knee_r"], IDX["hip_l"], IDX["ankle_l"], IDX["pylon"]]] = [
        0.8, -1.5, 2.0, 1.2, -2.0, 0.3]
    v[IDX["base_x"]] = 1.0
    v[IDX["base_y"]] = 2.0
    sim.reset(q, v)
    e0 = sum(sim.energy())
    worst = 0.0
    for _ in range(int(round(seconds / h))):
        info = sim.step()
        assert info.status == "solved" and info.steps == 1
        worst = max(worst, abs(sum(sim.energy()) - e0))
    return worst / e0


def test_free_flight_conserves_energy_first_order():
    errs = [flight_energy_drift(h) for h in (2e-3, 1e-3, 5e-4)]
    assert errs[-1] < 1e-3
    # at least first order: halving h at least ~halves the drift
    assert errs[1] < 0.6 * errs[0] and errs[2] < 0.6 * errs[1]


def sliding_block(mu=0.5, v0=2.0, h=1e-3):
    block = MultibodyModel(
        "block",
        bodies=(Body("sx", 0.0, (0, 0), 0.0), Body("sy", 0.0, (0, 0), 0.0), Body("block", 2.0, (0, 0), 0.02)),
        joints=(Joint("x", "prismatic", -1, axis=(1, 0)), Joint("y", "prismatic", 0, axis=(0, 1)),
                Joint("pitch", "revolute", 1)),
        vertices=(ContactVertex("a", 2, (-0.1, -0.05)), ContactVertex("b", 2, (0.1, -0.05))),
        mu=mu,
    )
    sim = LcpBackend(block, h=h)
    sim.reset([0.0, 0.05, 0.0], [v0, 0.0, 0.0])
    xs, on_cone = [], []
    for _ in range(int(1.0 / h)):
        sim.step()
        xs.append(sim.q[0])
        pn, pt = sim.last_impulses
        if sim.v[0] > 1e-3:
            on_cone.append(abs(pt.sum()) / (mu * pn.sum()))
    return np.array(xs), np.array(on_cone), sim


def test_sliding_block_decelerates_at_mu_g_and_stops_at_analytic_distance():
    mu, v0 = 0.5, 2.0
    xs, on_cone, sim = sliding_block(mu, v0)
    d_ref = v0**2 / (2 * mu * 9.81)
    assert xs[-1] == pytest.approx(d_ref, rel=0.05)
    assert abs(sim.v[0]) < 1e-9  # stopped and sticking
    assert np.allclose(on_cone, 1.0, atol=1e-6)  # sliding: the friction force sits on the cone
    # deceleration mu g while sliding
    v_mid = np.gradient(xs, 1e-3)[100:300]
    acc = np.gradient(v_mid, 1e-3)
    assert np.median(acc) == pytest.approx(-mu * 9.81, rel=0.02)


def standing_sim(**overrides):
    model = BipedConfig.load(overrides=overrides).build()
    sim = LcpBackend(model)
    ctrl = StandingController(sim)
    return model, sim, ctrl


@pytest.mark.parametrize("deflection", [0.0, 0.01])
def test_biped_dropped_from_5cm_settles_on_its_weight(deflection):
    """Rigid feet (deflection 0) and the default heel pad + shoe (1 cm under one body weight)."""
    model, sim, ctrl = standing_sim(**{"contact.deflection_m": deflection})
    q, v = ctrl.initial_state(0.05)
    sim.reset(q, v)
    tau, K, B, qref = ctrl.inputs()
    forces = []
    for i in range(200):  # 2 s
        info = sim.step(tau, K, B, qref, nsteps=10)
        assert np.all(np.isfinite(sim.q)) and np.all(np.isfinite(sim.v))
        if i >= 150:
            forces.append(info.normal_force.sum())
        assert info.fallbacks == 0
    weight = model.total_mass * model.gravity
    assert np.mean(forces) == pytest.approx(weight, rel=5e-3)
    res, pen, cone, _ = sim.stats
    if deflection == 0.0:
        assert pen < 1e-3  # rigid: penetration below 1 mm at every step
    else:
        # compliant: the pad compresses, never more than the undamped spring–mass bound of the
        # body (mass m on the four vertices in parallel, landing at v0 = sqrt(2 g 5 cm))
        k4 = 4 * model.vertices[0].stiffness
        m = model.total_mass
        x_st = m * model.gravity / k4
        x_max = x_st + np.sqrt(x_st**2 + 2 * model.gravity * 0.05 * m / k4)
        assert 0.5 * x_max < pen < x_max
        # at rest each vertex sits at its static Kelvin–Voigt deflection: its load over k
        pn, _ = sim.last_impulses
        gaps = sim.vertex_positions(sim.q)[:, 1]
        np.testing.assert_allclose(-gaps, pn / sim.h / model.vertices[0].stiffness, rtol=1e-2, atol=1e-5)
    assert cone < 1e-8  # |ft| <= mu fn at every step
    assert res < 1e-8  # complementarity residual (relative) at every step
    pn, _ = sim.last_impulses
    assert np.all(pn > 0)  # standing on heel and toe of both feet


def test_deterministic_bit_identical():
    outs = []
    for _ in range(2):
        model, sim, ctrl = standing_sim()
        q, v = ctrl.initial_state(0.05)
        sim.reset(q, v)
        tau, K, B, qref = ctrl.inputs()
        for _ in range(50):
            sim.step(tau, K, B, qref, nsteps=10)
        outs.append(np.concatenate([sim.q, sim.v, *sim.last_impulses]))
    assert np.array_equal(outs[0], outs[1])


def test_implicit_prosthesis_spring_stable_for_extreme_impedance():
    """The spring–damper is integrated implicitly: stiff k and huge β stay bounded at h = 1 ms."""
    for k, beta in ((1e6, 0.0), (1e4, 1e5), (2e5, 5e4)):
        model, sim, ctrl = standing_sim(**{"prosthesis.stiffness_n_m": k, "prosthesis.damping_n_s_m": beta})
        q, v = ctrl.initial_state(0.05)
        sim.reset(q, v)
        tau, K, B, qref = ctrl.inputs()
        for _ in range(50):
            sim.step(tau, K, B, qref, nsteps=10)
        assert np.all(np.isfinite(sim.q)) and abs(sim.v).max() < 5.0


def test_knee_limit_prevents_hyperextension():
    model, sim, ctrl = standing_sim()
    q, v = ctrl.initial_state(0.3)
    v[IDX["knee_l"]] = 3.0  # drive the knee into hyperextension in flight
    sim.reset(q, v)
    for _ in range(100):
        sim.step()
        assert sim.q[IDX["knee_l"]] <= 1e-3
        assert sim.q[IDX["knee_r"]] <= 1e-3


def test_explicit_position_update_option_runs_and_differs():
    model = BipedConfig().build()
    a = LcpBackend(model, position_update="explicit")
    b = LcpBackend(model)
    for sim in (a, b):
        ctrl = StandingController(sim)
        sim.reset(*ctrl.initial_state(0.02))
        sim.step(*ctrl.inputs(), nsteps=100)
    assert np.all(np.isfinite(a.q)) and not np.array_equal(a.q, b.q)
    with pytest.raises(ValueError, match="position_update"):
        LcpBackend(model, position_update="rk4")


def test_unknown_backend_and_bad_state():
    model = BipedConfig().build()
    with pytest.raises(ValueError, match="unknown backend"):
        make_backend("mujoco", model)
    sim = make_backend("lcp", model)
    with pytest.raises(ValueError, match="finite"):
        sim.reset(np.full(10, np.nan))


def test_divergence_is_reported_not_hidden():
    model = without_limits(BipedConfig().build())
    sim = LcpBackend(model)
    q = np.zeros(10)
    q[IDX["base_y"]] = 3.0
    sim.reset(q)
    tau = np.zeros(10)
    tau[IDX["hip_l"]] = np.inf
    with pytest.raises(PhysicsError) as err:
        sim.step(tau)
    assert err.value.status in ("nonfinite", "not_spd")
    quiet = LcpBackend(model, raise_on_failure=False)
    quiet.reset(q)
    info = quiet.step(tau)
    assert not info.ok
