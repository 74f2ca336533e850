"""The PyBullet backend against the in-house one: same model description, same numbers."""

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

p = pytest.importorskip("pybullet")

from prosthesis_env.commands.bench import bench_pybullet_stand  # noqa: E402
from prosthesis_env.gait.stand import StandingController  # noqa: E402
from prosthesis_env.model.biped import IDX, BipedConfig  # noqa: E402
from prosthesis_env.model.multibody import Body, ContactVertex, Joint, MultibodyModel  # noqa: E402
from prosthesis_env.physics.backend import PhysicsError, make_backend  # noqa: E402
from prosthesis_env.physics.lcp_backend import LcpBackend  # noqa: E402
from prosthesis_env.physics.pybullet_backend import (  # noqa: E402
    SLIDER_MASS,
    PyBulletBackend,
    bullet_model,
    model_to_urdf,
)

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def model():
    return BipedConfig().build()


@pytest.fixture(scope="module")
def pb(model):
    sim = PyBulletBackend(model)
    yield sim
    sim.close()


def random_states(seed=0, count=10, n=10):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.uniform(-0.6, 0.6, n)
        q[IDX["pylon"]] = rng.uniform(0.1, 0.15)
        q[IDX["base_y"]] = rng.uniform(0.8, 1.0)
        yield q, rng.normal(0.0, 1.0, n)


def rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


def without_limits(model):
    return dataclasses.replace(model, joints=tuple(dataclasses.replace(j, lower=None, upper=None)
                                                   for j in model.joints))


# ---- the model description, generated, never copied --------------------------------------
def test_urdf_generated_from_the_model_and_temp_file_removed(model, tmp_path, monkeypatch):
    text = model_to_urdf(model)
    for j in model.joints:
        assert f'name="{j.name}"' in text
    revolute = sum(j.kind == "revolute" for j in model.joints)
    assert text.count('<axis xyz="0 -1 0"/>') == revolute
    assert text.count("<sphere ") == len(model.vertices)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    sim = PyBulletBackend(model)
    try:
        assert list(tmp_path.iterdir()) == []  # written, loaded, deleted
        assert p.getNumJoints(sim.body, physicsClientId=sim._client) == model.ndof
        masses = [p.getDynamicsInfo(sim.body, i, physicsClientId=sim._client)[0] for i in range(model.ndof)]
        assert masses[:2] == [SLIDER_MASS, SLIDER_MASS]
        assert masses[2:] == [b.mass for b in model.bodies[2:]]
    finally:
        sim.close()


# ---- dynamics cross-check ------------------------------------------------------------------
def test_mass_matrix_and_bias_match_in_house(model, pb):
    """A from calculateMassMatrix, H from calculateInverseDynamics vs the in-house kernels."""
    lcp = LcpBackend(model)
    lcp_same = LcpBackend(bullet_model(model))  # with Bullet's 1e-6 kg sliders: exact
    worst_a = worst_h = exact = 0.0
    for q, v in random_states():
        A, H = pb.mass_matrix_and_bias(q, v)
        A0, H0 = lcp.mass_matrix_and_bias(q, v)
        A1, H1 = lcp_same.mass_matrix_and_bias(q, v)
        worst_a, worst_h = max(worst_a, rel(A, A0)), max(worst_h, rel(H, H0))
        exact = max(exact, rel(A, A1), rel(H, H1))
        # Bullet's own consistency: A e_i = ID(q, 0, e_i) - ID(q, 0, 0)
        g = np.array(p.calculateInverseDynamics(pb.body, q.tolist(), [0.0] * 10, [0.0] * 10,
                                                physicsClientId=pb._client))
        for i in (0, 2, 4, 9):
            e = np.zeros(10)
            e[i] = 1.0
            col = np.array(p.calculateInverseDynamics(pb.body, q.tolist(), [0.0] * 10, e.tolist(),
                                                      physicsClientId=pb._client)) - g
            assert np.allclose(col, A[:, i], rtol=0, atol=1e-12 * np.abs(A).max())
        assert np.allclose(pb.gravity_vector(q), lcp_same.gravity_vector(q), rtol=0, atol=1e-10)
    assert worst_a < 1e-6 and worst_h < 1e-6  # the sliders' 1e-6 kg is all that differs (~3e-8)
    assert exact < 1e-12


