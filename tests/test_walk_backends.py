"""The same gait controller on both backends: the in-house LCP loop and PyBullet; and
``ProsthesisWalk-v1`` on each."""

import copy
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from _helpers import same as _same

pytest.importorskip("pybullet")

import prosthesis_env  # noqa: E402, F401  (registers the ids)
from prosthesis_env.envs.walk_env import GAIT_METRIC_KEYS, REWARD_KEYS, ProsthesisWalkEnv  # noqa: E402
from prosthesis_env.gait.controller import S_FELL  # noqa: E402
from prosthesis_env.gait.metrics import gait_metrics  # noqa: E402
from prosthesis_env.gait.walk_batch import WalkerBatch  # noqa: E402
from prosthesis_env.gait.walk_kernel import NSIG  # noqa: E402
from prosthesis_env.gait.walker import WalkConfig, Walker  # noqa: E402
from prosthesis_env.gait.walker_pybullet import PyBulletWalker, make_walker  # noqa: E402
from prosthesis_env.physics.backend import PhysicsError  # noqa: E402
from prosthesis_env.physics.stepper import C_STEPS  # noqa: E402
from prosthesis_env.resources import default_walk_config_path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SECONDS = 20.0
T_START = 5.0
ENV_ID = "prosthesis_env:ProsthesisWalk-v1"


@pytest.fixture(scope="module")
def cfg():
    return WalkConfig.load(default_walk_config_path())


@pytest.fixture(scope="module")
def walks(cfg):
    """20 s on each backend from the same start; (walker, metrics) per backend."""
    out = {}
    for backend in ("lcp", "pybullet"):
        w = make_walker(cfg, backend, max_seconds=SECONDS + 1.0)
        w.reset()
        w.run(SECONDS)
        m = gait_metrics(w.signals(), w.events(), cfg.biped.patient.mass_kg, t_start=T_START)
        out[backend] = (w, m)
    yield out
    out["pybullet"][0].close()


def test_make_walker_backends(cfg):
    assert type(make_walker(cfg, max_seconds=1.0)) is Walker
    w = make_walker(cfg, "pybullet", max_seconds=1.0)
    try:
        assert isinstance(w, PyBulletWalker) and isinstance(w, Walker)
    finally:
        w.close()
    with pytest.raises(ValueError, match="lcp.*pybullet"):
        make_walker(cfg, "mujoco")


def test_same_controller_walks_20s_on_both_backends(walks):
    for backend, (w, m) in walks.items():
        assert not w.fell, backend
        assert w.time == pytest.approx(SECONDS), backend
        assert m["strides"] >= 8, backend
    ml, mb = walks["lcp"][1], walks["pybullet"][1]
    for key in ("speed_m_s", "step_length_m", "cadence_steps_min"):
        assert mb[key] == pytest.approx(ml[key], rel=0.10), key


def test_pybullet_walk_respects_torque_limits_and_keeps_the_kinematic_model(walks, cfg):
    w, _ = walks["pybullet"]
    g, mass = cfg.gait, cfg.biped.patient.mass_kg
    sig = w.signals()
    lim = {"hip": g.hip_torque_limit, "knee": g.knee_torque_limit, "ankle": g.ankle_torque_limit}
    for j in ("hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l"):
        # the recorded torques are the ones Bullet applied
        assert np.abs(sig[f"tau_{j}"]).max() <= lim[j[:-2]] * mass * (1 + 1e-9), j
    # the in-house backend carries Bullet's state: observation() and the recorded signals agree
    np.testing.assert_array_equal(w.sim.q, w.bullet.q)
    np.testing.assert_array_equal(w.sim.v, w.bullet.v)
    assert w.bullet.time == pytest.approx(w.time)
    obs = w.observation()
    assert obs["speed_m_s"] == pytest.approx(sig["com_vx"][-1])
    assert w.counts[C_STEPS] == round(SECONDS / cfg.h)


