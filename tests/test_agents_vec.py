"""agents/vec.py: the batched walking, knee and drop envs as an SB3 VecEnv (docs/vector.md), and
tiny ``prosthesis train`` runs on them (the walk's resumed)."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

import gymnasium as gym  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

import prosthesis_env  # noqa: E402,F401
from prosthesis_agents.config import RunPaths  # noqa: E402
from prosthesis_agents.vec import BatchedVecEnv, has_batched_env, infos_of_envs  # noqa: E402
from prosthesis_env.envs.walk_env import GaitMetricsAtEpisodeEnd  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
WALK = "prosthesis_env:ProsthesisWalk-v1"
KNEE = "prosthesis_env:ProsthesisKnee-v0"
DROP = "prosthesis_env:ProsthesisDrop-v0"
KW = {"randomize": {"mass_kg": [55.0, 100.0], "friction": [0.6, 1.0]}}  # inside the ranges that hold


@pytest.mark.parametrize("env_id,action_mode,keys", [
    (WALK, "both", ()),  # the registered default (prosthesis_env.WALK_TASK)
    (KNEE, "knee", ("reward_knee", "knee_damping_n_m_s_rad")),
])
def test_batched_vec_env_equals_dummy_vec_env(env_id, action_mode, keys):
    n, limit = 3, 40
    ours = BatchedVecEnv(gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                                      max_episode_steps=limit, autoreset_mode="SameStep", **KW))
    # a limit of the test's own: GaitMetricsAtEpisodeEnd gives the final metrics, as the batched env does
    ref = DummyVecEnv([lambda: GaitMetricsAtEpisodeEnd(gym.make(env_id, max_episode_steps=limit, **KW))
                       for _ in range(n)])
    assert ours.observation_space == ref.observation_space and ours.action_space == ref.action_space
    ours.seed(4)
    ref.seed(4)
    assert np.array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(100):
        a = rng.uniform(-1, 1, size=(n,) + ours.action_space.shape).astype(np.float32)
        (o1, r1, d1, i1), (o2, r2, d2, i2) = ours.step(a), ref.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2), t
        assert r1.dtype == r2.dtype
        for k in range(n):
            assert set(i1[k]) == set(i2[k]), (t, k)
            for key in ("reward_speed", "fell", "time_s", "TimeLimit.truncated", *keys):
                assert i1[k].get(key) == i2[k].get(key), (t, k, key)
            if d1[k]:
                assert np.array_equal(i1[k]["terminal_observation"], i2[k]["terminal_observation"])
                assert i1[k]["gait_metrics"] == i2[k]["gait_metrics"]
        ends += int(d1.sum())
    assert ends >= n  # episode ends were compared
    assert ours.get_attr("action_mode") == [action_mode] * n
    assert len(ours.env_method("gait_metrics", indices=[0])) == 1
    ours.close()
    ref.close()


@pytest.mark.parametrize("action_mode", ["damping", "both"])
def test_batched_drop_vec_env_equals_dummy_vec_env(action_mode):
    n, limit = 3, 30
    kw = {"action_mode": action_mode, "drop_height_range": (0.05, 0.3), "load_mass_range": (35.0, 60.0)}
    ours = BatchedVecEnv(gym.make_vec(DROP, num_envs=n, vectorization_mode="vector_entry_point",
                                      max_episode_steps=limit, autoreset_mode="SameStep", **kw))
    ref = DummyVecEnv([lambda: gym.make(DROP, max_episode_steps=limit, **kw) for _ in range(n)])
    assert ours.observation_space == ref.observation_space and ours.action_space == ref.action_space
    ours.seed(4)
    ref.seed(4)
    assert ours.reset().tobytes() == ref.reset().tobytes()
    assert ours.reset_infos == ref.reset_infos
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(150):
        a = rng.uniform(-1, 1, size=(n,) + ours.action_space.shape).astype(np.float32)
        (o1, r1, d1, i1), (o2, r2, d2, i2) = ours.step(a), ref.step(a)
        assert o1.tobytes() == o2.tobytes() and r1.tobytes() == r2.tobytes() and np.array_equal(d1, d2), t
        assert r1.dtype == r2.dtype
        for k in range(n):
            assert set(i1[k]) == set(i2[k]), (t, k)
            for key, want in i2[k].items():
                if key == "terminal_observation":
                    assert i1[k][key].tobytes() == want.tobytes(), (t, k)
                elif key != "episode":  # VecMonitor's, not here
                    assert i1[k][key] == want, (t, k, key)
        ends += int(d1.sum())
    assert ends >= 2 * n  # episode ends (over-compressions and time limits) were compared
    assert ours.get_attr("action_mode") == [action_mode] * n
    ours.close()
    ref.close()


def test_infos_of_envs_reads_the_masks():
    infos = {"a": np.array([1.0, 2.0]), "_a": np.array([True, False]),
             "m": {"x": np.array([None, 3], dtype=object), "_x": np.array([False, True])},
             "_m": np.array([True, True])}
    assert infos_of_envs(infos, 2) == [{"a": 1.0, "m": {}}, {"m": {"x": 3}}]


def test_which_envs_are_batched():
    assert has_batched_env("ProsthesisWalk-v1")
    assert has_batched_env("ProsthesisKnee-v0")
    assert has_batched_env("ProsthesisDrop-v0")


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "prosthesis_env.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def _tiny_batched_config(tmp_path, env_id: str, env_kwargs: dict):
    """A 256-step run config of ``env_id`` on the batched env (4 envs), evaluated every 128 steps."""
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump({
        "env_id": env_id, "env_kwargs": env_kwargs, "vec_env": "batched", "n_envs": 4,
        "total_timesteps": 256, "seed": 1, "eval_freq": 128, "eval_episodes": 1, "checkpoint_freq": 128,
        "ppo": {"n_steps": 32, "batch_size": 64, "n_epochs": 1},
    }), encoding="utf-8")
    return cfg


@pytest.mark.slow
def test_train_and_resume_on_the_batched_env(tmp_path):
    cfg = _tiny_batched_config(tmp_path, "ProsthesisWalk-v1", {})
    run = tmp_path / "run"
    r = _cli("train", "--config", cfg, "--out", run)
    assert r.returncode == 0, r.stdout + r.stderr
    r = _cli("train", "--out", run, "--resume", "--total-timesteps", 384)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "from step 256" in r.stdout
    p = RunPaths(run)
    assert json.loads(p.latest_checkpoint.read_text())["step"] == 384
    assert p.vecnormalize.is_file()
    assert [e["timesteps"] for e in json.loads(p.evaluations_json.read_text())] == [0, 128, 256, 384]


@pytest.mark.slow
def test_train_on_the_batched_drop_env(tmp_path):
    cfg = _tiny_batched_config(tmp_path, "ProsthesisDrop-v0", {"action_mode": "both"})
    run = tmp_path / "run"
    r = _cli("train", "--config", cfg, "--out", run)
    assert r.returncode == 0, r.stdout + r.stderr
    p = RunPaths(run)
    assert json.loads(p.latest_checkpoint.read_text())["step"] == 256
    assert [e["timesteps"] for e in json.loads(p.evaluations_json.read_text())] == [0, 128, 256]
