"""The ecosystem's conventions: numpy info values (torchrl), gait metrics under a user's own
TimeLimit, strict JSON from the commands, RecordVideo on the drop, the rl-baselines3-zoo file."""

from __future__ import annotations

import json
import pathlib
import re
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import yaml

import prosthesis_env  # registers the ids
from prosthesis_env import strict_json
from prosthesis_env.envs.walk_env import GAIT_METRIC_KEYS, ProsthesisWalkEnv

ROOT = pathlib.Path(__file__).resolve().parents[1]
ENV_IDS = prosthesis_env.ENV_IDS  # every id the package registers
NUMERIC = (np.floating, np.integer, np.bool_, np.ndarray)


def _check_numpy_values(info: dict, where: str) -> None:
    for key, val in info.items():
        if isinstance(val, dict) or val is None or isinstance(val, str):
            continue  # nested metrics, undefined values, messages
        assert isinstance(val, NUMERIC), f"{where}: info[{key!r}] is a {type(val).__name__}"
        assert not isinstance(val, (bool, int)) or isinstance(val, np.generic), (where, key)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_info_numbers_are_numpy_scalars(env_id):
    env = gym.make(env_id)
    _, info = env.reset(seed=0)
    _check_numpy_values(info, "reset")
    assert all(hasattr(v, "dtype") for v in info.values()), {k: type(v) for k, v in info.items()}
    for _ in range(5):
        _, _, _, _, info = env.step(env.action_space.sample())
        _check_numpy_values(info, "step")
    flag = "fell" if "fell" in info else "over_compressed"
    assert type(info[flag]) is np.bool_ and type(info["time_s"]) is np.float64
    env.close()


def test_walk_reset_info_flattens_the_randomised_draws():
    env = gym.make("ProsthesisWalk-v1", randomize={"mass_kg": [70.0, 80.0]})
    _, info = env.reset(seed=0)
    assert 70.0 <= info["randomized_mass_kg"] <= 80.0 and "randomized" not in info
    assert info["beta_range_n_s_m"].dtype == np.float64 and info["beta_range_n_s_m"].shape == (2,)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_torchrl_default_info_reader(env_id):
    """torchrl's GymEnv with its default info reader over every numeric info key of a step (the
    reader asks each value for its dtype: Python floats and bools failed)."""
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv
    from torchrl.envs.libs.gym import default_info_dict_reader

    probe = gym.make(env_id)
    probe.reset(seed=0)
    info = probe.step(probe.action_space.sample())[4]
    probe.close()
    keys = sorted(k for k, v in info.items() if isinstance(v, np.generic))
    assert {"reward_alive", "time_s"} <= set(keys) and ({"fell", "over_compressed"} & set(keys))
    env = GymEnv(env_id)
    env.set_info_dict_reader(default_info_dict_reader(keys))
    td = env.rollout(5)
    assert td.batch_size[0] == 5 and all(k in td["next"].keys() for k in keys)
    assert float(td["next", "time_s"][-1]) == pytest.approx(0.05)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_torchrl_default_info_reader_with_no_keys_named_through_numeric_info(env_id):
    """Every info key, no key named: torchrl asks each value for its dtype and stacks one shape
    per key, so None, messages, side names and the metrics dict go through NumericInfo."""
    pytest.importorskip("torchrl")
    import torch
    from torchrl.envs import GymWrapper
    from torchrl.envs.libs.gym import default_info_dict_reader

    from prosthesis_env.envs import NumericInfo

    env = GymWrapper(NumericInfo(gym.make(env_id)))
    env.set_info_dict_reader(default_info_dict_reader())
    td = env.rollout(250, break_when_any_done=False)
    nxt = td["next"]
    assert td.batch_size[0] == 250
    assert not nxt["physics_error"].any() and nxt["physics_error"].dtype.is_floating_point is False
    if env_id != "ProsthesisDrop-v0":
        # a random knee may not walk: the codes, and a step of each side on the powered knee
        codes = set(nxt["heel_strike"].unique().tolist())
        assert codes <= {0, 1, 2} and (env_id.startswith("ProsthesisKnee") or codes == {0, 1, 2})
        assert nxt["gait_metrics_fell"].dtype == torch.bool and nxt["gait_metrics_seconds"].max() <= 2.5
    env.close()


def python_blocks(path: pathlib.Path, containing: str = "") -> list[str]:
    """The fenced ``python`` code blocks of a Markdown file (those that contain ``containing``)."""
    text = path.read_text(encoding="utf-8")
    return [b for b in re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M) if containing in b]


