"""The ground as a profile (model/terrain.py, issue 28): its specs, its geometry, and both backends
stepping on it against the analytic block on an incline."""

import math

import numpy as np
import pytest

from prosthesis_env.config import ConfigError
from prosthesis_env.model import terrain as tr
from prosthesis_env.model.multibody import Body, ContactVertex, Joint, MultibodyModel
from prosthesis_env.physics.dynamics import ground_contact
from prosthesis_env.physics.lcp_backend import LcpBackend

G = 9.81


def _height(terrain, x):
    """The ground's height at x as the kernels see it (dynamics.ground_height on the packed profile)."""
    from prosthesis_env.model.multibody import _ground_points
    from prosthesis_env.physics.dynamics import ground_height

    pts = _ground_points(terrain)
    return np.array([ground_height(pts[:, 0], pts[:, 1], float(xi)) for xi in np.atleast_1d(x)])


def _block(mu, terrain=None):
    """A 2-kg block on two corner vertices, 20 cm long, free in x, y and pitch."""
    return MultibodyModel(
        "block",
        bodies=(Body("sx", 0.0, (0, 0), 0.0), Body("sy", 0.0, (0, 0), 0.0), Body("block", 2.0, (0, 0), 0.02)),
        joints=(Joint("x", "prismatic", -1, axis=(1, 0)), Joint("y", "prismatic", 0, axis=(0, 1)),
                Joint("pitch", "revolute", 1)),
        vertices=(ContactVertex("a", 2, (-0.1, -0.05)), ContactVertex("b", 2, (0.1, -0.05))),
        mu=mu, terrain=terrain)


def _on_incline(grade_pct, x0=1.0):
    """A block's start resting on a grade: its pitch the slope's, its vertices on the surface."""
    th = math.atan(grade_pct / 100.0)
    y0 = x0 * math.tan(th) + 0.05 / math.cos(th)
    return np.array([x0, y0, th]), th


def _incline(grade_pct):
    return tr.Terrain(np.array([[0.0, 0.0], [1e3, 10.0 * grade_pct]]), f"ramp:{grade_pct}")


def test_specs_build_the_issues_courses():
    assert tr.parse(None).is_flat and tr.parse("flat").is_flat
    up = tr.parse("ramp:+5")
    assert _height(up, 2.0)[0] == 0.0 and _height(up, 3.0 + 10.0)[0] == pytest.approx(0.5)  # 3 m flat, then 5 %
    assert _height(tr.parse("ramp:-5"), 13.0)[0] == pytest.approx(-0.5)
    rough = tr.parse("rough:0.02")
    h = _height(rough, np.linspace(3.5, 20.0, 2000))
    assert np.abs(h).max() <= 0.02 + 1e-12 and np.ptp(h) > 0.02  # within ±2 cm, and uneven
    assert np.array_equal(rough.points, tr.parse("rough:0.02").points)  # seeded
    st = tr.parse("stairs:up")
    assert _height(st, 3.0 + 0.5 * tr.STAIR_TREAD_M)[0] == pytest.approx(tr.STAIR_RISE_M)
    top = tr.STAIR_COUNT * tr.STAIR_RISE_M
    assert _height(st, 3.0 + (tr.STAIR_COUNT - 0.5) * tr.STAIR_TREAD_M)[0] == pytest.approx(top)
    assert _height(tr.parse("stairs:down"), 3.1)[0] == pytest.approx(-tr.STAIR_RISE_M)
    a, b = tr.parse("course:1"), tr.parse("course:2")
    assert a.points.shape != b.points.shape or not np.array_equal(a.points, b.points)
    assert np.array_equal(a.points, tr.parse("course:1").points)


@pytest.mark.parametrize("spec, words", [
    ("ramp:steep", "not a number"), ("ramp:+50", "±30"), ("rough:-0.01", "[0, 0.1]"),
    ("stairs:sideways", "'up' or 'down'"), ("hills", "expected flat, ramp"), ("course:x", "not a number"),
])
def test_a_bad_spec_is_named(spec, words):
    with pytest.raises(ConfigError, match=None) as e:
        tr.parse(spec)
    assert words in str(e.value)