def test_pitch_sign_and_frames(model, pb):
    """CCW model angles are rotations about Bullet -Y: poses, vertices, Jacobians, com agree."""
    lcp = LcpBackend(bullet_model(model))
    q = np.zeros(10)
    q[IDX["base_y"]] = 1.0
    q[IDX["pylon"]] = 0.12
    q[IDX["pelvis"]] = 0.3  # trunk leans back: its centre of mass (above the hip) moves to -x
    pb.reset(q)
    assert pb.body_poses()[IDX["pelvis"], 2] == pytest.approx(0.3)
    st = p.getLinkState(pb.body, IDX["pelvis"], computeForwardKinematics=1, physicsClientId=pb._client)
    c = model.bodies[IDX["pelvis"]].com[1]  # above the hip
    assert st[0][0] == pytest.approx(-c * np.sin(0.3), abs=1e-12)  # world x < 0
    assert st[0][1] == 0.0  # nothing out of the plane
    assert st[1][1] < 0.0  # a positive rotation about Bullet -Y: quaternion y = -sin(0.15)
    for q, v in random_states(seed=1, count=5):
        assert np.allclose(pb.body_poses(q), lcp.body_poses(q), rtol=0, atol=1e-12)
        x1, jn1, jt1 = pb.vertex_jacobians(q)
        x0, jn0, jt0 = lcp.vertex_jacobians(q)
        assert np.allclose(x1, x0, atol=1e-12) and np.allclose(jn1, jn0, atol=1e-12)
        assert np.allclose(jt1, jt0, atol=1e-12)
        assert np.allclose(pb.center_of_mass(q), lcp.center_of_mass(q), atol=1e-12)
        assert np.allclose(pb.energy(q, v), lcp.energy(q, v), rtol=1e-12, atol=1e-9)


def test_flight_matches_in_house_step_by_step(model):
    """No contact: Bullet's semi-implicit Euler with the implicit impedance is the in-house step."""
    free = without_limits(model)
    pb = PyBulletBackend(free)
    lcp = LcpBackend(bullet_model(free))
    try:
        q = np.zeros(10)
        q[IDX["base_y"]] = 5.0
        q[IDX["pylon"]] = 0.12
        q[IDX["knee_r"]] = -0.3
        v = np.zeros(10)
        v[[0, 1, 2, 3, 4, 5, 7, 9]] = [1.0, 2.0, 0.8, -1.5, 0.3, 2.0, 1.2, -2.0]
        inputs = StandingController(lcp).inputs()
        for sim in (pb, lcp):
            sim.reset(q, v)
        for _ in range(4):
            for sim in (pb, lcp):
                sim.step(*inputs, nsteps=50)
            assert np.allclose(pb.q, lcp.q, rtol=0, atol=1e-11)
            assert np.allclose(pb.v, lcp.v, rtol=0, atol=1e-10)
    finally:
        pb.close()


def stand(sim, seconds=2.0, clearance=0.0):
    ctrl = StandingController(sim)
    sim.reset(*ctrl.initial_state(clearance))
    support, pen = [], 0.0
    chunks = int(round(seconds / 0.01))
    for i in range(chunks):
        info = sim.step(*ctrl.inputs(), nsteps=10)
        pen = max(pen, -float(sim.vertex_positions()[:, 1].min()))
        if i >= chunks // 2:
            support.append(info.normal_force.sum())
    return float(sim.q[IDX["base_y"]]), float(np.mean(support)), pen, info


def test_standing_settles_like_in_house(model, pb):
    weight = model.total_mass * model.gravity
    y_lcp, f_lcp, _, _ = stand(LcpBackend(model))
    y_pb, f_pb, pen, info = stand(pb)
    # both backends stand on the same compliant heel pads (Bullet's contact stiffness/damping)
    assert abs(y_pb - y_lcp) < 1e-4  # measured: 2.6e-5 m
    assert f_pb == pytest.approx(weight, rel=0.01) and f_lcp == pytest.approx(weight, rel=0.01)
    # the pads compress by about their static deflection (a quarter of the weight on each vertex)
    x_st = weight / 4 / model.vertices[0].stiffness
    assert 0.5 * x_st < pen < 3 * x_st
    assert np.all(info.normal_force > 0)  # heel and toe of both feet


def test_joint_limits_hold_under_torque_control(model, pb):
    """Bullet's limit row acts once a limit is crossed (not speculatively, as the in-house one):
    the overshoot is at most |v| h, then corrected at the limit ERP without rebound."""
    ctrl = StandingController(pb)
    q, v = ctrl.initial_state(0.3)
    v[IDX["knee_l"]], v[IDX["knee_r"]] = 3.0, 2.0  # into hyperextension, in flight
    pb.reset(q, v)
    tau = np.zeros(10)
    tau[IDX["knee_l"]] = 20.0  # and pushed there
    tau[IDX["pylon"]] = 400.0  # the spring pushed past its rest length
    upper = model.joints[IDX["pylon"]].upper
    knee, pylon, speed = [], [], 0.0
    for _ in range(100):
        speed = max(speed, abs(pb.v[IDX["knee_l"]]), abs(pb.v[IDX["knee_r"]]))
        pb.step(tau)
        knee.append(max(pb.q[IDX["knee_l"]], pb.q[IDX["knee_r"]]))
        pylon.append(pb.q[IDX["pylon"]])
        speed = max(speed, abs(pb.v[IDX["knee_l"]]), abs(pb.v[IDX["knee_r"]]))
    assert 0.0 < max(knee) <= speed * pb.h  # reached the limit, overshot by at most |v| h
    assert max(knee) < 1e-2 and knee[-1] < 1e-6  # back on the limit, held against the torque
    assert max(pylon) < upper + 1e-3 and pylon[-1] < upper + 1e-6
    assert min(knee[np.argmax(knee):]) > -1e-3  # no rebound


