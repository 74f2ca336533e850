"""ProsthesisWalk-v1 (and -v0, the same env on its frozen gait): the Gymnasium contract, rewards,
determinism, pickling, vector envs, rendering.

One env is shared where the test allows it (the walking loop's numba compile takes ~30 s the first
time, then loads from its cache).
"""

from __future__ import annotations

import importlib.util
import math
import pathlib
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from _helpers import same as _same

import prosthesis_env  # noqa: F401  (registers the ids)
from prosthesis_env.envs.walk_env import (
    GAIT_METRIC_KEYS,
    OBSERVATION_NAMES,
    GaitMetricsAtEpisodeEnd,
    ProsthesisWalkEnv,
    stump_window_mask,
)
from prosthesis_env.gait.controller import S_FELL
from prosthesis_env.gait.metrics import STUMP_WINDOW_S, GaitEvents, clean_events, step_table, symmetry_index
from prosthesis_env.physics.backend import PhysicsError

ENV_ID = "prosthesis_env:ProsthesisWalk-v1"
DESIGN = np.array([-1.0 / 3.0], dtype=np.float32)  # ≈ the paper's β on the default device


@pytest.fixture(scope="module")
def env():
    e = ProsthesisWalkEnv(render_mode="rgb_array")
    e.reset(seed=0)
    e.step(DESIGN)  # compile / load the walking loop once
    yield e
    e.close()


def _actions(n, dim=1, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, size=(n, dim)).astype(np.float32)


def _rollout(e, seed, actions):
    obs, _ = e.reset(seed=seed)
    out = [obs]
    rewards = []
    for a in actions:
        obs, r, term, trunc, _ = e.step(a)
        out.append(obs)
        rewards.append(r)
        if term:
            break
    return np.array(out), np.array(rewards)