def test_both_walkers_offer_the_same_interface(walks):
    """What the envs read, by name, on either walker (no private attributes)."""
    for backend, (w, _) in walks.items():
        assert w.backend == backend and not w.closed
        assert w.last_signals.shape == (w.substeps, NSIG) and w.last_sig is w.last_signals
        assert w.n_events == len(w.events()) > 20
        np.testing.assert_array_equal(w.events_array[: w.n_events], w.events())
        pn, pt = w.contact_impulses
        assert pn.shape == pt.shape == (len(w.model.vertices),) and pn.sum() > 0.0
        assert w.device_started and w.device_state == (w.k_design, w.beta_design)


def test_pybullet_walker_pickles_and_walks_on_bit_for_bit(cfg):
    a = make_walker(cfg, "pybullet", max_seconds=4.0)
    a.reset(rng=np.random.default_rng(3), angle_noise=0.01, speed_noise=0.02)
    a.run(1.23)  # mid-stride, feet on the ground
    b = pickle.loads(pickle.dumps(a))
    c = copy.deepcopy(a)
    try:
        assert isinstance(b, PyBulletWalker) and b.bullet._client != a.bullet._client
        for w in (b, c):
            np.testing.assert_array_equal(w.bullet.q, a.bullet.q)
            assert w.time == a.time and w.n_events == a.n_events
        for _ in range(150):
            assert a.step() and b.step() and c.step()
        for w in (b, c):
            np.testing.assert_array_equal(w.bullet.q, a.bullet.q)
            np.testing.assert_array_equal(w.bullet.v, a.bullet.v)
            np.testing.assert_array_equal(w.signals()["acc_axial"], a.signals()["acc_axial"])
            np.testing.assert_array_equal(w.events(), a.events())
    finally:
        for w in (a, b, c):
            w.close()
    assert a.closed and b.closed
    with pytest.raises(RuntimeError, match="closed"):
        a.step()


