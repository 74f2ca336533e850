"""Kinematics and dynamics of the planar tree against independent references."""

import numpy as np
import pytest

from prosthesis_env.model.biped import IDX, BipedConfig
from prosthesis_env.physics.lcp_backend import LcpBackend


@pytest.fixture(scope="module")
def backend():
    return LcpBackend(BipedConfig().build())


def random_state(rng, n=10):
    q = rng.uniform(-0.6, 0.6, n)
    q[IDX["pylon"]] = rng.uniform(0.1, 0.15)
    q[IDX["base_y"]] = rng.uniform(0.8, 1.0)
    v = rng.normal(0, 1.0, n)
    return q, v


def com_positions(b, q):
    """World centre of mass of every body (n, 2) and body angles, from the forward kinematics."""
    a = b.arrays
    pos, ang = b._fk(q)
    c, s = np.cos(ang), np.sin(ang)
    x = pos[:, 0] + c * a.com[:, 0] - s * a.com[:, 1]
    y = pos[:, 1] + s * a.com[:, 0] + c * a.com[:, 1]
    return np.column_stack([x, y]), ang


def fd_jacobians(b, q, eps=1e-6):
    n = q.size
    Jc = np.zeros((n, 2, n))
    Ja = np.zeros((n, n))
    for k in range(n):
        dq = np.zeros(n)
        dq[k] = eps
        cp, ap = com_positions(b, q + dq)
        cm, am = com_positions(b, q - dq)
        Jc[:, :, k] = (cp - cm) / (2 * eps)
        Ja[:, k] = (ap - am) / (2 * eps)
    return Jc, Ja


def test_forward_kinematics_standing_geometry(backend):
    cfg = BipedConfig()
    m = backend.model
    q = np.zeros(10)
    q[IDX["base_y"]] = 1.0
    q[IDX["pylon"]] = m.meta["q2_nominal_m"]
    vxy = backend.vertex_positions(q)
    leg = m.meta["leg_length_m"] + m.meta["foot_height_m"]
    # both legs equal at the nominal spring compression: all four soles at 1 - leg
    assert np.allclose(vxy[:, 1], 1.0 - leg, atol=1e-12)
    foot = cfg.patient.segments.foot_length * cfg.patient.height_m
    assert vxy[1, 0] - vxy[0, 0] == pytest.approx(foot)


def test_mass_matrix_spd_and_matches_kinetic_energy(backend):
    rng = np.random.default_rng(0)
    a = backend.arrays
    for _ in range(20):
        q, v = random_state(rng)
        A, _ = backend.mass_matrix_and_bias(q, v)
        assert np.allclose(A, A.T, atol=1e-12)
        assert np.linalg.eigvalsh(A).min() > 0
        # independent: T = 1/2 sum m |J_c v|^2 + I (J_a v)^2 with finite-difference Jacobians
        Jc, Ja = fd_jacobians(backend, q)
        A_ref = np.einsum("i,iak,ial->kl", a.mass, Jc, Jc) + np.einsum("i,ik,il->kl", a.inertia, Ja, Ja)
        assert np.allclose(A, A_ref, rtol=1e-7, atol=1e-7)


def test_bias_matches_lagrangian(backend):
    """H = Ȧ v − ∂T/∂q + ∂V/∂q from finite differences of A(q) and of the potential energy."""
    rng = np.random.default_rng(1)
    n, eps = 10, 1e-5
    for _ in range(10):
        q, v = random_state(rng)
        _, H = backend.mass_matrix_and_bias(q, v)
        dA = np.zeros((n, n, n))
        dV = np.zeros(n)
        for k in range(n):
            dq = np.zeros(n)
            dq[k] = eps
            Ap, _ = backend.mass_matrix_and_bias(q + dq, v)
            Am, _ = backend.mass_matrix_and_bias(q - dq, v)
            dA[k] = (Ap - Am) / (2 * eps)
            dV[k] = (backend.energy(q + dq, v)[1] - backend.energy(q - dq, v)[1]) / (2 * eps)
        Adot = np.einsum("kij,k->ij", dA, v)
        dTdq = 0.5 * np.einsum("i,kij,j->k", v, dA, v)
        H_ref = Adot @ v - dTdq + dV
        assert np.allclose(H, H_ref, rtol=1e-6, atol=1e-5 * (1 + np.abs(H_ref).max()))


def test_gravity_vector_is_potential_gradient(backend):
    q, _ = random_state(np.random.default_rng(2))
    G = backend.gravity_vector(q)
    # vertical base coordinate: gravity on the whole body
    assert G[IDX["base_y"]] == pytest.approx(backend.model.total_mass * 9.81)
    assert G[IDX["base_x"]] == pytest.approx(0.0, abs=1e-9)


def test_vertex_jacobians_match_finite_differences(backend):
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, _ = random_state(rng)
        vxy, Jn, Jt = backend.vertex_jacobians(q)
        eps = 1e-6
        for k in range(10):
            dq = np.zeros(10)
            dq[k] = eps
            d = (backend.vertex_positions(q + dq) - backend.vertex_positions(q - dq)) / (2 * eps)
            assert np.allclose(Jt[:, k], d[:, 0], atol=1e-8)
            assert np.allclose(Jn[:, k], d[:, 1], atol=1e-8)


def test_small_chain_against_closed_form():
    """A double pendulum (two revolute joints from the world) against its textbook equations."""
    from prosthesis_env.model.multibody import Body, Joint, MultibodyModel

    m1, m2, l1, I1, I2 = 1.3, 0.7, 0.5, 0.02, 0.01  # (the second link's length plays no part)
    c1, c2 = 0.2, 0.15
    model = MultibodyModel(
        "double_pendulum",
        bodies=(Body("a", m1, (0.0, -c1), I1), Body("b", m2, (0.0, -c2), I2)),
        joints=(Joint("j1", "revolute", -1), Joint("j2", "revolute", 0, (0.0, -l1))),
    )
    b = LcpBackend(model)
    q = np.array([0.3, -0.7])
    v = np.array([1.1, -0.4])
    A, H = b.mass_matrix_and_bias(q, v)
    cq = np.cos(q[1])
    a11 = I1 + I2 + m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cq)
    a12 = I2 + m2 * (c2**2 + l1 * c2 * cq)
    a22 = I2 + m2 * c2**2
    assert np.allclose(A, [[a11, a12], [a12, a22]], rtol=1e-12)
    hh = -m2 * l1 * c2 * np.sin(q[1])
    g = 9.81
    # angles from the downward vertical: V = -m g c cos(θ)
    G1 = (m1 * c1 + m2 * l1) * g * np.sin(q[0]) + m2 * c2 * g * np.sin(q[0] + q[1])
    G2 = m2 * c2 * g * np.sin(q[0] + q[1])
    H_ref = np.array([hh * (2 * v[0] * v[1] + v[1] ** 2) + G1, -hh * v[0] ** 2 + G2])
    assert np.allclose(H, H_ref, rtol=1e-12)