def test_registered_light_and_makeable():
    spec = gym.spec("ProsthesisWalk-v1")
    assert spec.max_episode_steps == 2000
    assert spec.entry_point == "prosthesis_env.envs.walk_env:ProsthesisWalkEnv"
    code = ("import sys, prosthesis_env; "
            "assert 'prosthesis_env.envs.walk_env' not in sys.modules; assert 'numba' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
    e = gym.make(ENV_ID)
    assert isinstance(e.unwrapped, ProsthesisWalkEnv)
    assert e.observation_space.shape == (len(OBSERVATION_NAMES),) == (29,)
    # the registered defaults are the README's task (damping and stiffness)
    assert e.action_space.dtype == np.float32 and e.action_space.shape == (2,)
    e.close()


def test_registered_defaults_are_the_readme_task():
    """gym.make's defaults = prosthesis_env.WALK_TASK = the quick start's env_kwargs (the README's
    table), and the kept quick-start policy runs on a plain gym.make env."""
    import yaml

    from prosthesis_env import WALK_TASK

    root = pathlib.Path(__file__).resolve().parents[1]
    quick = yaml.safe_load((root / "configs" / "envs" / "quickstart.yaml").read_text())
    assert gym.spec(quick["env_id"]).kwargs == WALK_TASK == quick["env_kwargs"]
    # v0 is the same task on its frozen gait (resources.GAITS)
    assert gym.spec("ProsthesisWalk-v0").kwargs == {**WALK_TASK, "gait": "v0"}
    u = gym.make(ENV_ID).unwrapped
    for key, value in WALK_TASK.items():
        assert getattr(u, key) == value, key
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    assert vec.single_action_space.shape == (2,) and vec.unwrapped.envs[0].deceleration_window_s is None
    vec.close()
    pytest.importorskip("stable_baselines3")
    from prosthesis_agents.evaluate import load_policy, run_episode

    lp = load_policy(root / "docs" / "results" / "quickstart")
    r = run_episode(gym.make(ENV_ID, max_episode_steps=300), lp.policy, seed=0)
    assert r.length == 300 and not r.failed


def test_backends_and_arguments():
    # backend="pybullet" itself: tests/test_walk_backends.py (it needs the extra)
    for bad in ("mujoco", "LCP", None, 3):
        with pytest.raises(ValueError, match="backend.*choose one of"):
            ProsthesisWalkEnv(backend=bad)
    with pytest.raises(ValueError, match="action_mode"):
        ProsthesisWalkEnv(action_mode="torque")
    with pytest.raises(ValueError, match="randomize"):
        ProsthesisWalkEnv(randomize={"shoe_size": [1, 2]})
    with pytest.raises(ValueError, match="render_mode"):
        ProsthesisWalkEnv(render_mode="ascii")


#: the env's checks on both backends (pybullet: the extra; its own tests in tests/test_walk_backends.py)
BACKENDS = ["lcp", pytest.param("pybullet", marks=pytest.mark.skipif(
    importlib.util.find_spec("pybullet") is None, reason="needs the pybullet extra"))]


@pytest.mark.parametrize("backend", BACKENDS)
def test_gymnasium_check_env_no_warnings(backend):
    from gymnasium.utils.env_checker import check_env

    e = ProsthesisWalkEnv(backend=backend)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(e, skip_render_check=True)
    assert not [str(w.message) for w in rec]
    e.close()
    # through gymnasium.make (a spec), so the checker also builds every declared render mode;
    # headless, "human" warns once that there is no display (its documented behaviour)
    e = gym.make(ENV_ID, backend=backend, action_mode="both", render_mode="rgb_array").unwrapped
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(e)
    assert not [str(w.message) for w in rec if "render_mode='human': " not in str(w.message)]
    e.close()


@pytest.mark.parametrize("backend", BACKENDS)
def test_sb3_check_env_no_warnings(backend):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    e = ProsthesisWalkEnv(backend=backend)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(e, warn=True)
    assert not [str(w.message) for w in rec]
    e.close()


def test_reward_is_sum_of_terms_and_obs_valid(env):
    env.reset(seed=3)
    terms_seen = set()
    heel_strikes = 0
    for a in _actions(250, seed=3):
        obs, r, term, trunc, info = env.step(a)
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert set(terms) == {"reward_alive", "reward_speed", "reward_deceleration", "reward_asymmetry",
                              "reward_impedance_rate", "reward_failure"}
        assert r == pytest.approx(sum(terms.values()), abs=1e-12)
        assert obs.dtype == np.float32 and env.observation_space.contains(obs)
        assert np.all(np.isfinite(obs))
        assert trunc is False
        terms_seen |= {k for k, v in terms.items() if v != 0.0}
        heel_strikes += info["heel_strike"] is not None
        assert set(GAIT_METRIC_KEYS) <= set(info["gait_metrics"])
        if term:
            break
    assert {"reward_alive", "reward_speed", "reward_impedance_rate"} <= terms_seen
    assert heel_strikes >= 1


def test_stump_window_mask_synthetic():
    t = np.arange(1000) * 0.001
    m = stump_window_mask(t, np.array([0.1005, 0.6005]))  # heel strikes between samples
    assert not m[t < 0.1005].any()  # before the first heel strike
    assert m[(t > 0.1005) & (t < 0.3005)].all() and not m[(t > 0.3005) & (t < 0.6005)].any()
    assert m[(t > 0.6005) & (t < 0.8005)].all() and not m[t > 0.8005].any()
    assert m.sum() == 400
    assert not stump_window_mask(t, np.zeros(0)).any()


@pytest.mark.parametrize("window_s", [STUMP_WINDOW_S, 0.1, None])
def test_deceleration_reward_only_inside_the_prosthetic_loading_window(window_s):
    # comfort far below any deceleration: every sub-step has an excess, so a zero term can only
    # come from the window; None: every sub-step (the whole stride) counts
    e = ProsthesisWalkEnv(comfort_decel_g=-100.0, deceleration_weight=1.0, deceleration_window_s=window_s)
    e.reset(seed=1)
    inside_steps = outside_steps = 0
    for _ in range(150):
        _, _, term, _, info = e.step(DESIGN)
        w = e.walker
        sig = w.last_signals
        ev = w.events()
        touches = ev[(ev[:, 1] == 0) & (ev[:, 2] == 0), 0]
        mask = (np.ones(len(sig), bool) if window_s is None
                else stump_window_mask(sig[:, 0], touches, window_s))
        excess = sig[:, 1] / 9.81 + 100.0
        expected = -float(np.sum((excess * mask) ** 2)) / len(sig)
        assert info["reward_deceleration"] == pytest.approx(expected, rel=1e-12, abs=0.0)
        if mask.any():
            inside_steps += 1
            assert info["reward_deceleration"] < -500.0
        else:
            outside_steps += 1
            assert info["reward_deceleration"] == 0.0
        assert not term
    assert inside_steps >= 10 and (outside_steps >= 20 if window_s else outside_steps == 0)


def test_deceleration_window_is_checked():
    for bad in (0.0, -0.2, float("nan"), "0.2"):
        with pytest.raises((ValueError, TypeError), match="deceleration_window_s"):
            ProsthesisWalkEnv(deceleration_window_s=bad)


@pytest.mark.parametrize("steps, time_weight", [(1, None), (2, None), (4, 0.5)])
def test_asymmetry_term_is_the_si_of_the_last_steps_of_each_side(steps, time_weight):
    # the term's SI against the step table of the whole event log, step by step: the means of the
    # last ``steps`` steps of each side; -(w · |SI_length| + w_time · |SI_time|) on a heel-strike step
    e = ProsthesisWalkEnv(asymmetry_weight=3.0, asymmetry_steps=steps, asymmetry_time_weight=time_weight)
    w_time = 3.0 if time_weight is None else time_weight
    e.reset(seed=2)
    checked = longest = 0
    for _ in range(700):
        _, _, term, _, info = e.step(DESIGN)
        assert not term
        if info["heel_strike"] is None:
            assert info["reward_asymmetry"] == 0.0
            continue
        ev = clean_events(e.walker.events())
        table = step_table(GaitEvents(ev.heel_strikes[ev.heel_strikes[:, 0] > 0.05], ev.toe_offs, ev.scuffs))
        r, l = table[table[:, 1] == 0][-steps:], table[table[:, 1] == 1][-steps:]
        if not len(r) or not len(l):
            continue
        want = [symmetry_index(r[:, c].mean(), l[:, c].mean()) for c in (2, 3)]
        assert (info["step_length_si"], info["step_time_si"]) == pytest.approx(want, rel=1e-12)
        assert info["reward_asymmetry"] == pytest.approx(-(3.0 * abs(want[0]) + w_time * abs(want[1])), rel=1e-12)
        checked += 1
        longest = max(longest, min(len(r), len(l)))
    assert checked >= 8 and longest == steps  # the window filled, then slid
    e.asymmetry_weight = 6.0  # as SB3's set_attr would: without its own weight, the time SI follows
    want_t = 6.0 if time_weight is None else time_weight
    assert e._asymmetry((0.1, -0.2)) == pytest.approx(6.0 * 0.1 + want_t * 0.2, rel=1e-12)
    for bad in (0, -1, 2.0, True, "2"):
        with pytest.raises(ValueError, match="asymmetry_steps"):
            ProsthesisWalkEnv(asymmetry_steps=bad)
    for bad in (-1.0, float("nan"), "1"):
        with pytest.raises(ValueError, match="asymmetry_time_weight"):
            ProsthesisWalkEnv(asymmetry_time_weight=bad)


def test_observe_symmetry_appends_the_terms_sis():
    e = ProsthesisWalkEnv(observe_symmetry=True)
    assert e.observation_space.shape == (31,)
    obs, _ = e.reset(seed=4)
    assert obs.shape == (31,) and obs[29] == obs[30] == 0.0  # no step yet
    plain = ProsthesisWalkEnv()
    assert np.array_equal(plain.reset(seed=4)[0], obs[:29])  # the 29 are the walk's
    seen = 0
    for _ in range(300):
        obs, _, term, _, info = e.step(DESIGN)
        assert not term and e.observation_space.contains(obs)
        if info["step_length_si"] is not None:
            assert obs[29] == np.float32(info["step_length_si"]) and obs[30] == np.float32(info["step_time_si"])
            seen += obs[29] != 0.0
    assert seen > 100
    with pytest.raises(ValueError, match="observe_symmetry"):
        ProsthesisWalkEnv(observe_symmetry="yes")
    with pytest.raises(ValueError, match="observe_symmetry"):
        gym.make("prosthesis_env:ProsthesisKnee-v0", observe_symmetry=True)


def test_observe_fitting_appends_the_patient_and_the_design():
    """The prosthetist's entries: the default patient's are 1, a drawn patient's are its ratios,
    and they come after the SIs (walk) or the knee's entries (knee); the first 29 are the walk's."""
    from prosthesis_env.envs.walk_env import FITTING_REFERENCE

    e = ProsthesisWalkEnv(observe_fitting=True)
    assert e.observation_space.shape == (33,)
    obs, _ = e.reset(seed=4)
    assert np.allclose(obs[29:], 1.0, atol=1e-4)  # the reference is the default patient and device
    assert np.array_equal(ProsthesisWalkEnv().reset(seed=4)[0], obs[:29])
    e = ProsthesisWalkEnv(observe_fitting=True, observe_symmetry=True,
                          randomize={"mass_kg": [50.0, 110.0], "height_m": [1.6, 1.9]})
    assert e.observation_space.shape == (35,)
    for seed in (1, 2):
        obs, info = e.reset(seed=seed)
        w = e._walker
        want = [info["patient_mass_kg"] / 75.0, info["patient_height_m"] / 1.75,
                w.k_design / FITTING_REFERENCE["design_k"], w.beta_design / FITTING_REFERENCE["design_beta"]]
        assert obs[31:] == pytest.approx(want, rel=1e-6) and abs(obs[31] - 1.0) > 0.01
        fixed = obs[31:].copy()
        for _ in range(50):
            obs, *_ = e.step(DESIGN)
            assert e.observation_space.contains(obs) and np.array_equal(obs[31:], fixed)
    knee = gym.make("prosthesis_env:ProsthesisKnee-v0", observe_fitting=True)
    obs, _ = knee.reset(seed=0)
    assert obs.shape == (36,) and knee.observation_space.contains(obs) and np.allclose(obs[32:], 1.0, atol=1e-4)
    for bad in ("yes", 1):
        with pytest.raises(ValueError, match="observe_fitting"):
            ProsthesisWalkEnv(observe_fitting=bad)


def test_randomize_bmi_draws_the_population_mass_from_the_height():
    e = ProsthesisWalkEnv(randomize={"height_m": [1.5, 2.0], "bmi": [18.0, 35.0], "friction": [0.5, 1.2]})
    seen = []
    for seed in range(6):
        _, info = e.reset(seed=seed)
        h, bmi, m = info["randomized_height_m"], info["randomized_bmi"], info["randomized_mass_kg"]
        assert m == pytest.approx(bmi * h * h, rel=1e-12) and info["patient_mass_kg"] == pytest.approx(m)
        assert 1.5 <= h <= 2.0 and 18.0 <= bmi <= 35.0
        seen.append(m)
    assert max(seen) - min(seen) > 10.0
    _, info = e.reset(seed=0, options={"bmi": 20.0, "height_m": 1.6})
    assert info["patient_mass_kg"] == pytest.approx(20.0 * 1.6 ** 2)
    with pytest.raises(ValueError, match="mass_kg or bmi"):
        ProsthesisWalkEnv(randomize={"mass_kg": [50.0, 90.0], "bmi": [18.0, 35.0]})
    with pytest.raises(ValueError, match="mass_kg or bmi"):
        e.reset(seed=0, options={"mass_kg": 70.0})
    with pytest.raises(ValueError, match="bmi 60 at 2 m: the mass"):
        e.reset(seed=0, options={"bmi": 60.0, "height_m": 2.0})


def test_same_seed_same_trajectory_side_by_side(env):
    other = ProsthesisWalkEnv()
    acts = _actions(150, seed=1)
    o1, r1 = _rollout(env, 11, acts)
    o2, r2 = _rollout(other, 11, acts)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
    o3, _ = other.reset(seed=12)
    assert not np.array_equal(o1[0], o3)


def test_pickle_round_trip_mid_episode(env):
    acts = _actions(120, seed=2)
    env.reset(seed=5)
    for a in acts[:60]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    for a in acts[60:]:
        s1 = env.step(a)
        s2 = clone.step(a)
        assert np.array_equal(s1[0], s2[0])
        assert s1[1:4] == s2[1:4]
        assert _same(s1[4]["gait_metrics"], s2[4]["gait_metrics"])
        assert s1[4]["time_s"] == s2[4]["time_s"]
    assert _same(env.gait_metrics(), clone.gait_metrics())
    # a made (wrapped) env pickles too
    made = gym.make(ENV_ID, action_mode="damping")
    made.reset(seed=0)
    made.step(DESIGN)
    again = pickle.loads(pickle.dumps(made))
    assert np.array_equal(made.step(DESIGN)[0], again.step(DESIGN)[0])


def test_non_finite_actions_raise(env):
    env.reset(seed=0)
    for bad in ([np.nan], [np.inf], [-np.inf]):
        with pytest.raises(ValueError, match="finite"):
            env.step(np.array(bad, dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2, dtype=np.float32))


def test_action_modes_map_through_the_damper():
    e = ProsthesisWalkEnv(action_mode="both")
    _, info0 = e.reset(seed=0)
    bmin, bmax = info0["beta_range_n_s_m"]
    kmin, kmax = info0["k_range_n_m"]
    _, _, _, _, info = e.step(np.array([1.0, 1.0], dtype=np.float32))
    assert info["beta_command_n_s_m"] == pytest.approx(bmax)
    assert info["k_command_n_m"] == pytest.approx(kmax)
    assert info["k_n_m"] == pytest.approx(kmax)  # no k rate limit by default
    # β lags: after one 10 ms period with τ = 15 ms it has moved 1 - exp(-2/3) of the way
    frac = (info["beta_n_s_m"] - e.beta_design) / (bmax - e.beta_design)
    assert frac == pytest.approx(1.0 - math.exp(-0.01 / 0.015), rel=1e-6)
    s = ProsthesisWalkEnv(action_mode="stiffness", k_rate_limit=1e5)
    s.reset(seed=0)
    _, _, _, _, info = s.step(np.array([-1.0], dtype=np.float32))
    assert info["beta_n_s_m"] == pytest.approx(s.beta_design)
    assert info["k_n_m"] == pytest.approx(s.k_design - 1e5 * 0.01)  # rate-limited
    assert info["k_command_n_m"] == pytest.approx(kmin)
    a = e.impedance_to_action(e.k_design, e.beta_design)
    assert a.shape == (2,) and a[0] == pytest.approx(-1.0 / 3.0, abs=1e-6)


def test_randomization_config_and_options():
    e = ProsthesisWalkEnv(config={"gait": {"v_target": 1.1}},
                          randomize={"mass_kg": [60, 90], "beta_scale": [0.8, 1.2]})
    _, i1 = e.reset(seed=1)
    w1 = e.walker
    _, i2 = e.reset(seed=2)
    assert i1["patient_mass_kg"] != i2["patient_mass_kg"] and 60 <= i2["patient_mass_kg"] <= 90
    assert e.walker is not w1  # a new patient: the walker is rebuilt
    assert i2["target_speed_m_s"] == pytest.approx(1.1)
    _, i3 = e.reset(seed=3, options={"mass_kg": 70.0})
    assert i3["patient_mass_kg"] == 70.0 and i3["design_load_kg"] == pytest.approx(70.0 * 40 / 75)
    plain = ProsthesisWalkEnv()
    plain.reset(seed=1)
    w = plain.walker
    plain.reset(seed=2)
    assert plain.walker is w  # same patient: the walker is reused
    with pytest.raises(ValueError, match="unknown"):
        plain.reset(options={"shoe_size": 3})


def test_fall_and_physics_error_terminate(env, monkeypatch):
    env.reset(seed=0)
    env.walker.cs[S_FELL] = 1.0
    _, r, term, trunc, info = env.step(DESIGN)
    assert term and not trunc and info["fell"] is np.True_ and info["physics_error"] is None
    assert info["reward_failure"] == -env.failure_penalty and info["reward_alive"] == 0.0
    assert info["gait_metrics"]["fell"] is True
    obs0, _ = env.reset(seed=0)

    def boom(*args, **kwargs):
        raise PhysicsError("walking step failed at t = 0.010 s: failed", "failed", 0.01)

    monkeypatch.setattr(env.walker, "_advance", boom)  # the backend's period raises
    obs, r, term, trunc, info = env.step(DESIGN)
    assert term and "failed" in info["physics_error"]
    assert np.array_equal(obs, obs0) and np.all(np.isfinite(obs))
    assert r == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")))
    monkeypatch.undo()
    env.reset(seed=0)


@pytest.mark.parametrize("how", ["registered", "wrapper"])
def test_gait_metrics_at_the_time_limit(how):
    if how == "registered":  # the env refreshes them on its registration's last step itself
        if "ProsthesisWalkShort-v0" not in gym.registry:
            gym.register("ProsthesisWalkShort-v0", entry_point="prosthesis_env.envs.walk_env:ProsthesisWalkEnv",
                         max_episode_steps=120)
        e = gym.make("ProsthesisWalkShort-v0", metrics_every=10_000)  # the class's defaults: damping
    else:  # a limit of the user's own: GaitMetricsAtEpisodeEnd outside it
        e = GaitMetricsAtEpisodeEnd(gym.make(ENV_ID, max_episode_steps=120, metrics_every=10_000,
                                             action_mode="damping"))
    e.reset(seed=0)
    for _ in range(200):
        _, _, term, trunc, info = e.step(DESIGN)
        if term or trunc:
            break
    assert trunc or term
    m = info["gait_metrics"]
    assert set(GAIT_METRIC_KEYS) <= set(m)
    assert m["seconds"] == pytest.approx(info["time_s"])
    if trunc:
        assert np.isfinite(m["distance_m"]) and np.isfinite(m["speed_m_s"])


def test_vector_envs():
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="async", action_mode="damping")
    try:
        obs, _ = venv.reset(seed=0)
        assert obs.shape == (2, 29)
        for _ in range(3):
            obs, r, term, trunc, info = venv.step(np.tile(DESIGN, (2, 1)))
        assert r.shape == (2,) and np.all(np.isfinite(obs))
    finally:
        venv.close()
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import SubprocVecEnv

    sb = SubprocVecEnv([lambda: gym.make(ENV_ID, action_mode="damping") for _ in range(2)])
    try:
        sb.seed(0)
        obs = sb.reset()
        for _ in range(3):
            obs, r, done, infos = sb.step(np.tile(DESIGN, (2, 1)))
        assert obs.shape == (2, 29) and len(infos) == 2
    finally:
        sb.close()


