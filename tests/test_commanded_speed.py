"""The patient walks at a commanded speed: ``Walker.set_speed``, ``prosthesis walk --speed`` /
``--speed-profile`` and the walking envs' ``speed=`` argument."""

import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import prosthesis_env  # noqa: F401
from prosthesis_env.commands.walk import run_walk
from prosthesis_env.gait import controller as gc
from prosthesis_env.gait.walker import WalkConfig, Walker

SIMILAR = {"gait.similarity": 1.0, "gait.cadence_exponent": 0.5}


def test_set_speed_rewrites_the_gait_slots_only_and_survives_a_pickle():
    w = Walker(WalkConfig.load(overrides={"biped.prosthesis.kind": "semi_active", **SIMILAR}))
    w.reset()
    before = w.gp.copy()
    w.set_speed(1.4)
    assert w.speed_command == 1.4
    changed = {name for name, i in gc.P.items() if w.gp[i] != before[i]}
    assert changed == {"v_target", "step_time", "swing_time", "max_loading_time", "max_preswing_time"}
    assert w.gp[gc.I_SEMI_ACTIVE] == 1.0  # the device's slots kept
    assert pickle.loads(pickle.dumps(w)).speed_command == 1.4
    for bad in (0.1, 3.0, float("nan"), "fast"):
        with pytest.raises(ValueError, match="commanded walking speed"):
            w.set_speed(bad)


@pytest.mark.parametrize("v", [1.0, 1.4])
def test_the_patient_walks_near_the_commanded_speed(v):
    m, *_ = run_walk(12.0, overrides=SIMILAR, speed=v)
    assert not m["fell"]
    assert m["speed_m_s"] == pytest.approx(v, rel=0.06)


def test_a_speed_profile_changes_the_speed_during_the_walk():
    m, w, *_ = run_walk(15.0, overrides=SIMILAR, speed=1.0, speed_profile=[(5.0, 1.4), (10.0, 0.9)])
    assert not m["fell"] and w.speed_command == 0.9
    sig = w.signals(["time", "com_x"])
    t, x = sig["time"], sig["com_x"]
    fast = (x[(t >= 9.9)][0] - x[(t >= 7.0)][0]) / 2.9
    slow = (x[-1] - x[(t >= 12.5)][0]) / (t[-1] - 12.5)
    assert fast > slow + 0.2


def test_the_cli_takes_a_speed_and_refuses_a_bad_one():
    run = [sys.executable, "-m", "prosthesis_env.cli", "walk", "--seconds", "1"]
    bad = subprocess.run(run + ["--speed-profile", "5:9"], capture_output=True, text=True)
    assert bad.returncode == 2 and "commanded walking speed" in bad.stderr and "Traceback" not in bad.stderr
    bad = subprocess.run(run + ["--speed-profile", "x:1.0"], capture_output=True, text=True)
    assert bad.returncode == 2 and "expected T:V" in bad.stderr


def test_the_env_draws_its_speed_at_each_reset():
    e = gym.make("ProsthesisWalk-v1", speed=[0.9, 1.3])
    seen = {e.reset(seed=s)[1]["target_speed_m_s"] for s in range(5)}
    assert len(seen) == 5 and all(0.9 <= v <= 1.3 for v in seen)
    assert e.reset(seed=2)[1]["target_speed_m_s"] == e.reset(seed=2)[1]["target_speed_m_s"]
    assert e.unwrapped.walker.speed_command == e.reset(seed=2)[1]["target_speed_m_s"]
    fixed = gym.make("ProsthesisWalk-v1", speed=1.1)
    assert fixed.reset(seed=0)[1]["target_speed_m_s"] == 1.1
    with pytest.raises(ValueError, match="speed"):
        gym.make("ProsthesisWalk-v1", speed=[1.3, 0.9])
    # no speed: the walk of the config, as before (no draw is taken from the env's generator)
    a, b = gym.make("ProsthesisWalk-v1"), gym.make("ProsthesisWalk-v1", speed=None)
    assert np.array_equal(a.reset(seed=1)[0], b.reset(seed=1)[0])