def test_sliding_block_friction():
    mu, v0 = 0.5, 2.0
    block = MultibodyModel(
        "block",
        bodies=(Body("sx", 0.0, (0, 0), 0.0), Body("sy", 0.0, (0, 0), 0.0), Body("block", 2.0, (0, 0), 0.02)),
        joints=(Joint("x", "prismatic", -1, axis=(1, 0)), Joint("y", "prismatic", 0, axis=(0, 1)),
                Joint("pitch", "revolute", 1)),
        vertices=(ContactVertex("a", 2, (-0.1, -0.05)), ContactVertex("b", 2, (0.1, -0.05))),
        mu=mu,
    )
    with PyBulletBackend(block) as sim:
        sim.reset([0.0, 0.05, 0.0], [v0, 0.0, 0.0])
        ratios = []
        for _ in range(1000):
            sim.step()
            pn, pt = sim.last_impulses
            if sim.v[0] > 1e-3:
                ratios.append(pt.sum() / (mu * pn.sum()))
        assert sim.q[0] == pytest.approx(v0**2 / (2 * mu * 9.81), rel=0.05)
        assert abs(sim.v[0]) < 1e-9
        assert np.allclose(ratios, -1.0, atol=1e-6)  # on the cone, opposing the motion


def test_implicit_impedance_stable_for_extreme_spring():
    for k, beta in ((1e6, 0.0), (1e4, 1e5)):
        model = BipedConfig.load(overrides={"prosthesis.stiffness_n_m": k, "prosthesis.damping_n_s_m": beta}).build()
        with PyBulletBackend(model) as sim:
            ctrl = StandingController(sim)
            sim.reset(*ctrl.initial_state(0.05))
            for _ in range(30):
                sim.step(*ctrl.inputs(), nsteps=10)
            assert np.all(np.isfinite(sim.q)) and np.abs(sim.v).max() < 5.0


def test_deterministic_and_divergence_reported(model):
    outs = []
    for _ in range(2):
        with PyBulletBackend(model) as sim:
            ctrl = StandingController(sim)
            sim.reset(*ctrl.initial_state(0.05))
            for _ in range(10):
                sim.step(*ctrl.inputs(), nsteps=10)
            outs.append(np.concatenate([sim.q, sim.v, *sim.last_impulses]))
    assert np.array_equal(outs[0], outs[1])
    tau = np.zeros(10)
    tau[IDX["hip_l"]] = np.inf
    with PyBulletBackend(without_limits(model)) as sim:
        with pytest.raises(PhysicsError) as err:
            sim.step(tau)
        assert err.value.status == "nonfinite"
    with PyBulletBackend(model, raise_on_failure=False) as sim:
        assert not sim.step(tau).ok
    with pytest.raises(ValueError, match="impedance"):
        PyBulletBackend(model, impedance="motor")
    # the explicit impedance with the standing gains diverges with the feet in the air: reported
    with PyBulletBackend(model, impedance="explicit") as sim:
        ctrl = StandingController(sim)
        sim.reset(*ctrl.initial_state(0.05))
        with pytest.raises(PhysicsError, match="nonfinite"):
            sim.step(*ctrl.inputs(), nsteps=100)


def test_make_backend_and_close(model):
    sim = make_backend("pybullet", model, h=2e-3)
    assert isinstance(sim, PyBulletBackend) and sim.h == 2e-3
    cid = sim._client
    assert p.getConnectionInfo(physicsClientId=cid)["isConnected"]
    sim.close()
    sim.close()  # idempotent
    assert not p.getConnectionInfo(physicsClientId=cid)["isConnected"]


def test_bench_function_reports_speed():
    res = bench_pybullet_stand(steps=200, repeats=1)
    assert set(res) >= {"steps_per_s", "us_per_step", "sim_s_per_wall_s"}
    assert res["steps_per_s"] > 0 and res["active_contacts"] == 4


# ---- command line and the missing extra -------------------------------------------------------
def _prosthesis_cmd():
    script = Path(sys.executable).with_name("prosthesis")
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from prosthesis_env.cli import main; sys.exit(main())"]


def test_cli_stand_pybullet_json():
    out = subprocess.run(_prosthesis_cmd() + ["stand", "--backend", "pybullet", "--json", "--seconds", "0.5"],
                         capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["backend"] == "pybullet" and res["physics_error"] is None
    assert res["support_over_weight"] == pytest.approx(1.0, rel=0.01)


def test_missing_pybullet_names_the_extra():
    code = (
        "import sys\n"
        "sys.modules['pybullet'] = None  # as if not installed\n"
        "from prosthesis_env.model.biped import BipedConfig\n"
        "from prosthesis_env.physics.backend import make_backend\n"
        "try:\n"
        "    make_backend('pybullet', BipedConfig().build())\n"
        "except ImportError as exc:\n"
        "    print(type(exc).__name__, exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO,
                         env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ImportError") and "prosthesis_env[pybullet]" in out.stdout
