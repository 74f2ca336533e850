"""ProsthesisTune-v0: the clinic visit as an env (envs/tune_env.py) and its task (envs/tune_task.py).

Trials are short walks (4 s) so the file runs in seconds; the task is the same at 20 s."""

from __future__ import annotations

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import prosthesis_env  # noqa: F401  (registers the ids)
from prosthesis_env.envs import tune_task as task
from prosthesis_env.envs.tune_env import OBSERVATION_NAMES, ProsthesisTuneEnv

SHORT = {"trial_seconds": 4.0, "visit_trials": 3}
ALL_MIN = -np.ones(7)  # every damping and threshold at its minimum: the patient falls (patient 0)


def _env(**kw):
    return ProsthesisTuneEnv(**{**SHORT, **kw})


def test_gymnasium_check_env():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("ProsthesisTune-v0", **SHORT)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (len(OBSERVATION_NAMES) + 7 + 3,)
    assert env.action_space.shape == (7,) and env.action_space.dtype == np.float32
    env.close()


def test_sb3_check_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    check_env(_env(params=("stance_damping", "load_on")), warn=True)


def test_registered_without_a_step_limit_and_kept_out_of_the_control_envs():
    assert "ProsthesisTune-v0" in prosthesis_env.TUNE_ENV_IDS and "ProsthesisTune-v0" not in prosthesis_env.ENV_IDS
    assert gym.spec("ProsthesisTune-v0").max_episode_steps is None


# ---- the action -> parameter mapping ---------------------------------------------------------------


@pytest.mark.parametrize("name", task.PARAM_NAMES)
def test_mapping_round_trip_and_bounds(name):
    p = task.KNEE_PARAMS[name]
    assert p.value(-1.0) == pytest.approx(p.low, rel=1e-12) and p.value(1.0) == pytest.approx(p.high, rel=1e-12)
    assert p.value(-7.0) == p.value(-1.0) and p.value(3.0) == p.value(1.0)  # clipped
    mid = math.sqrt(p.low * p.high) if p.log else 0.5 * (p.low + p.high)
    assert p.value(0.0) == pytest.approx(mid, rel=1e-12)
    for a in np.linspace(-1.0, 1.0, 9):
        assert p.action(p.value(a)) == pytest.approx(a, abs=1e-12)
    default = getattr(task.DEFAULT_FIT, name)
    assert p.low < default < p.high  # the default fit lies inside every range
    assert p.value(p.action(default)) == pytest.approx(default, rel=1e-12)
    assert p.action(10 * p.high) == 1.0 and p.action(p.low / 10 if p.log else p.low - 1) == -1.0


def test_default_action_is_the_default_fit_and_a_subset_holds_the_rest():
    env = _env()
    p = env.space.params(env.default_action())
    for n in task.PARAM_NAMES:
        assert getattr(p, n) == pytest.approx(getattr(task.DEFAULT_FIT, n), rel=1e-12), n
    sub = task.ParamSpace(("terminal_damping", "load_on"))
    p = sub.params([1.0, -1.0])
    assert p.terminal_damping == pytest.approx(32.0) and p.load_on == pytest.approx(0.1)
    assert p.stance_damping == task.DEFAULT_FIT.stance_damping and p.load_off == task.DEFAULT_FIT.load_off
    assert sub.named([1.0, -1.0]) == {"terminal_damping": pytest.approx(32.0), "load_on": pytest.approx(0.1)}


# ---- the objective ---------------------------------------------------------------------------------


def test_objective_weights_by_hand():
    figures = {"stump_decel_g": 1.0, "step_length_si": 0.1, "step_time_si": -0.1, "knee_swing_flexion_deg": 70.0,
               "sound_loading_rate_bw_s": 20.0, "fell": 0.0}
    assert task.objective(figures) == pytest.approx(1.0 + 0.2 + 0.2 + 0.5 + 0.4)
    fell = {**figures, "fell": 1.0, "stump_decel_g": float("nan")}
    # a NaN figure counts at its cap (5 g), a fall 10
    assert task.objective(fell) == pytest.approx(5.0 + 0.2 + 0.2 + 0.5 + 0.4 + 10.0)
    worst = {k: float("nan") for k in task.FIGURE_NAMES} | {"fell": 1.0}
    assert task.objective(worst) == pytest.approx(task.OBJECTIVE_MAX)


def test_reward_is_minus_the_objective_and_the_sum_of_its_terms():
    env = _env()
    env.reset(options={"patient_seed": 0})
    _, r, term, trunc, info = env.step(env.default_action())
    terms = {k: v for k, v in info.items() if k.startswith("reward_")}
    assert set(terms) == {f"reward_{k}" for k in task.OBJECTIVE_WEIGHTS}
    assert r == pytest.approx(sum(terms.values()), rel=1e-12) and r == pytest.approx(-info["objective"])
    assert r == pytest.approx(-task.objective(info["figures"]))
    assert not term and not trunc and info["trial"] == 1 and r < 0