TORCHRL_RECIPE_PAGES = (ROOT / "README.md", ROOT / "docs" / "ecosystem.md")


def test_the_torchrl_recipes_are_there():
    blocks = [b for page in TORCHRL_RECIPE_PAGES for b in python_blocks(page, "torchrl")]
    assert len(blocks) >= 3 and all("check_env_specs(env)" in b for b in blocks)


@pytest.mark.parametrize("page, index", [(page, i) for page in TORCHRL_RECIPE_PAGES
                                         for i in range(len(python_blocks(page, "torchrl")))],
                         ids=lambda v: v.name if isinstance(v, pathlib.Path) else str(v))
def test_the_torchrl_recipes_pass_check_env_specs_as_written(page, index):
    """The README's and docs/ecosystem.md's torchrl recipes, run as written (in a fresh interpreter:
    torchrl's GymEnv changes Gymnasium's registry for the rest of a process)."""
    pytest.importorskip("torchrl")
    code = python_blocks(page, "torchrl")[index]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, f"{page.name} block {index}:\n{code}\n{out.stderr[-3000:]}"
    assert "check_env_specs succeeded" in out.stdout + out.stderr


def test_numeric_info_mapping():
    from prosthesis_env.envs.numeric_info import numeric_info

    out = numeric_info({"physics_error": "lcp failed", "heel_strike": "sound", "step_length_si": None,
                        "fell": False, "steps": 3, "range": (1.0, 2.0),
                        "gait_metrics": {"distance_m": 1.5, "speed_m_s": None, "seconds": 2.0, "fell": True,
                                         "per_leg": {"stance_s": 0.6}}})
    assert out["physics_error"] is np.bool_(True) and out["heel_strike"] == 2 and np.isnan(out["step_length_si"])
    assert type(out["fell"]) is np.bool_ and type(out["steps"]) is np.int64 and out["range"].dtype == np.float64
    assert out["gait_metrics_distance_m"] == 1.5 and np.isnan(out["gait_metrics_speed_m_s"])
    assert type(out["gait_metrics_fell"]) is np.bool_ and np.isnan(out["gait_metrics_step_time_si"])
    assert not any(k.startswith("gait_metrics_per_leg") for k in out) and "gait_metrics" not in out
    with pytest.raises(TypeError, match="info\\['note'\\]"):
        numeric_info({"note": "text"})
    with pytest.raises(TypeError, match="batched info"):  # a vector env's info, not a single env's
        numeric_info({"physics_error": np.array([None, None], dtype=object), "fell": np.array([False, False])})


def test_gait_metrics_keys_under_a_users_own_time_limit():
    """The bare class under the user's TimeLimit, cut before the first metrics refresh: the
    documented keys (GAIT_METRIC_KEYS, seconds, fell) are all there."""
    env = gym.wrappers.TimeLimit(ProsthesisWalkEnv(), max_episode_steps=30)
    env.reset(seed=0)
    for _ in range(40):
        _, _, term, trunc, info = env.step(np.array([-1.0 / 3.0], np.float32))
        if term or trunc:
            break
    assert trunc and not term
    assert set(GAIT_METRIC_KEYS) | {"seconds", "fell"} <= set(info["gait_metrics"])
    fresh = env.unwrapped.gait_metrics()
    assert set(GAIT_METRIC_KEYS) | {"seconds", "fell"} <= set(fresh)
    assert fresh["seconds"] == pytest.approx(info["time_s"]) and fresh["fell"] is False
    env.close()


def test_strict_json_writes_null_for_non_finite():
    text = strict_json.dumps({"a": float("nan"), "b": [np.float64(np.inf), np.int64(3)], "c": np.bool_(True),
                              "d": np.array([1.0, np.nan]), "e": (1, None)})
    assert json.loads(text) == {"a": None, "b": [None, 3], "c": True, "d": [1.0, None], "e": [1, None]}
    assert "NaN" not in text and "Infinity" not in text


def _prosthesis(*args, timeout=300):
    script = pathlib.Path(sys.executable).with_name("prosthesis")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "prosthesis_env.cli"]
    out = subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def _strict_loads(text: str):
    def refuse(token):
        raise ValueError(f"non-strict JSON token {token}")

    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("args", [("drop", "--json"), ("drop", "--method", "lcp", "--json"),
                                  ("stand", "--seconds", "0.2", "--json")])
def test_commands_print_strict_json(args):
    _strict_loads(_prosthesis(*args))