def test_a_profile_must_run_forward():
    with pytest.raises(ConfigError, match="non-decreasing"):
        tr.Terrain(np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.1]]))


def test_ground_contact_distance_and_normal():
    """Signed distance and outward normal: on a 10 % grade, at a stair's nose and against its riser."""
    ramp = np.array([[-1e4, 0.0], [0.0, 0.0], [1e4, 1e3]])
    th = math.atan(0.1)
    g, nx, ny = ground_contact(ramp[:, 0], ramp[:, 1], 2.0, 0.3)
    assert g == pytest.approx((0.3 - 0.2) * math.cos(th)) and (nx, ny) == pytest.approx((-math.sin(th), math.cos(th)))
    g, nx, ny = ground_contact(ramp[:, 0], ramp[:, 1], 2.0, 0.1)  # below the surface: negative
    assert g == pytest.approx(-0.1 * math.cos(th))
    step = np.array([[-1e4, 0.0], [1.0, 0.0], [1.0, 0.17], [1e4, 0.17]])  # a riser at x = 1 m
    g, nx, ny = ground_contact(step[:, 0], step[:, 1], 0.98, 0.1)  # a toe 2 cm before the riser
    assert g == pytest.approx(0.02) and (nx, ny) == pytest.approx((-1.0, 0.0))
    g, nx, ny = ground_contact(step[:, 0], step[:, 1], 0.97, 0.21)  # above and before the nose
    assert g == pytest.approx(0.05) and (nx, ny) == pytest.approx((-0.6, 0.8))
    assert ground_contact(np.zeros(0), np.zeros(0), 3.0, 0.25) == (0.25, 0.0, 1.0)


