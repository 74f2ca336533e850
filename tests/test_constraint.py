"""PPO-Lagrangian on the step SIs (agents/constraint.py): the multipliers' dual ascent, the bound
from the sized constant device, what a resume continues from, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

import gymnasium as gym  # noqa: E402

import prosthesis_env  # noqa: E402,F401
from prosthesis_agents.constraint import heel_strike_sis  # noqa: E402

LR = 100.0
RUN = {
    "env_id": "ProsthesisWalk-v1",
    "env_kwargs": {"asymmetry_weight": 5.0, "asymmetry_steps": 1},  # SIs from the second step on
    "n_envs": 2,
    "vec_env": "batched",
    "total_timesteps": 1536,  # 3 rollouts of 2 x 256 steps (2.56 s of walking each)
    "seed": 1,
    "eval_freq": 0,
    "eval_episodes": 1,
    "checkpoint_freq": 512,
    "ppo": {"n_steps": 256, "batch_size": 256, "n_epochs": 1},
    "constraint": {"enabled": True, "multiplier_lr": LR},
}


def _main(*args):
    from prosthesis_env.cli import main

    return main([str(a) for a in args])


def _check_ascent(rows, start_length, start_time, max_multiplier=200.0):
    lam = {"length": start_length, "time": start_time}
    for r in rows:
        for side in ("length", "time"):
            assert r[f"heel_strikes_{side}"] > 0
            want = float(np.clip(lam[side] + LR * (r[f"si_{side}"] - r[f"bound_{side}"]), 0.0, max_multiplier))
            assert r[f"lambda_{side}"] == pytest.approx(want, rel=1e-12)
            lam[side] = want
    return lam


def test_the_multipliers_ascend_on_the_constraint_and_a_resume_continues_them(tmp_path):
    cfg = tmp_path / "run.yaml"
    cfg.write_text(yaml.safe_dump(RUN), encoding="utf-8")
    out = tmp_path / "run"
    assert _main("train", "--config", cfg, "--out", out) == 0
    data = json.loads((out / "constraint.json").read_text())
    ref = data["constant_device"]
    assert 0.0 < ref["length"] < 0.5 and 0.0 < ref["time"] < 0.5  # the constant device's own |SI|s
    assert data["bound_length"] == pytest.approx(ref["length"] + 0.01)
    assert data["bound_time"] == pytest.approx(ref["time"] + 0.01)
    rows = data["rows"]
    assert [r["timesteps"] for r in rows] == [512, 1024, 1536]
    lam = _check_ascent(rows, 5.0, 5.0)
    assert any(r["lambda_length"] != 5.0 for r in rows)
    assert (out / "constraint.png").stat().st_size > 1000
    # a resume to 2048 takes its multipliers from the last row, not from the start value
    assert _main("train", "--config", cfg, "--out", out, "--resume", "--set", "total_timesteps=2048") == 0
    rows2 = json.loads((out / "constraint.json").read_text())["rows"]
    assert rows2[:3] == rows and [r["timesteps"] for r in rows2[3:]] == [2048]
    _check_ascent(rows2[3:], lam["length"], lam["time"])


def test_the_multipliers_reach_the_env_under_its_wrappers():
    env = gym.make("prosthesis_env:ProsthesisWalk-v1")
    env.get_wrapper_attr("set_asymmetry_weights")(12.0, 3.0)
    assert env.unwrapped.asymmetry_weight == 12.0 and env.unwrapped.asymmetry_time_weight == 3.0
    assert env.unwrapped._asymmetry((0.1, -0.2)) == pytest.approx(12.0 * 0.1 + 3.0 * 0.2)
    with pytest.raises(ValueError, match="asymmetry_weight"):
        env.unwrapped.set_asymmetry_weights(-1.0)
    env.close()


def test_heel_strike_sis_reads_a_strike_and_skips_the_rest():
    assert heel_strike_sis({"heel_strike": None, "step_length_si": 0.1}) is None
    assert heel_strike_sis({"heel_strike": float("nan")}) is None
    assert heel_strike_sis({"heel_strike": "r", "step_length_si": -0.1, "step_time_si": None}) == (0.1, None)
    assert heel_strike_sis({"heel_strike": 1.0, "step_length_si": float("nan"), "step_time_si": 0.05}) == (None, 0.05)


@pytest.mark.parametrize("patch,message", [
    ({"env_id": "ProsthesisDrop-v0", "env_kwargs": {}}, "constraint.enabled: ProsthesisDrop-v0 has no step-symmetry"),
    ({"constraint": {"enabled": True, "multiplier_lr": 0.0}}, "multiplier_lr: must be > 0"),
    ({"constraint": {"enabled": True, "bound_length": -0.1}}, "bound_length: must be a number >= 0"),
])
def test_bad_constraint_config_is_refused_before_anything_is_written(tmp_path, capsys, patch, message):
    cfg = tmp_path / "run.yaml"
    cfg.write_text(yaml.safe_dump({**RUN, **patch}), encoding="utf-8")
    out = tmp_path / "run"
    assert _main("train", "--config", cfg, "--out", out) == 2
    assert message in capsys.readouterr().err
    assert not (out / "constraint.json").exists() and not (out / "config.yaml").exists()
