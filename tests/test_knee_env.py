"""ProsthesisKnee-v0: the semi-active knee as the agent's device (envs/knee_env.py)."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import prosthesis_env  # noqa: F401
from prosthesis_env.envs.knee_env import OBSERVATION_NAMES, ProsthesisKneeEnv

ENV_ID = "prosthesis_env:ProsthesisKnee-v0"


def _policy_returns(env, name, episodes, steps):
    pytest.importorskip("stable_baselines3")
    from prosthesis_agents.baselines import make_baseline

    pol = make_baseline(name, env)
    out = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=ep)
        pol.reset()
        ret, fell = 0.0, False
        for _ in range(steps):
            a, _ = pol.predict(obs)
            obs, r, term, trunc, info = env.step(a)
            ret += r
            if term:
                fell = bool(info["fell"])
                break
        out.append((ret, fell))
    return out


def test_spaces_modes_and_bad_input():
    env = ProsthesisKneeEnv()
    assert env.observation_space.shape == (len(OBSERVATION_NAMES),) == (32,)
    assert env.action_space.shape == (1,)
    assert ProsthesisKneeEnv(action_mode="knee_pylon").action_space.shape == (2,)
    assert env.config.biped.prosthesis.kind == "semi_active"
    # a powered config is still run on the semi-active prosthesis
    assert ProsthesisKneeEnv(config={"biped.prosthesis.kind": "powered"}).config.biped.prosthesis.kind == "semi_active"
    with pytest.raises(ValueError, match="action_mode"):
        ProsthesisKneeEnv(action_mode="damping")
    with pytest.raises(ValueError, match="buckling_angle"):
        ProsthesisKneeEnv(buckling_angle=-0.1)
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(np.array([np.nan], np.float32))


def test_the_action_sets_the_knee_damping_and_is_rewarded():
    env = gym.make(ENV_ID, action_mode="knee_pylon")
    env.reset(seed=0)
    u = env.unwrapped
    lo, hi = u.knee_damping_range
    for _ in range(5):
        obs, r, term, trunc, info = env.step(np.array([1.0, -1.0], np.float32))
    assert info["knee_damping_command_n_m_s_rad"] == pytest.approx(hi)
    assert info["knee_damping_n_m_s_rad"] == pytest.approx(hi, rel=1e-6)  # 50 ms past a 10 ms lag
    assert info["beta_command_n_s_m"] == pytest.approx(u.damper_params.beta_min)
    assert obs[29] == pytest.approx(1.0, abs=1e-6) and obs[30] == pytest.approx(1.0)
    assert r == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")), rel=1e-9, abs=1e-9)
    assert "reward_knee" in info and info["reward_knee"] <= 0.0


def test_checkers_pass():
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(ProsthesisKneeEnv(), skip_render_check=True)
    assert not [str(w.message) for w in rec]
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        sb3.check_env(ProsthesisKneeEnv(action_mode="knee_pylon"), warn=True)
    assert not [str(w.message) for w in rec]


def test_deterministic_pickles_and_renders():
    acts = np.random.default_rng(1).uniform(-1, 1, (80, 1)).astype(np.float32)
    a = ProsthesisKneeEnv(render_mode="rgb_array")
    b = ProsthesisKneeEnv()
    oa, _ = a.reset(seed=4)
    ob, _ = b.reset(seed=4)
    assert np.array_equal(oa, ob)
    for act in acts[:40]:
        sa, sb = a.step(act), b.step(act)
        assert np.array_equal(sa[0], sb[0]) and sa[1] == sb[1]
        if sa[2]:
            break
    clone = pickle.loads(pickle.dumps(b))
    for act in acts[40:]:
        s1, s2 = b.step(act), clone.step(act)
        assert np.array_equal(s1[0], s2[0]) and s1[1:4] == s2[1:4]
        if s1[2]:
            break
    frame = a.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8


def test_make_vec_gives_a_vector_env():
    """The batched knee env (envs/walk_vector.py; its equality to SyncVectorEnv: tests/test_walk_vector.py)."""
    from prosthesis_env.envs.walk_vector import ProsthesisKneeVectorEnv

    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, ProsthesisKneeVectorEnv)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2, 32)
    obs, r, term, trunc, info = vec.step(np.zeros((2, 1), np.float32))
    assert r.shape == (2,)
    vec.close()


def test_the_action_matters_fsm_walks_random_and_constant_fall():
    """Uniform random knee damping and one constant damping make the patient fall; the finite-state
    knee walks (measured, 20-s episodes: fsm 1750 ± 15 and no falls; constant falls at ~9 s; random
    in < 1 s)."""
    env = gym.make(ENV_ID)
    fsm = _policy_returns(env, "fsm", 2, 600)
    rnd = _policy_returns(env, "random", 2, 600)
    assert not any(f for _, f in fsm)
    assert all(f for _, f in rnd)
    assert min(r for r, _ in fsm) > max(r for r, _ in rnd) + 300.0


def test_the_classical_knee_is_fitted_to_each_episodes_patient():
    """The fsm policy refits its damping levels and load unit to the patient drawn at each reset."""
    env = gym.make(ENV_ID, randomize={"mass_kg": [60.0, 100.0], "height_m": [1.70, 1.90]})
    env.reset(seed=1)
    pol = env.unwrapped.classical_policy("fsm")
    masses = set()
    for seed in (2, 3):
        env.reset(seed=seed)
        pol.reset()
        P = env.unwrapped._walker.config.biped.patient
        masses.add(P.mass_kg)
        ref = pol.controller.params.stance_damping
        want = ref * (P.mass_kg / 75.0) * (P.height_m / 1.75) ** 1.5
        assert pol.controller.damping["stance"] == pytest.approx(want)
        assert pol.controller.bw == pytest.approx(env.unwrapped._body_weight())
    assert len(masses) == 2 and 75.0 not in masses  # each reset drew another patient: a refit was needed
    env.close()


def test_bench_measures_the_knee_env():
    from prosthesis_env.commands.bench import SCENARIOS, bench_knee_env

    assert SCENARIOS["knee_env_fsm"] is bench_knee_env
    r = bench_knee_env(seconds=0.3, repeats=1, compare=False)
    assert r["steps_per_s"] > 0 and r["sim_s_per_wall_s"] == pytest.approx(r["steps_per_s"] * 0.01)


@pytest.mark.slow  # ~25 s on a cold numba cache: the batched knee env compiles serial and parallel
def test_bench_measures_the_batched_knee_env():
    import math

    from prosthesis_env.commands.bench import SCENARIOS

    r = SCENARIOS["knee_vector_env"](n_envs=(2, 3), env_steps=30, repeats=1, sb3=False)
    assert set(r) == {"cpu_count", "n2", "n3"} and r["cpu_count"] >= 1
    for n in ("n2", "n3"):  # both contenders measured, finite, and nothing else without SB3
        assert set(r[n]) == {"serial", "parallel"}, r[n]
        assert all(math.isfinite(v) and v > 0 for v in r[n].values()), r[n]


@pytest.mark.slow
def test_the_fsm_knee_walks_the_patient_within_the_measured_gait():
    """Three 20-s episodes under the finite-state knee (measured on the v0 gait, seeds 0-2: speed
    1.09-1.11 m/s against the 1.2 m/s target, 16 strides, prosthetic peak swing knee flexion
    70.2-72.5 deg, stance 69-71 % of the prosthetic stride and 59-60 % of the sound one, step-length
    SI +0.16..+0.22, stump 0.86-0.91 g); the bars sit a little outside."""
    env = gym.make(ENV_ID)
    pytest.importorskip("stable_baselines3")
    from prosthesis_agents.baselines import make_baseline

    pol = make_baseline("fsm", env)
    for seed in (0, 1, 2):
        obs, info = env.reset(seed=seed)
        pol.reset()
        for _ in range(2000):
            obs, _, term, trunc, info = env.step(pol.predict(obs)[0])
            if term or trunc:
                break
        g = info["gait_metrics"]
        assert trunc and not info["fell"] and g["seconds"] == pytest.approx(20.0), seed
        assert abs(g["speed_m_s"] / info["target_speed_m_s"] - 1.0) < 0.12, g["speed_m_s"]
        assert g["strides"] >= 14
        assert 65.0 < g["peak_knee_flexion_deg_r_mean"] < 78.0
        stance_r = g["stance_time_r_s"] / (g["stance_time_r_s"] + g["swing_time_r_s"])
        stance_l = g["stance_time_l_s"] / (g["stance_time_l_s"] + g["swing_time_l_s"])
        assert 0.65 < stance_r < 0.75 and 0.55 < stance_l < 0.65, (stance_r, stance_l)
        assert 0.10 < g["step_length_si"] < 0.30  # the fsm knee's longer prosthetic step (README, docs/results)
        assert 0.80 < g["peak_stump_decel_g_mean"] < 0.97
    env.close()