def test_a_flat_profile_steps_bit_for_bit_as_the_plane():
    """A terrain of flat segments gives the plane's every step (and no terrain is the plane itself)."""
    flat = tr.Terrain(np.array([[-5.0, 0.0], [0.0, 0.0], [5.0, 0.0]]))
    runs = []
    for terrain in (None, flat):
        sim = LcpBackend(_block(0.5, terrain))
        sim.reset([0.0, 0.06, 0.2], [1.0, 0.0, 0.0])
        for _ in range(400):
            sim.step()
        runs.append(np.concatenate([sim.q, sim.v]))
    np.testing.assert_allclose(runs[1], runs[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", ["lcp", "pybullet"])
def test_a_block_on_an_incline_holds_or_slides_as_coulomb_says(backend):
    """On a 30 % grade (16.7°): with μ = 0.5 > tan θ it stays; with μ = 0.2 it slides down the slope at
    g (sin θ − μ cos θ), its friction on the cone, on either backend."""
    grade = 30.0
    q0, th = _on_incline(grade)
    for mu in (0.5, 0.2):
        model = _block(mu, _incline(grade))
        if backend == "lcp":
            sim = LcpBackend(model)
        else:
            from prosthesis_env.physics.pybullet_backend import PyBulletBackend
            sim = PyBulletBackend(model)
        sim.reset(q0, np.zeros(3))
        xs = []
        for _ in range(400):
            sim.step()
            xs.append(sim.q[0])
        s = (np.array(xs) - q0[0]) / math.cos(th)  # distance along the slope, + up
        if mu > math.tan(th):
            assert abs(s[-1]) < 1e-4 and abs(sim.q[2] - th) < 1e-3
        else:
            t = np.arange(1, 401) * 1e-3
            a = np.polyfit(t[100:], s[100:], 2)[0] * 2
            assert a == pytest.approx(-G * (math.sin(th) - mu * math.cos(th)), rel=0.03)
            pn, pt = sim.last_impulses
            assert abs(pt.sum()) == pytest.approx(mu * pn.sum(), rel=1e-3)
        if backend != "lcp":
            sim.close()


def test_a_block_drops_onto_a_stair_tread():
    """Dropped above a step's tread it comes to rest on the tread, at the rise, not the floor below."""
    steps = tr._join([tr.flat(1.0), tr.stairs("up", count=2)], x0=-2.0)
    sim = LcpBackend(_block(0.8, steps))
    tread_x = -1.0 + 1.5 * tr.STAIR_TREAD_M  # the middle of the second tread
    sim.reset([tread_x, 2 * tr.STAIR_RISE_M + 0.1, 0.0], np.zeros(3))
    for _ in range(1500):
        sim.step()
    vy = sim.vertex_positions()[:, 1]
    np.testing.assert_allclose(vy, 2 * tr.STAIR_RISE_M, atol=2e-3)
    assert np.abs(sim.v).max() < 1e-3


def test_the_walk_takes_a_terrain_and_names_a_bad_one():
    """`prosthesis walk --terrain SPEC` is `biped.terrain`; `flat` is the default walk bit for bit, and a
    ramp leaves it unchanged on the flat lead-in and changes it once the patient reaches the grade (3 m)."""
    import argparse

    from prosthesis_env.commands.walk import _terrain
    from prosthesis_env.envs.walk_run import run_walk

    with pytest.raises(argparse.ArgumentTypeError, match="expected flat, ramp"):
        _terrain("hills")
    base = run_walk(3.5)[1].signals()
    same = run_walk(3.5, overrides={"biped.terrain": "flat"})[1].signals()
    up = run_walk(3.5, overrides={"biped.terrain": "ramp:+5"})[1].signals()
    assert all(np.array_equal(same[k], base[k]) for k in base)
    assert base["x"][-1] > 3.2  # the pelvis is past the grade's start at the end
    flat_part = base["x"] < 2.5  # every foot still on the lead-in
    assert all(np.array_equal(up[k][flat_part], base[k][flat_part]) for k in base)
    assert not np.array_equal(up["grf_y_l"], base["grf_y_l"])


@pytest.mark.parametrize("phase", ["single", "loading"])
def test_the_whole_body_plan_is_the_same_on_raised_ground(phase):
    """The wbc's references are over the ground (pelvis height, the swing's landing): the patient and a
    flat ground both raised by 0.2 m get the same torques as on the plane (a plan that held y = 0 would not)."""
    import dataclasses

    from prosthesis_env.gait import controller as gc
    from prosthesis_env.gait.walker import WalkConfig, Walker
    from prosthesis_env.gait.wbc import wbc_control
    from prosthesis_env.physics.dynamics import forward_kinematics
    from prosthesis_env.physics.stepper import model_views, pack_model

    w = Walker(WalkConfig.load(None, {"gait.similarity": 1, "gait.wbc": 1}), max_seconds=1.0)
    w.reset()
    sim, dy = w.sim, 0.2
    cs = w.cs.copy()
    cs[gc.S_PHASE] = gc.PH_SINGLE if phase == "single" else gc.PH_LOADING
    cs[gc.S_T] = 0.2 if phase == "single" else 0.01
    cs[gc.S_VC:gc.S_VC + 4] = (300.0, 300.0, 0.0, 0.0) if phase == "single" else (300.0, 300.0, 50.0, 0.0)
    raised = dataclasses.replace(sim.model, terrain=tr.Terrain(np.array([[-50.0, dy], [50.0, dy]])))
    taus = []
    for model, shift in ((sim.model, 0.0), (raised, dy)):
        views = model_views(*pack_model(model.arrays()))
        q = sim.q.copy()
        q[gc.BY] += shift
        c = cs.copy()
        c[gc.S_LIFT_Y] += shift  # the swing ankle's height at its toe-off, recorded over that ground
        n = len(q)
        pos, ang = np.zeros((n, 2)), np.zeros(n)
        forward_kinematics(views[0], views[1], views[2], views[3], q, pos, ang)
        zeros = np.zeros(n)
        K, B, qref = (a.copy() for a in sim.combine_passive(zeros, zeros, zeros))
        tau = np.zeros(n)
        wbc_control(w.gp, c, views, q, sim.v, pos, ang, sim.center_of_mass()[0], 1.2, sim.h, tau, K, B,
                    qref, np.zeros(n, dtype=np.bool_))
        taus.append(tau)
    assert np.abs(taus[0]).max() > 1.0  # a plan that acts
    np.testing.assert_allclose(taus[1], taus[0], rtol=1e-6, atol=1e-6)