def test_rgb_array_frames(env):
    env.reset(seed=0)
    f0 = env.render()
    for _ in range(8):
        env.step(DESIGN)
    f1 = env.render()
    assert f0.shape == f1.shape == (300, 400, 3) and f0.dtype == np.uint8
    assert not np.array_equal(f0, f1)
    # the prosthesis (red) and the spring (orange) are drawn
    red = np.all(f1 == (214, 39, 40), axis=-1).sum()
    orange = np.all(f1 == (255, 140, 0), axis=-1).sum()
    assert red > 50 and orange > 5


def test_human_mode_without_display_warns_once(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    e = ProsthesisWalkEnv(render_mode="human")
    with pytest.warns(RuntimeWarning, match="display"):
        e.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        e.step(DESIGN)
    e.close()


def test_record_video(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    e = RecordVideo(gym.make(ENV_ID, render_mode="rgb_array", max_episode_steps=30, action_mode="damping"),
                    str(tmp_path),
                    episode_trigger=lambda i: True, disable_logger=True)
    e.reset(seed=0)
    for _ in range(40):
        *_, term, trunc, _ = e.step(DESIGN)
        if term or trunc:
            break
    e.close()
    assert list(tmp_path.glob("*.mp4"))


@pytest.mark.parametrize("key, rng", [("height_m", [1.0, 1.8]), ("mass_kg", [20.0, 90.0]),
                                      ("mass_kg", [60.0, 400.0]), ("friction", [0.1, 0.8])])
def test_randomize_outside_the_ranges_that_hold_is_refused_at_construction(key, rng):
    from prosthesis_env.config import ConfigError

    with pytest.raises(ConfigError, match=f"randomize.{key}.*outside"):
        ProsthesisWalkEnv(randomize={key: rng})
    with pytest.raises(ConfigError, match=f"randomize.{key}"):
        gym.make(ENV_ID, randomize={key: rng})


def test_randomize_over_the_whole_ranges_that_hold_resets():
    from prosthesis_env.envs.walk_env import PATIENT_RANGES

    env = ProsthesisWalkEnv(randomize={k: r for k, (r, _) in PATIENT_RANGES.items()})
    for seed in range(3):
        _, info = env.reset(seed=seed)
        for k, ((lo, hi), _) in PATIENT_RANGES.items():
            assert lo <= info[f"randomized_{k}"] <= hi
    with pytest.raises(ValueError, match="height_m"):
        env.reset(options={"height_m": 1.0})  # a fixed value is held to the same ranges


@pytest.mark.parametrize("env_id,gait", [("ProsthesisWalk-v1", "default"), ("ProsthesisWalk-v0", "v0"),
                                         ("ProsthesisKnee-v0", "v0")])
def test_each_version_walks_its_own_gait(env_id, gait):
    """v0 keeps the gait its results were measured on (configs/gait/v0.yaml); v1 walks the tuned one;
    a mapping config goes over the version's gait; the batched vector env carries its id's spec."""
    import dataclasses

    from prosthesis_env.config import load_yaml
    from prosthesis_env.resources import gait_config_path

    want = load_yaml(gait_config_path(gait))["gait"]
    for e in (gym.make(env_id).unwrapped, gym.make(env_id, config={"biped.patient.mass_kg": 90.0}).unwrapped):
        got = dataclasses.asdict(e.config.gait)
        assert {k: got[k] for k in want} == pytest.approx(want, rel=0, abs=0)
        e.close()
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    assert vec.envs[0].spec.id == env_id and vec.envs[1].gait == gait
    vec.close()


def test_the_two_gaits_differ_and_an_unknown_gait_is_refused():
    from prosthesis_env.config import load_yaml
    from prosthesis_env.resources import gait_config_path

    assert load_yaml(gait_config_path("v0"))["gait"] != load_yaml(gait_config_path("default"))["gait"]
    with pytest.raises(ValueError, match="gait"):
        gym.make("ProsthesisWalk-v1", gait="v2")


def test_knee_env_stays_on_the_v0_gait_unless_told():
    """ProsthesisKnee-v0 walks the v0 gait (its class default: the re-tuned gait is not validated on
    the semi-active knee, knee_env's Version History); gait="default" walks the new one."""
    import dataclasses

    from prosthesis_env.config import load_yaml
    from prosthesis_env.envs.knee_env import ProsthesisKneeEnv
    from prosthesis_env.resources import gait_config_path

    for gait, env in (("v0", ProsthesisKneeEnv()), ("default", ProsthesisKneeEnv(gait="default"))):
        want = load_yaml(gait_config_path(gait))["gait"]
        got = dataclasses.asdict(env.config.gait)
        assert {k: got[k] for k in want} == want and env.config.biped.prosthesis.kind == "semi_active"
        env.close()