# ---- the visit -------------------------------------------------------------------------------------


def test_the_same_trial_twice_gives_the_same_figures():
    a, b = _env(), _env()
    x = np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2, -0.1])
    oa, _ = a.reset(options={"patient_seed": 4})
    ob, _ = b.reset(options={"patient_seed": 4})
    assert np.array_equal(oa, ob)
    sa, sb = a.step(x), b.step(x)
    assert sa[4]["figures"] == sb[4]["figures"] and np.array_equal(sa[0], sb[0]) and sa[1] == sb[1]
    again = a.step(x)  # the same walk seed within the visit: the same trial
    assert again[4]["figures"] == sa[4]["figures"]
    held = a.walk(x, heldout=True)  # the held-out walk is another walk
    assert held != sa[4]["figures"]
    assert a.heldout_trial(x) == (task.objective(held), held)


def test_reset_seeds_draw_patients_from_the_split_deterministically():
    env = _env()
    _, i0 = env.reset(seed=11)
    _, i1 = env.reset(seed=11)
    _, i2 = env.reset(seed=12)
    assert i0 == i1 and i0 != i2
    lo, hi = task.PATIENT_SPLITS["test"]
    assert lo <= i0["patient"]["seed"] < hi
    train = _env(patient_split="train")
    _, it = train.reset(seed=11)
    assert it["patient"]["seed"] >= task.PATIENT_SPLITS["train"][0]


def test_patients_follow_the_population_and_the_observation_tells_mass_and_height():
    env = _env()
    for s in range(5):
        obs, info = env.reset(options={"patient_seed": s})
        p = env.patient
        assert 1.5 <= p.height_m <= 2.0 and 18.0 <= p.mass_kg / p.height_m**2 <= 35.0 and 0.5 <= p.friction <= 1.2
        assert obs[-3] == pytest.approx(p.mass_kg / 75.0, rel=1e-6) and obs[-2] == pytest.approx(p.height_m / 1.75)
        assert obs[-1] == 0.0 and not obs[:7].any()
        assert info["patient"] == {"seed": s, "mass_kg": p.mass_kg, "height_m": p.height_m}  # mu stays hidden
        t, h = task.walk_seeds(s)
        assert t != h and (env.walk_seed, env.heldout_seed) == (t, h)
    assert task.patient(3) == task.patient(3) and task.patient(3) != task.patient(4)


def test_a_fall_ends_only_the_trial():
    env = _env()
    env.reset(options={"patient_seed": 0})
    obs, r, term, trunc, info = env.step(ALL_MIN)
    assert info["figures"]["fell"] == 1.0 and obs[5] == 1.0
    assert info["reward_fell"] == -task.OBJECTIVE_WEIGHTS["fell"] and r < -task.OBJECTIVE_WEIGHTS["fell"]
    assert not term and not trunc
    assert np.isnan(info["figures"]["stump_decel_g"]) and obs[0] == 5.0  # no stride measured: the worst value
    obs, r2, term, trunc, info = env.step(env.default_action())  # the visit goes on
    assert info["figures"]["fell"] == 0.0 and r2 > r and not term
    assert obs[7:14] == pytest.approx(env.default_action().astype(np.float32))


def test_the_visit_is_truncated_after_its_trials():
    env = _env(visit_trials=2)
    env.reset(options={"patient_seed": 1})
    assert env.step(np.zeros(7))[3] is False
    obs, _, _, trunc, info = env.step(np.zeros(7))
    assert trunc is True and info["trial"] == 2 and obs[-1] == 1.0
    with pytest.raises(RuntimeError, match="trials are walked; call reset"):
        env.step(np.zeros(7))


# ---- bad input -------------------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, match", [
    ({"params": ("stance_damping", "knee_stiffness")}, "unknown"),
    ({"params": ("load_on", "load_on")}, "each name once"),
    ({"params": ()}, "non-empty"),
    ({"params": "load_on"}, "non-empty list"),
    ({"visit_trials": 0}, "visit_trials"),
    ({"trial_seconds": -1.0}, "trial_seconds"),
    ({"patient_split": "validation"}, "patient_split"),
    ({"gait": "v9"}, "gait"),
    ({"render_mode": "rgb_array"}, "render_mode"),
])
def test_bad_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        _env(**kwargs)


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True, 2**63])
def test_bad_patient_seed_raises(seed):
    with pytest.raises(ValueError, match="patient seed"):
        _env().reset(options={"patient_seed": seed})


def test_bad_actions_and_order_raise():
    env = _env()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(7))
    env.reset(options={"patient_seed": 0})
    with pytest.raises(ValueError, match="ProsthesisTune: action must be finite"):
        env.step(np.full(7, np.nan))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="unknown"):
        env.reset(options={"mass_kg": 80.0})


def test_import_stays_light():
    code = ("import sys, gymnasium as gym, prosthesis_env\n"
            "env = gym.make('ProsthesisTune-v0')\n"
            "print(sorted(m for m in ('cma', 'optuna', 'torch', 'stable_baselines3') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