def test_cli_walk_pybullet_json():
    cmd = [sys.executable, "-c", "import sys; from prosthesis_env.cli import main; sys.exit(main())",
           "walk", "--backend", "pybullet", "--seconds", "1", "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    # pybullet's C library may print its build time on stdout too
    res, _ = json.JSONDecoder().raw_decode(out.stdout[out.stdout.index("{"):])
    assert res["backend"] == "pybullet" and not res["fell"] and res["physics_error"] is None
    assert res["seconds"] == pytest.approx(1.0)


def test_cli_walk_pybullet_series(tmp_path):
    from prosthesis_env.gait.series import SERIES_COLUMNS

    csv = tmp_path / "pb.csv"
    cmd = [sys.executable, "-c", "import sys; from prosthesis_env.cli import main; sys.exit(main())",
           "walk", "--backend", "pybullet", "--seconds", "0.5", "--series", str(csv)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    with open(csv) as fh:
        assert fh.readline().strip().split(",")[: len(SERIES_COLUMNS)] == list(SERIES_COLUMNS)
        assert sum(1 for _ in fh) == 500


def test_missing_pybullet_names_the_extra():
    code = (
        "import sys\n"
        "sys.modules['pybullet'] = None  # as if not installed\n"
        "from prosthesis_env.gait.walker_pybullet import make_walker\n"
        "make_walker(None, 'lcp', max_seconds=1.0)  # the in-house walker needs no pybullet\n"
        "try:\n"
        "    make_walker(None, 'pybullet', max_seconds=1.0)\n"
        "except ImportError as exc:\n"
        "    print(type(exc).__name__, exc)\n"
        "from prosthesis_env.envs.walk_env import ProsthesisWalkEnv\n"
        "ProsthesisWalkEnv()  # the in-house env needs no pybullet\n"
        "try:\n"
        "    ProsthesisWalkEnv(backend='pybullet')  # refused at construction, not at reset\n"
        "except ImportError as exc:\n"
        "    print(type(exc).__name__, exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO,
                         env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 2, out.stdout
    for line in lines:
        assert line.startswith("ImportError") and "pip install 'prosthesis_env[pybullet]'" in line


# ---- ProsthesisWalk-v1 on pybullet ----------------------------------------------------------------


def _design(env) -> np.ndarray:
    u = env.unwrapped
    return u.impedance_to_action(u.k_design, u.beta_design)


def _random_actions(n, dim, seed):
    return np.random.default_rng(seed).uniform(-1, 1, size=(n, dim)).astype(np.float32)


@pytest.fixture(scope="module")
def env_walks():
    """The registered env, 2000 steps (its 20 s) of the design impedance from seed 0, on each
    backend: (last info, steps, whether it fell)."""
    out = {}
    for backend in ("lcp", "pybullet"):
        env = gym.make(ENV_ID, backend=backend)
        env.reset(seed=0)
        a = _design(env)
        steps, fell = 0, False
        while True:
            _, _, term, trunc, info = env.step(a)
            steps += 1
            fell |= bool(info["fell"])
            if term or trunc:
                break
        out[backend] = (info, steps, fell)
        env.close()
    return out


def test_env_makes_on_pybullet():
    env = gym.make(ENV_ID, backend="pybullet")
    ref = gym.make(ENV_ID)
    try:
        assert env.observation_space == ref.observation_space and env.action_space == ref.action_space
        obs, info = env.reset(seed=0)
        assert isinstance(env.unwrapped.walker, PyBulletWalker) and env.unwrapped.backend == "pybullet"
        assert env.observation_space.contains(obs)
        assert info.keys() == ref.reset(seed=0)[1].keys()
    finally:
        env.close()
        ref.close()
    assert env.unwrapped.walker.closed  # close() released the Bullet client


def test_env_walks_20s_on_pybullet_at_the_lcp_speed(env_walks):
    for backend, (info, steps, fell) in env_walks.items():
        assert steps == 2000 and not fell, backend
        m = info["gait_metrics"]
        assert set(GAIT_METRIC_KEYS) <= set(m) and m["fell"] is False, backend
        assert m["seconds"] == pytest.approx(SECONDS), backend
    v_lcp = env_walks["lcp"][0]["gait_metrics"]["speed_m_s"]
    v_pb = env_walks["pybullet"][0]["gait_metrics"]["speed_m_s"]
    assert v_pb == pytest.approx(v_lcp, rel=0.10)


# check_env (Gymnasium's and SB3's) on pybullet: tests/test_walk_env.py, parametrised over the backend


def test_pybullet_reward_is_the_sum_of_its_terms():
    # the registered task's comfort threshold (0.5 g; the class's 1.5 g): Bullet's stump peaks are
    # lower than the in-house stepper's, and at 1.5 g the term stayed 0 over 500 steps on the v1 gait
    env = ProsthesisWalkEnv(backend="pybullet", action_mode="both", comfort_decel_g=0.5)
    env.reset(seed=3)
    seen, heel_strikes = set(), 0
    for a in _random_actions(250, 2, seed=3):
        obs, r, term, trunc, info = env.step(a)
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert tuple(terms) == REWARD_KEYS
        assert r == pytest.approx(sum(terms.values()), abs=1e-12)
        assert env.observation_space.contains(obs) and not trunc
        seen |= {k for k, v in terms.items() if v != 0.0}
        heel_strikes += info["heel_strike"] is not None
        if term:
            break
    env.close()
    assert {"reward_alive", "reward_speed", "reward_impedance_rate", "reward_deceleration"} <= seen
    assert heel_strikes >= 2


def test_pybullet_deceleration_term_reads_the_walkers_signals_and_events():
    from prosthesis_env.envs.walk_env import stump_window_mask

    env = ProsthesisWalkEnv(backend="pybullet", comfort_decel_g=-100.0)
    env.reset(seed=1)
    inside = 0
    for _ in range(120):
        _, _, term, _, info = env.step(_design(env))
        w = env.walker
        sig, ev = w.last_signals, w.events()
        touches = ev[(ev[:, 1] == 0) & (ev[:, 2] == 0), 0]
        mask = stump_window_mask(sig[:, 0], touches)
        expected = -float(np.sum(((sig[:, 1] / 9.81 + 100.0) * mask) ** 2)) / len(sig)
        assert info["reward_deceleration"] == pytest.approx(expected, rel=1e-12, abs=0.0)
        inside += bool(mask.any())
        assert not term
    env.close()
    assert inside >= 10


def _rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for a in actions:
        obs, r, term, _, _ = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term:
            break
    return np.array(out), np.array(rewards)


def test_pybullet_same_seed_same_trajectory():
    e1, e2 = ProsthesisWalkEnv(backend="pybullet"), ProsthesisWalkEnv(backend="pybullet")
    acts = _random_actions(150, 1, seed=1)
    o1, r1 = _rollout(e1, 11, acts)
    o2, r2 = _rollout(e2, 11, acts)
    assert len(r1) == 150 and np.array_equal(o1, o2) and np.array_equal(r1, r2)
    o3, r3 = _rollout(e1, 11, acts)  # the same env again, its walker reused
    assert np.array_equal(o1, o3) and np.array_equal(r1, r3)
    assert not np.array_equal(o1[0], e2.reset(seed=12)[0])
    e1.close()
    e2.close()


def test_pybullet_env_pickles_mid_episode():
    env = ProsthesisWalkEnv(backend="pybullet", action_mode="both")
    acts = _random_actions(160, 2, seed=2)
    env.reset(seed=5)
    for a in acts[:60]:
        env.step(a)
    clones = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    for a in acts[60:]:
        s1 = env.step(a)
        for c in clones:
            s2 = c.step(a)
            assert np.array_equal(s1[0], s2[0]) and s1[1:4] == s2[1:4]
            assert _same(s1[4]["gait_metrics"], s2[4]["gait_metrics"]) and s1[4]["time_s"] == s2[4]["time_s"]
        if s1[2]:
            break
    for c in clones:
        assert _same(env.gait_metrics(), c.gait_metrics())
        assert c.walker.bullet._client != env.walker.bullet._client
        c.close()
    # a made (wrapped) env pickles too
    made = gym.make(ENV_ID, backend="pybullet")
    made.reset(seed=0)
    made.step(_design(made))
    again = pickle.loads(pickle.dumps(made))
    assert np.array_equal(made.step(_design(made))[0], again.step(_design(again))[0])
    for e in (env, made, again):
        e.close()


def test_pybullet_randomize_every_key():
    rnd = {"mass_kg": [60, 100], "height_m": [1.7, 1.9], "friction": [0.6, 1.0], "beta_scale": [0.8, 1.2],
           "tau_s": [0.01, 0.03]}
    env = gym.make(ENV_ID, backend="pybullet", randomize=rnd)
    u = env.unwrapped
    import pybullet as p

    walkers = []
    for seed in (0, 1):
        _, info = env.reset(seed=seed)
        w = u.walker
        walkers.append(w)
        assert {f"randomized_{k}" for k in rnd} <= set(info)
        assert info["patient_mass_kg"] == pytest.approx(info["randomized_mass_kg"])
        assert w.config.biped.patient.height_m == pytest.approx(info["randomized_height_m"])
        # the Bullet world is the new patient's: ground friction, masses
        ground_mu = p.getDynamicsInfo(w.bullet.ground, -1, physicsClientId=w.bullet._client)[1]
        assert ground_mu == pytest.approx(info["randomized_friction"])
        assert w.bullet.link_mass.sum() == pytest.approx(w.model.total_mass, rel=1e-6)
        assert info["damper_tau_s"] == pytest.approx(info["randomized_tau_s"])
        for _ in range(100):
            *_, term, _, step_info = env.step(_design(env))
            assert not term
        assert step_info["speed_m_s"] > 0.5
    assert walkers[0] is not walkers[1] and walkers[0].closed  # the old patient's world was released
    env.close()


def test_pybullet_fall_and_physics_error_terminate(monkeypatch):
    env = ProsthesisWalkEnv(backend="pybullet")
    env.reset(seed=0)
    env.walker.cs[S_FELL] = 1.0
    _, r, term, trunc, info = env.step(_design(env))
    assert term and not trunc and info["fell"] is np.True_ and info["physics_error"] is None
    assert info["reward_failure"] == -env.failure_penalty and info["gait_metrics"]["fell"] is True
    obs0, _ = env.reset(seed=0)
    bl = env.walker.bullet
    step, calls = bl.step, []

    def fail_third(*args, **kwargs):  # Bullet diverges in the period's third sub-step
        calls.append(1)
        if len(calls) == 3:
            raise PhysicsError("physics step failed", "nonfinite", bl.time)
        return step(*args, **kwargs)

    monkeypatch.setattr(bl, "step", fail_third)
    obs, r, term, trunc, info = env.step(_design(env))
    assert term and "walking step failed at t = 0.002 s: nonfinite" in info["physics_error"]
    assert info["time_s"] == pytest.approx(0.002) and len(env.walker.last_signals) == 2  # booked as on lcp
    assert np.array_equal(obs, obs0) and r == pytest.approx(sum(info[k] for k in REWARD_KEYS))
    env.close()


def test_pybullet_rgb_array_frames():
    env = ProsthesisWalkEnv(backend="pybullet", render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    for _ in range(8):
        env.step(_design(env))
    f1 = env.render()
    assert f0.shape == f1.shape == (300, 400, 3) and f0.dtype == np.uint8 and not np.array_equal(f0, f1)
    assert np.all(f1 == (214, 39, 40), axis=-1).sum() > 50  # the prosthesis is drawn
    env.close()


def test_close_releases_bullet_and_a_reset_rebuilds():
    env = ProsthesisWalkEnv(backend="pybullet")
    env.reset(seed=0)
    for _ in range(20):
        env.step(_design(env))
    w = env.walker
    env.close()
    env.close()  # twice is allowed
    assert w.closed and env.gait_metrics()["seconds"] == pytest.approx(0.2)
    env.reset(seed=0)
    assert env.walker is not w and not env.walker.closed
    env.step(_design(env))
    env.close()


def test_bad_backend_refused():
    for bad in ("mujoco", "bullet", ""):
        with pytest.raises(ValueError, match="backend.*choose one of.*lcp.*pybullet"):
            ProsthesisWalkEnv(backend=bad)
        with pytest.raises(ValueError, match="backend"):
            gym.make(ENV_ID, backend=bad)


def test_knee_env_refuses_pybullet():
    with pytest.raises(NotImplementedError, match="ProsthesisKnee: .*pybullet.*lcp"):
        gym.make("prosthesis_env:ProsthesisKnee-v0", backend="pybullet")


def test_batched_vector_env_refuses_pybullet(cfg):
    with pytest.raises(ValueError, match="backend='pybullet'.*lcp.*vectorization_mode=\"sync\".*\"async\""):
        gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", backend="pybullet")
    w = make_walker(cfg, "pybullet", max_seconds=1.0)
    with pytest.raises(ValueError, match="pybullet"):
        WalkerBatch(2).bind(0, w)
    w.close()


def test_pybullet_env_factories_in_sync_async_and_subproc_vector_envs():
    """AsyncVectorEnv and SB3's SubprocVecEnv get env factories: each process builds its own
    Bullet world (nothing is pickled but the factory)."""
    a = np.tile(np.array([-1.0 / 3.0, 0.0], dtype=np.float32), (2, 1))
    for mode in ("sync", "async"):
        venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, backend="pybullet")
        try:
            obs, _ = venv.reset(seed=0)
            for _ in range(3):
                obs, r, term, trunc, _ = venv.step(a)
            assert obs.shape == (2, 29) and r.shape == (2,) and np.all(np.isfinite(obs)) and not term.any()
        finally:
            venv.close()
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import SubprocVecEnv

    sb = SubprocVecEnv([lambda: gym.make(ENV_ID, backend="pybullet") for _ in range(2)])
    try:
        sb.seed(0)
        sb.reset()
        for _ in range(3):
            obs, r, done, infos = sb.step(a)
        assert obs.shape == (2, 29) and len(infos) == 2 and not done.any()
    finally:
        sb.close()


def test_bench_measures_the_walk_env_on_pybullet_beside_lcp():
    from prosthesis_env.commands.bench import PEERS, bench_pybullet_walk_env

    assert PEERS["pybullet_walk_env"] is bench_pybullet_walk_env
    r = bench_pybullet_walk_env(seconds=0.2, repeats=1)
    assert {"sim_s_per_wall_s", "steps_per_s", "ratio"} <= set(r) and r["steps_per_s"] > 0 and r["ratio"] > 0