def test_stand_json_writes_null_for_an_undefined_figure(monkeypatch, capsys):
    """An undefined figure (no support force measured: NaN) is printed null."""
    from prosthesis_env.cli import main
    from prosthesis_env.commands import stand

    monkeypatch.setattr(stand, "run_stand", lambda *a, **k: {"support_force_n": float("nan"),
                                                              "sim_s_per_wall_s": float("inf"),
                                                              "physics_error": None})
    assert main(["stand", "--json"]) == 0
    assert _strict_loads(capsys.readouterr().out) == {"support_force_n": None, "sim_s_per_wall_s": None,
                                                      "physics_error": None}


def test_drop_renders_rgb_array_frames():
    env = gym.make("ProsthesisDrop-v0", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (240, 320, 3) and first.dtype == np.uint8
    for _ in range(20):
        env.step(np.zeros(1, np.float32))
    later = env.render()
    assert later.shape == first.shape and not np.array_equal(first, later)  # the body moved
    env.close()
    from prosthesis_env.envs.drop_env import ProsthesisDropEnv

    with pytest.raises(ValueError, match="render_mode"):
        ProsthesisDropEnv(render_mode="human")


def test_drop_record_video(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.wrappers.RecordVideo(gym.make("ProsthesisDrop-v0", render_mode="rgb_array"), str(tmp_path),
                                   episode_trigger=lambda i: i == 0, disable_logger=True)
    env.reset(seed=0)
    for _ in range(30):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            break
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 0


# ---- rl-baselines3-zoo ---------------------------------------------------------------------------

ZOO = ROOT / "configs" / "zoo" / "ppo.yml"


def test_zoo_file_has_the_keys_the_zoo_reads():
    data = yaml.load(ZOO.read_text(encoding="utf-8"), Loader=yaml.SafeLoader)  # the zoo: yaml.UnsafeLoader
    for env_id in ENV_IDS:
        entry = data[env_id]
        assert env_id in gym.registry
        assert isinstance(entry["n_timesteps"], float | int) and entry["n_timesteps"] > 0
        assert entry["policy"] == "MlpPolicy"
        kwargs = entry["policy_kwargs"]
        assert isinstance(kwargs, str) and re.search(r"activation_fn=nn\.\w+", kwargs)
        assert re.fullmatch(r"lin_[0-9.e+-]+", str(entry["learning_rate"]))
        assert isinstance(entry["normalize"], (bool, str))
        gym.make(env_id, **entry.get("env_kwargs", {})).close()
    # the walk entry is the README's task: the quick start's reward (= the registered defaults)
    result = yaml.safe_load((ROOT / "configs" / "envs" / "quickstart.yaml").read_text(encoding="utf-8"))
    assert data["ProsthesisWalk-v1"]["env_kwargs"] == result["env_kwargs"]
    knee = yaml.safe_load((ROOT / "configs" / "envs" / "knee.yaml").read_text(encoding="utf-8"))
    assert data["ProsthesisKnee-v0"]["env_kwargs"] == knee["env_kwargs"]


@pytest.mark.slow
def test_zoo_trains_from_the_file(tmp_path):
    pytest.importorskip("rl_zoo3")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "ProsthesisWalk-v1",
           "--gym-packages", "prosthesis_env", "-conf", str(ZOO), "-n", "256", "--eval-freq", "-1",
           "--log-folder", str(tmp_path / "logs"), "--seed", "0", "--vec-env", "dummy",
           "-params", "n_steps:128", "batch_size:64", "n_epochs:1"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert list((tmp_path / "logs" / "ppo").glob("ProsthesisWalk-v1_*/ProsthesisWalk-v1.zip"))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_env_shares_the_base(env_id):
    """One base (envs/base.py): the render-mode check, render() without a mode, the action check,
    each naming its env."""
    from prosthesis_env.envs.base import ProsthesisEnv

    env = gym.make(env_id)
    u = env.unwrapped
    name = env_id.split("-")[0]
    assert isinstance(u, ProsthesisEnv) and u.env_name == name
    u.reset(seed=0)
    with pytest.warns(UserWarning, match=rf"{name}\.render\(\) called with render_mode=None"):
        assert u.render() is None
    with pytest.raises(ValueError, match=f"{name}: action must be finite"):
        u.step(np.full(u.action_space.shape, np.nan, np.float32))
    with pytest.raises(ValueError, match="render_mode: choose one of"):
        type(u)(render_mode="ascii")
    env.close()
