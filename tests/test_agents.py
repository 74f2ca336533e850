"""agents/: ``prosthesis train`` / ``prosthesis evaluate`` end to end, with tiny budgets in tmp dirs.

The scripts run as subprocesses (``python -m prosthesis_env.cli``), like a user runs them: train a
few hundred steps over two SubprocVecEnv workers, evaluate the saved run (its table checked against
an episode run by hand), resume it, ``kill -9`` a run mid-training and resume it, refuse bad
configs with exit status 2 naming the field.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import pickle
import shutil
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

import gymnasium as gym  # noqa: E402

import prosthesis_env  # noqa: E402,F401
from prosthesis_agents.baselines import make_baseline, paper_action  # noqa: E402
from prosthesis_agents.config import ConfigError, RunPaths, load_run_config, validate_env  # noqa: E402
from prosthesis_agents.evaluate import format_table, record_video, run_episodes, summarize  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
DROP = "ProsthesisDrop-v0"

# 2 workers x 64 steps = 128 steps per rollout; 3 rollouts; a checkpoint and an evaluation each 128.
TINY = {
    "env_id": DROP,
    "n_envs": 2,
    "total_timesteps": 384,
    "seed": 3,
    "eval_freq": 128,
    "eval_episodes": 2,
    "checkpoint_freq": 128,
    "keep_checkpoints": 2,
    "ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 2},
}


def _cli(*args, timeout=180, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "prosthesis_env.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout, **kw)


def _write_config(path: pathlib.Path, data: dict) -> pathlib.Path:
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def _check_files_intact(root: pathlib.Path, allow_temporaries: bool = False) -> None:
    """Every file of a run folder is complete: JSON parses, zips open, pickles load, PNGs have
    their signature.  Temporaries (``.NAME.XXXX.tmp``, never read) only after a kill."""
    from stable_baselines3.common.save_util import load_from_zip_file

    temporaries = [p for p in root.rglob(".*.tmp")]
    assert allow_temporaries or not temporaries, temporaries
    for p in root.rglob("*"):
        if p.name.startswith(".") or not p.is_file() or p.parent.name == "tensorboard":
            continue
        if p.suffix == ".json":
            json.loads(p.read_text())
        elif p.suffix == ".zip":
            assert zipfile.is_zipfile(p), p
            load_from_zip_file(p, device="cpu")
        elif p.suffix == ".pkl":
            with open(p, "rb") as fh:
                pickle.load(fh)
        elif p.suffix == ".pt":  # the safe form: data only (prosthesis_agents.safe_format)
            from prosthesis_agents.safe_format import load_weights

            load_weights(p)
        elif p.suffix == ".npz":
            with np.load(p, allow_pickle=False) as z:
                assert "obs_mean" in z.files, p
        elif p.suffix in (".yaml", ".csv", ".txt"):
            p.read_text()
        elif p.suffix == ".png":
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", p


def _num_timesteps(zip_path: pathlib.Path) -> int:
    from stable_baselines3.common.save_util import load_from_zip_file

    data, _, _ = load_from_zip_file(zip_path, device="cpu", load_data=True)
    return int(data["num_timesteps"])


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    """One tiny training run (2 SubprocVecEnv workers), shared by the tests that read it."""
    tmp = tmp_path_factory.mktemp("agents")
    cfg = _write_config(tmp / "tiny.yaml", TINY)
    run = tmp / "run"
    r = _cli("train", "--config", cfg, "--out", run)
    assert r.returncode == 0, r.stdout + r.stderr
    (tmp / "train_stdout.txt").write_text(r.stdout, encoding="utf-8")
    return run


# ---- configuration -------------------------------------------------------------------------------


def test_ppo_hyperparameters_are_resolved_zoo_style(tmp_path):
    cfg, notes = load_run_config(ROOT / "configs" / "envs" / "drop.yaml")
    zoo = yaml.safe_load((ROOT / "configs" / "ppo.yaml").read_text())
    assert cfg.env_id == DROP and cfg.ppo.n_steps == zoo[DROP]["n_steps"]  # the env id's entry
    assert any("ppo.yaml [ProsthesisDrop-v0]" in n for n in notes)
    cfg, _ = load_run_config(ROOT / "configs" / "envs" / "drop.yaml",
                             {"ppo.learning_rate": "1e-4", "env_kwargs.alive_weight": 0.2, "n_envs": 1})
    assert cfg.ppo.learning_rate == 1e-4 and cfg.env_kwargs["alive_weight"] == 0.2 and cfg.n_envs == 1
    # an env id without an entry takes `default`
    (tmp_path / "ppo.yaml").write_text("default: {n_steps: 32, batch_size: 16}\nOther-v0: {n_steps: 8}\n")
    run_cfg = _write_config(tmp_path / "run.yaml", {"env_id": DROP})
    cfg, _ = load_run_config(run_cfg)
    assert (cfg.ppo.n_steps, cfg.ppo.batch_size) == (32, 16)


@pytest.mark.parametrize(
    "override, field",
    [
        ("bogus_key=1", "bogus_key"),
        ("n_envs=-2", "n_envs"),
        ("ppo.lerning_rate=0.1", "ppo.lerning_rate"),
        ("env_kwargs.alive_weight=abc", "env_kwargs.alive_weight"),
    ],
)
def test_bad_config_is_refused_naming_the_field(tmp_path, override, field):
    cfg = _write_config(tmp_path / "tiny.yaml", TINY)
    r = _cli("train", "--config", cfg, "--out", tmp_path / "run", "--set", override, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "configuration error" in r.stderr and field in r.stderr, r.stderr
    assert not (tmp_path / "run").exists()  # nothing written for a refused config


def test_bad_config_file_key(tmp_path):
    cfg = _write_config(tmp_path / "bad.yaml", {**TINY, "n_env": 2})
    r = _cli("train", "--config", cfg, "--out", tmp_path / "run", timeout=60)
    assert r.returncode == 2 and "'n_env'" in r.stderr, r.stderr
    with pytest.raises(ConfigError, match="env_kwargs: unknown key 'nope'"):
        validate_env(DROP, {"nope": 1})


# ---- classical controllers -----------------------------------------------------------------------


def test_constant_controller_is_the_papers_beta():
    env = gym.make(DROP)
    a = paper_action(env)
    assert a.shape == (1,) and a[0] == pytest.approx(-1.0 / 3.0, abs=5e-3)
    dp = env.unwrapped.damper_params
    beta = dp.beta_min + (a[0] + 1.0) / 2.0 * (dp.beta_max - dp.beta_min)
    assert beta == pytest.approx(env.unwrapped.params.beta_value, rel=1e-6)  # ≈ 1 022.9 N·s/m
    pol = make_baseline("constant", env)
    obs, _ = env.reset(seed=0)
    assert np.array_equal(pol.predict(obs)[0], a)
    with pytest.raises(ConfigError, match="not defined"):
        make_baseline("nope", env)
    fsm = make_baseline("fsm", env)
    fsm.reset()
    assert fsm.predict(obs)[0].shape == (1,) and fsm.phase == "swing"


@pytest.mark.parametrize("name", ["constant", "fsm"])
def test_classical_walk_device_is_sized_for_each_episodes_patient(name):
    """A randomised env draws a new patient at each reset: the classical device is refitted to it
    (its design k and β, as a prosthetist sizes it), not kept at the patient it was built for."""
    env = gym.make("prosthesis_env:ProsthesisWalk-v1", randomize={"mass_kg": [100.0, 130.0]})
    u = env.unwrapped
    pol = make_baseline(name, env)  # built before any reset: the default patient's design
    built_for = (pol.controller.k, pol.controller.beta) if name == "constant" else (
        pol.controller.k_design, pol.controller.beta_design)
    designs = []
    for seed in (0, 1):
        env.reset(seed=seed)
        pol.reset()
        c = pol.controller
        got = (c.k, c.beta) if name == "constant" else (c.k_design, c.beta_design)
        assert got == pytest.approx((u.k_design, u.beta_design), rel=1e-12)
        designs.append(got)
    assert designs[0] != designs[1] and built_for not in designs  # two other patients were drawn
    env.close()


class _FakeWalk(gym.Env):
    """Ends with a gait_metrics dict and a fall flag, to check the aggregation is generic."""

    observation_space = gym.spaces.Box(-1, 1, (2,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        self.fall = bool(seed % 2)
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.t += 1
        done = self.t == 3
        info = {"reward_alive": 1.0, "reward_effort": -0.5 * float(action[0]) ** 2, "fell": done and self.fall,
                "physics_error": None}
        if done:
            info["gait_metrics"] = {"distance_m": 2.0 * self.t, "step_time_si": 0.1, "n_strides": 3,
                                    "label": "not a number", "per_leg": {"stance_s": 0.6}}
        return np.zeros(2, np.float32), 1.0 - 0.5 * float(action[0]) ** 2, done, False, info


def test_aggregation_is_generic_over_reward_terms_and_gait_metrics():
    class Half:
        def predict(self, obs, deterministic=True):
            return np.array([0.5], np.float32), None

    res = run_episodes(_FakeWalk(), Half(), 4, seed=10)
    s = summarize(res)
    assert s["failures"]["count"] == 2 and s["physics_errors"]["count"] == 0
    assert s["return"]["mean"] == pytest.approx(3 * (1 - 0.125))
    assert s["reward_terms"]["reward_effort"]["mean"] == pytest.approx(-3 * 0.125)
    assert set(s["metrics"]) == {"distance_m", "step_time_si", "n_strides", "per_leg.stance_s"}
    table = format_table({"half": s})
    assert "distance_m" in table and "2/4" in table and "reward_effort" in table


def test_one_number_format_for_every_table():
    # evaluate's, the sweep's and the quick start's cells: 1 decimal from 100 up, else 3; an sd or
    # an interval bound takes its mean's decimals
    from prosthesis_agents.episodes import format_number

    assert [format_number(x) for x in (1286.24, 988.845, -150.0, 99.9994, 0.67215, None)] == [
        "1286.2", "988.8", "-150.0", "99.999", "0.672", "-"]
    assert format_number(45.33, like=1286.2) == "45.3" and format_number(0.05, like=0.6) == "0.050"


class _NoRender(gym.Env):
    metadata = {"render_modes": [], "render_fps": 25}
    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, render_mode=None):
        if render_mode is not None:
            raise ValueError(f"render_mode: this environment does not render, got {render_mode!r}")

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        return np.zeros(1, np.float32), 0.0, True, False, {}


def test_video_is_skipped_with_a_clear_message(tmp_path):
    """An env that does not render (the drop renders since rgb_array came to it: a stand-in)."""
    if "AgentsTestNoRender-v0" not in gym.registry:
        gym.register("AgentsTestNoRender-v0", entry_point=_NoRender)
    const = type("C", (), {"predict": lambda self, o, deterministic=True: (np.zeros(1, np.float32), None)})()
    why = record_video("AgentsTestNoRender-v0", {}, const, 0, tmp_path / "v.mp4")
    assert why is not None and "does not render" in why and not (tmp_path / "v.mp4").exists()


def test_the_drop_is_filmed(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.make(DROP)
    assert record_video(DROP, {}, make_baseline("constant", env), 0, tmp_path / "v.mp4") is None
    assert (tmp_path / "v.mp4").stat().st_size > 0


class _FakeRender(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}
    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, render_mode=None):
        self.render_mode = render_mode

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        return np.zeros(1, np.float32), 0.0, self.t == 4, False, {}

    def render(self):
        return np.full((8, 8, 3), self.t, np.uint8)


def test_video_streams_the_rendered_frames(tmp_path, monkeypatch):
    import prosthesis_agents.evaluate as ev
    import prosthesis_agents.media as media

    if "AgentsTestRender-v0" not in gym.registry:
        gym.register("AgentsTestRender-v0", entry_point=_FakeRender)
    frames, closed = [], []

    def fake_writer(path, fps):
        assert fps == 25 and pathlib.Path(path).parent == tmp_path
        return frames.append, lambda: (pathlib.Path(path).write_bytes(b"mp4"), closed.append(True))

    monkeypatch.setattr(media, "_mp4_writer", lambda: fake_writer)  # record_video's room
    const = type("C", (), {"predict": lambda self, o, deterministic=True: (np.zeros(1, np.float32), None)})()
    assert ev.record_video("AgentsTestRender-v0", {}, const, 0, tmp_path / "v.mp4") is None
    assert [int(f[0, 0, 0]) for f in frames] == [0, 1, 2, 3, 4] and closed == [True]
    assert (tmp_path / "v.mp4").read_bytes() == b"mp4"


# ---- train, evaluate, resume, kill -9 ------------------------------------------------------------


def test_train_prints_where_the_time_went(trained_run):
    import re

    out = (trained_run.parent / "train_stdout.txt").read_text(encoding="utf-8")
    m = re.search(r"time split of (\d+) s: rollouts (\d+) s \(envs (\d+) s, policy forward \+ buffer (\d+) s\), "
                  r"PPO updates (\d+) s, evaluations \+ checkpoints (\d+) s", out)
    assert m, out
    total, roll, env, pol, upd, ev = map(int, m.groups())
    assert abs(roll + upd + ev - total) <= 2 and abs(env + pol - roll) <= 1  # whole seconds, rounded


def test_train_writes_a_complete_run_folder(trained_run):
    p = RunPaths(trained_run)
    for f in (p.model, p.vecnormalize, p.best_model, p.best_vecnormalize, p.config, p.command,
              p.evaluations_json, p.evaluations_csv, p.curve, p.latest_checkpoint):
        assert f.is_file(), f
    _check_files_intact(trained_run)
    assert _num_timesteps(p.model) == 384
    manifest = json.loads(p.latest_checkpoint.read_text())
    assert manifest["step"] == 384
    assert len(list(p.checkpoints.glob("ckpt_*.zip"))) == TINY["keep_checkpoints"]  # rolling
    evals = json.loads(p.evaluations_json.read_text())
    assert [e["timesteps"] for e in evals] == [0, 128, 256, 384]
    assert "prosthesis train --config" in p.command.read_text()
    # the resolved config reloads to the same run config
    again, _ = load_run_config(p.config)
    stored = yaml.safe_load(p.config.read_text())
    assert again.to_dict() == {**stored, "ppo_hyperparams": None}


def _hand_episode(env, act, seed):
    """One episode by hand: the return and every reward_* term summed."""
    obs, _ = env.reset(seed=seed)
    ret, terms, done = 0.0, {}, False
    while not done:
        obs, r, term, trunc, info = env.step(act(obs))
        ret += r
        for k, v in info.items():
            if k.startswith("reward_"):
                terms[k] = terms.get(k, 0.0) + v
        done = term or trunc
    return ret, terms


def test_evaluate_table_matches_a_hand_run_episode(trained_run, tmp_path):
    from stable_baselines3 import PPO

    plot = tmp_path / "eval.png"
    r = _cli("evaluate", trained_run, "--controller", "constant", "--episodes", 2, "--seed", 7, "--json",
             "--plot", plot, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    out = json.loads(r.stdout)
    assert out["env_id"] == DROP and out["deterministic"] is True
    agent, const = out["policies"][trained_run.name], out["policies"]["constant"]
    assert plot.read_bytes()[:4] == b"\x89PNG"
    # the same policy by hand: SB3 model + its VecNormalize statistics, seeds 7 and 8
    model = PPO.load(trained_run / "model.zip", device="cpu")
    with open(trained_run / "vecnormalize.pkl", "rb") as fh:
        vn = pickle.load(fh)
    env = gym.make(DROP)
    hand_returns = []
    for i, ep in enumerate(agent["per_episode"]):
        ret, terms = _hand_episode(env, lambda o: model.predict(vn.normalize_obs(o), deterministic=True)[0], 7 + i)
        hand_returns.append(ret)
        assert ep["seed"] == 7 + i and ep["return"] == pytest.approx(ret, rel=1e-9, abs=1e-12)
        assert ep["reward_terms"].keys() == terms.keys()
        for k, v in terms.items():
            assert ep["reward_terms"][k] == pytest.approx(v, rel=1e-9, abs=1e-12), k
    assert agent["return"]["mean"] == pytest.approx(np.mean(hand_returns), rel=1e-9)
    assert agent["return"]["sd"] == pytest.approx(np.std(hand_returns, ddof=1), rel=1e-9)
    a = paper_action(env)
    ret0, terms0 = _hand_episode(env, lambda o: a, 7)
    assert const["per_episode"][0]["return"] == pytest.approx(ret0, rel=1e-9)
    assert const["reward_terms"]["reward_deceleration"]["mean"] == pytest.approx(
        np.mean([e["reward_terms"]["reward_deceleration"] for e in const["per_episode"]]), rel=1e-12)
    peak = const["metrics"]["peak_stump_decel_g"]
    assert peak["n"] == 2 and math.isfinite(peak["mean"]) and peak["mean"] > 0
    # the table form carries the same rows
    t = _cli("evaluate", trained_run, "--controller", "constant", "--episodes", 2, "--seed", 7, timeout=120)
    assert t.returncode == 0 and "peak_stump_decel_g" in t.stdout and "reward_settling" in t.stdout
    assert f"{agent['return']['mean']:.3f}" in t.stdout


def test_resume_continues_the_step_counter(trained_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    r = _cli("train", "--out", run, "--resume", "--total-timesteps", 640)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "from step 384" in r.stdout
    p = RunPaths(run)
    _check_files_intact(run)
    assert _num_timesteps(p.model) == 640 and json.loads(p.latest_checkpoint.read_text())["step"] == 640
    steps = [e["timesteps"] for e in json.loads(p.evaluations_json.read_text())]
    assert steps == [0, 128, 256, 384, 512, 640]
    assert p.command.read_text().count("prosthesis train") == 2
    assert yaml.safe_load(p.config.read_text())["total_timesteps"] == 640


def test_resume_of_a_finished_run_trains_nothing(trained_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    r = _cli("train", "--out", run, "--resume")
    assert r.returncode == 0, r.stdout + r.stderr
    p = RunPaths(run)
    _check_files_intact(run)
    assert _num_timesteps(p.model) == 384
    assert [e["timesteps"] for e in json.loads(p.evaluations_json.read_text())] == [0, 128, 256, 384]


def test_kill_9_mid_run_then_resume(tmp_path):
    cfg = _write_config(tmp_path / "long.yaml", {**TINY, "n_envs": 1, "total_timesteps": 1_000_000,
                                                 "eval_freq": 0, "checkpoint_freq": 64,
                                                 "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 1}})
    run = tmp_path / "run"
    p = RunPaths(run)
    proc = subprocess.Popen([sys.executable, "-m", "prosthesis_env.cli", "train", "--config", str(cfg),
                             "--out", str(run)], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            m = p.read_latest_checkpoint()
            if m is not None and m["step"] >= 256:
                break
            assert proc.poll() is None, "training exited early"
            time.sleep(0.05)
        else:
            pytest.fail("no checkpoint within 120 s")
        time.sleep(0.3)  # somewhere mid-run: during a rollout, an update or a checkpoint write
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    _check_files_intact(run, allow_temporaries=True)
    manifest = p.read_latest_checkpoint()
    step = manifest["step"]
    assert step >= 256 and _num_timesteps(p.checkpoints / manifest["model"]) == step
    assert not p.model.exists()  # never finished
    assert json.loads(p.lock.read_text())["pid"] == proc.pid  # left behind by the kill
    r = _cli("train", "--out", run, "--resume", "--total-timesteps", step + 128)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"from step {step}" in r.stdout
    assert f"taking over the stale lock {p.lock}: pid {proc.pid}" in r.stderr and not p.lock.exists()
    assert _num_timesteps(p.model) == step + 128
    _check_files_intact(run)


def test_run_folder_json_is_strict(tmp_path):
    """Run-folder JSON (evaluations, best model, baselines) is strict JSON: NaN is written null."""
    import json

    from prosthesis_agents.config import atomic_write_json

    path = tmp_path / "e.json"
    atomic_write_json(path, [{"timesteps": 0, "mean_return": 1.5, "step_length_si": float("nan")}])

    def refuse(c):
        raise ValueError(c)

    assert json.loads(path.read_text(), parse_constant=refuse) == [
        {"timesteps": 0, "mean_return": 1.5, "step_length_si": None}]


# ---- run folders: transactions and the lock ------------------------------------------------------


def _folder_hashes(root: pathlib.Path) -> dict[str, str]:
    """Every file under ``root`` (relative path -> sha256) and every folder (-> "dir")."""
    import hashlib

    return {str(p.relative_to(root)): ("dir" if p.is_dir() else "fifo" if p.is_fifo()
                                       else hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(root.rglob("*"))}


def _main(*args) -> tuple[int, str, str]:
    """``prosthesis ARGS`` in this process (fast: torch is imported once): (status, stdout, stderr)."""
    import contextlib
    import io

    from prosthesis_env.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:  # argparse
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


@pytest.mark.parametrize(
    "args, named",
    [
        (["--config", ROOT / "configs" / "envs" / "walk.yaml"], "env_id: 'ProsthesisDrop-v0' -> 'ProsthesisWalk-v0'"),
        (["--config", ROOT / "configs" / "envs" / "drop.yaml"], "seed: 3 -> 0"),
        (["--set", "ppo.net_arch=[32]"], "ppo.net_arch: [64, 64] -> [32]"),
        (["--set", "vecnormalize.enabled=false"], "vecnormalize.enabled: True -> False"),
        (["--set", "ppo.gamma=0.9"], "ppo.gamma"),
        (["--set", "env_kwargs.action_mode=both"], "action space is Box(-1.0, 1.0, (2,), float32)"),
    ],
)
def test_a_refused_resume_leaves_the_folder_as_it_was(trained_run, tmp_path, args, named):
    """The issue's case: a resume with another env / spaces / network / VecNormalize is refused
    naming the difference, every file byte for byte as before, and the run still evaluates."""
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    before = _folder_hashes(run)
    rc, out, err = _main("train", "--out", run, "--resume", *args)
    assert rc == 2 and named in err and "Traceback" not in err, err
    assert _folder_hashes(run) == before
    if args[0] == "--config" and "walk" in str(args[1]):
        rc, out, err = _main("evaluate", run, "--episodes", 1)  # the folder still evaluates
        assert rc == 0 and f"{run / 'model.pt'} + vecnormalize.npz" in out, err
        # without config.yaml the saved model itself is the reference: its observation space
        (run / "config.yaml").unlink()
        before = _folder_hashes(run)
        rc, _, err = _main("train", "--out", run, "--resume", *args)
        assert rc == 2 and "observation space" in err and "ckpt_0000000384.pt" in err, err
        assert _folder_hashes(run) == before


def test_config_changes_name_every_leaf_and_refuse_the_model_keys():
    from prosthesis_agents.config import RunConfig, config_changes, refused_on_resume

    base = RunConfig().to_dict()
    new = {**base, "total_timesteps": 5, "env_kwargs": {"damper": {"tau_s": 0.02}},
           "ppo": {**base["ppo"], "net_arch": [32], "learning_rate": 1e-4}}
    changes = config_changes(base, new)
    assert changes == {"env_kwargs.damper.tau_s": ("(unset)", 0.02), "ppo.learning_rate": (3e-4, 1e-4),
                       "ppo.net_arch": ([64, 64], [32]), "total_timesteps": (100_000, 5)}
    assert refused_on_resume(changes) == ["ppo.net_arch: [64, 64] -> [32]"]
    older = {k: v for k, v in base.items() if k != "torch_threads"}  # written before the field existed
    assert config_changes(older, base) == {} and config_changes({**base, "ppo_hyperparams": "x.yaml"}, base) == {}


def test_a_resume_changes_only_the_allowed_keys_and_records_them(trained_run, tmp_path):
    from stable_baselines3 import PPO

    from prosthesis_agents.config import RESUMABLE_KEYS

    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    assert {"total_timesteps", "eval_freq", "ppo.learning_rate", "ppo.lr_schedule"} <= set(RESUMABLE_KEYS)
    assert "ppo.net_arch" not in RESUMABLE_KEYS and "env_id" not in RESUMABLE_KEYS
    import prosthesis_agents.train as train_module

    readme = (ROOT / "README.md").read_text().split("### Run folders", 1)[1].split("\n## ", 1)[0]
    for key in RESUMABLE_KEYS:  # the docs list exactly what the code allows
        assert f"``{key}``" in train_module.__doc__ and f"`{key}`" in readme, key
    rc, _, err = _main("train", "--out", run, "--resume", "--config", ROOT / "configs" / "envs" / "walk.yaml")
    assert rc == 2 and "env_id" in err, err  # refused first: the folder still resumes below
    r = _cli("train", "--out", run, "--resume", "--total-timesteps", 512, "--set", "ppo.learning_rate=5e-4",
             "--set", "eval_freq=0")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "from step 384" in r.stdout and "changed eval_freq: 128 -> 0" in r.stdout
    p = RunPaths(run)
    history = json.loads(p.history.read_text())
    assert [h["resume"] for h in history] == [False, True] and history[1]["from_step"] == 384
    assert history[1]["changed"] == {"eval_freq": {"from": 128, "to": 0},
                                     "ppo.learning_rate": {"from": 1e-3, "to": 5e-4},
                                     "total_timesteps": {"from": 384, "to": 512}}
    stored = yaml.safe_load(p.config.read_text())
    assert stored["ppo"]["learning_rate"] == 5e-4 and stored["total_timesteps"] == 512
    model = PPO.load(p.model, device="cpu")
    assert model.num_timesteps == 512
    assert model.lr_schedule(1.0) == pytest.approx(5e-4)  # linear schedule from the new start value
    assert not p.lock.exists()


def _lock_config(tmp_path, total):
    return _write_config(tmp_path / "one.yaml", {**TINY, "n_envs": 1, "total_timesteps": total, "eval_freq": 0,
                                                 "eval_episodes": 1, "checkpoint_freq": 0,
                                                 "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 1}})


def test_one_trainer_per_folder_and_sigterm_releases_the_lock(tmp_path):
    import socket

    cfg = _lock_config(tmp_path, 10_000_000)
    run = tmp_path / "run"
    p = RunPaths(run)
    proc = subprocess.Popen([sys.executable, "-m", "prosthesis_env.cli", "train", "--config", str(cfg),
                             "--out", str(run)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.time() + 120
        while not (p.lock.is_file() and p.history.is_file()):  # past its checks: training
            assert proc.poll() is None and time.time() < deadline, proc.communicate()
            time.sleep(0.05)
        lock = json.loads(p.lock.read_text())
        assert lock["pid"] == proc.pid and lock["host"] == socket.gethostname() and lock["started"]
        for args in (["--resume"], ["--config", cfg]):
            rc, _, err = _main("train", "--out", run, *args)
            assert rc == 2, err
            assert f"in use by another trainer (pid {proc.pid} on {socket.gethostname()}" in err, err
        assert json.loads(p.lock.read_text()) == lock
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted; continue with" in err and "Traceback" not in err, err
    assert not p.lock.exists()


def test_a_stale_lock_is_taken_over_and_a_foreign_one_refused(tmp_path):
    import socket

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    run = tmp_path / "run"
    run.mkdir()
    lock = RunPaths(run).lock
    lock.write_text(json.dumps({"pid": 123456789, "host": "another-host", "started": "x"}))
    rc, _, err = _main("train", "--config", _lock_config(tmp_path, 64), "--out", run)
    assert rc == 2 and "pid 123456789 on another-host" in err and f"delete {lock}" in err, err
    assert sorted(os.listdir(run)) == ["train.lock"]
    lock.write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(), "started": "x"}))
    r = _cli("train", "--config", _lock_config(tmp_path, 64), "--out", run)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"taking over the stale lock {lock}: pid {dead.pid} on {socket.gethostname()}" in r.stderr
    assert not lock.exists() and RunPaths(run).model.is_file()


# ---- bad input: one line, exit 2, nothing written ------------------------------------------------


def _truncate(path: pathlib.Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 3])


def _pickle_to(path: pathlib.Path, obj) -> None:
    with open(path, "wb") as fh:
        pickle.dump(obj, fh)


def _other_shape_statistics(path: pathlib.Path) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from prosthesis_agents.safe_format import save_statistics

    save_statistics(VecNormalize(DummyVecEnv([_FakeWalk])), path)  # observations of shape (2,)


def _each(run: pathlib.Path, pattern: str, damage) -> None:
    for p in sorted((run / "checkpoints").glob(pattern)):
        damage(p)


def _pickles_only(run: pathlib.Path) -> None:
    """The run folder as an older version wrote it: SB3's pickles only."""
    for p in list(run.rglob("*.pt")) + list(run.rglob("*.npz")):
        p.unlink()


def _ckpt(run: pathlib.Path, suffix: str) -> pathlib.Path:
    return run / "checkpoints" / f"ckpt_0000000384{suffix}"


def _alias_bomb(path: pathlib.Path) -> None:
    """Ten levels of nine-way aliases (9**10 values once expanded), then a valid config."""
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    path.write_text("\n".join(lines) + "\nenv_id: ProsthesisDrop-v0\n")


def _deep(path: pathlib.Path, depth: int = 100_000) -> None:
    path.write_text("env_kwargs: " + "[" * depth + "]" * depth + "\n")


# (id, setup(run folder, tmp dir), arguments with RUN / TMP placeholders, text the error must name)
BAD_INPUTS = [
    ("binary-yaml", lambda run, tmp: (tmp / "bin.yaml").write_bytes(bytes(range(256)) * 4),
     ["train", "--config", "TMP/bin.yaml", "--out", "TMP/new"], "bin.yaml: not a text (UTF-8) YAML file"),
    ("malformed-yaml", lambda run, tmp: (tmp / "bad.yaml").write_text("env_id: [ProsthesisDrop-v0\n"),
     ["train", "--config", "TMP/bad.yaml", "--out", "TMP/new"], "bad.yaml: not valid YAML"),
    ("out-is-a-file", lambda run, tmp: (tmp / "afile").write_text("x"),
     ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/afile"], "--out: "),
    ("out-under-a-file", lambda run, tmp: (tmp / "afile").write_text("x"),
     ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/afile/run"], "--out: cannot create"),
    ("device", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--set", "device=nonsense"],
     "device: choose auto, cpu, cuda, cuda:N or mps, got 'nonsense'"),
    ("unknown-key", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--set", "n_env=2"], "'n_env'"),
    ("unknown-env-kwarg", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--set",
                                 "env_kwargs.nope=1"], "env_kwargs: unknown key 'nope'"),
    ("negative-total", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--total-timesteps", "-5"],
     "total_timesteps: must be >= 1"),
    ("nan-learning-rate", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--set",
                                 "ppo.learning_rate=.nan"], "ppo.learning_rate: must be finite"),
    ("negative-seed", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--seed", "-1"],
     "seed: must be >= 0"),
    ("fresh-on-a-run", None, ["train", "--config", "TMP/tiny.yaml", "--out", "RUN"], "already holds a run"),
    ("resume-missing-folder", None, ["train", "--out", "TMP/nowhere", "--resume"], "no such run folder"),
    # a checkpoint that does not load is skipped for an older one (tests/test_run_folder_safety.py);
    # when none loads the resume is refused: it never starts over on a folder with trained work
    ("resume-truncated-weights", lambda run, tmp: _each(run, "ckpt_*.pt", _truncate),
     ["train", "--out", "RUN", "--resume"], "holds trained work but no checkpoint that loads (tried "
                                            "ckpt_0000000384.pt, ckpt_0000000256.pt; "),
    ("resume-corrupt-statistics", lambda run, tmp: _each(run, "*.npz", lambda p: p.write_bytes(b"PK\x03garbage")),
     ["train", "--out", "RUN", "--resume"], "ckpt_0000000384_vecnormalize.npz: not readable VecNormalize"),
    ("resume-pickles-only", lambda run, tmp: _pickles_only(run), ["train", "--out", "RUN", "--resume"],
     "ckpt_0000000384.zip: written before run folders held their models as data: only pickles, and loading a "
     "pickle can run any code it carries; if you trust where"),
    ("eval-pickles-only", lambda run, tmp: _pickles_only(run), ["evaluate", "RUN", "--episodes", "1"],
     "model.zip: written before run folders held their models as data"),
    ("resume-corrupt-config", lambda run, tmp: (run / "config.yaml").write_bytes(b"\xff\xfe\x00"),
     ["train", "--out", "RUN", "--resume"], "config.yaml: not a text (UTF-8) YAML file"),
    ("eval-truncated-weights", lambda run, tmp: _truncate(run / "model.pt"),
     ["evaluate", "RUN", "--episodes", "1"], "model.pt: not a loadable weights file"),
    ("eval-pickled-weights", lambda run, tmp: _pickle_to(run / "model.pt", {"format": "x"}),
     ["evaluate", "RUN", "--episodes", "1"], "model.pt: not a loadable weights file"),
    ("eval-corrupt-statistics", lambda run, tmp: (run / "vecnormalize.npz").write_bytes(b"not an npz"),
     ["evaluate", "RUN", "--episodes", "1"], "vecnormalize.npz: not readable VecNormalize statistics"),
    ("eval-not-vecnormalize", lambda run, tmp: np.savez(run / "vecnormalize.npz", mean=[0.0]),
     ["evaluate", "RUN", "--episodes", "1"], "vecnormalize.npz: holds no VecNormalize statistics of this package"),
    ("eval-missing-statistics", lambda run, tmp: (run / "vecnormalize.npz").unlink(),
     ["evaluate", "RUN", "--episodes", "1"], "vecnormalize.npz is missing, and the run was trained with VecNormalize"),
    ("eval-other-shape", lambda run, tmp: _other_shape_statistics(run / "best_vecnormalize.npz"),
     ["evaluate", "RUN", "--load", "best", "--episodes", "1"],
     "observation statistics of shape (2,), the model's observations are (13,)"),
    ("eval-zero-episodes", None, ["evaluate", "RUN", "--episodes", "0"], "--episodes: must be >= 1, got 0"),
    ("eval-negative-episodes", None, ["evaluate", "RUN", "--episodes", "-3"], "--episodes: must be >= 1, got -3"),
    ("eval-unknown-controller", None, ["evaluate", "--controller", "nope", "--episodes", "1"], "'nope'"),
    ("eval-missing-run", None, ["evaluate", "TMP/nowhere"], "nowhere is neither a run folder nor a model .zip"),
    ("eval-binary-controller-config", lambda run, tmp: (tmp / "c.yaml").write_bytes(b"\xff" * 64),
     ["evaluate", "--controller", "fsm", "--controller-config", "TMP/c.yaml", "--episodes", "1"],
     "c.yaml: not a text (UTF-8) YAML file"),
    ("eval-unknown-env-kwarg", None, ["evaluate", "--controller", "constant", "--set", "nope=1"],
     "env_kwargs: unknown key 'nope'"),
    # issue 31: configs bounded (refused before anything expands), seeds, limits
    ("yaml-alias-bomb", lambda run, tmp: _alias_bomb(tmp / "bomb.yaml"),
     ["train", "--config", "TMP/bomb.yaml", "--out", "TMP/new"], "bomb.yaml: more than 100000 values once its aliases"),
    ("yaml-deep", lambda run, tmp: _deep(tmp / "deep.yaml"),
     ["train", "--config", "TMP/deep.yaml", "--out", "TMP/new"], "deep.yaml: nested deeper than 64 levels"),
    ("yaml-big", lambda run, tmp: (tmp / "big.yaml").write_text("a: 1\n" + "#" * 2_000_000 + "\n"),
     ["train", "--config", "TMP/big.yaml", "--out", "TMP/new"], "more than the 1000000 a config may have"),
    ("set-deep", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--set",
                        "ppo.net_arch=" + "[" * 5000 + "]" * 5000], "--set ppo.net_arch: nested deeper than 64"),
    ("config-fifo", lambda run, tmp: os.mkfifo(tmp / "fifo.yaml"),
     ["train", "--config", "TMP/fifo.yaml", "--out", "TMP/new"], "fifo.yaml: is a FIFO, not a YAML file"),
    ("eval-controller-config-fifo", lambda run, tmp: os.mkfifo(tmp / "fifo.yaml"),
     ["evaluate", "--controller", "fsm", "--controller-config", "TMP/fifo.yaml", "--episodes", "1"], "is a FIFO"),
    ("seed-2**32", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--seed", "4294967296"],
     "seed: must be < 2**32"),
    ("n-envs-100000", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--set", "n_envs=100000"],
     "n_envs: must be in [1, 1024], got 100000"),
    ("net-arch-200000", lambda run, tmp: (tmp / "arch.yaml").write_text(
        "ppo: {net_arch: [" + ", ".join(["8"] * 200_000) + "]}\n"),
     ["train", "--config", "TMP/arch.yaml", "--out", "TMP/new"], "arch.yaml: more than 100000 values"),
    ("net-arch-2000", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--set",
                             "ppo.net_arch=[" + ",".join(["8"] * 2000) + "]"], "net_arch: must be a list of 1 to 16"),
    ("net-arch-wide", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--set",
                             "ppo.net_arch=[100000000]"], "net_arch: layer sizes must be in [1, 8192]"),
    ("rollout-huge", None, ["train", "--config", "TMP/tiny.yaml", "--out", "TMP/new", "--set",
                            "ppo.n_steps=100000000"], "ppo.n_steps * n_envs (one rollout, held in memory)"),
    ("resume-bomb-set", None, ["train", "--out", "RUN", "--resume", "--set", "env_kwargs.x=[" + "[" * 70],
     "nested deeper than 64"),
    ("eval-seed-2**32", None, ["evaluate", "RUN", "--episodes", "1", "--seed", "4294967296"], "--seed: must be in"),
]


@pytest.mark.parametrize("setup, argv, named", [c[1:] for c in BAD_INPUTS], ids=[c[0] for c in BAD_INPUTS])
def test_bad_input_is_one_line_and_writes_nothing(trained_run, tmp_path, setup, argv, named):
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    _write_config(tmp_path / "tiny.yaml", TINY)
    if setup is not None:
        setup(run, tmp_path)
    before = _folder_hashes(tmp_path)
    args = [a.replace("RUN", str(run)).replace("TMP", str(tmp_path)) for a in argv]
    rc, out, err = _main(*args)
    assert rc == 2, (out, err)
    assert named in err and "Traceback" not in err, err
    assert err.count("\n") == 1 and err.startswith(f"prosthesis {args[0]}: "), err  # one line
    assert _folder_hashes(tmp_path) == before  # nothing written, created or changed


def test_evaluate_without_normalisation_only_on_purpose(trained_run, tmp_path):
    """The issue's case: without vecnormalize.pkl the run is refused; --no-normalize evaluates it on
    raw observations and the footer and JSON say so (not "+ vecnormalize.pkl")."""
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    rc, normal, err = _main("evaluate", run, "--episodes", 2, "--json")
    assert rc == 0, err
    (run / "vecnormalize.npz").unlink()
    rc, _, err = _main("evaluate", run, "--episodes", 2)
    assert rc == 2 and "--no-normalize" in err, err
    rc, out, err = _main("evaluate", run, "--episodes", 2, "--no-normalize")
    assert rc == 0, err
    assert "model.pt on raw observations (--no-normalize" in out and "+ vecnormalize" not in out
    rc, raw, err = _main("evaluate", run, "--episodes", 2, "--no-normalize", "--json")
    raw, normal = json.loads(raw), json.loads(normal)
    assert raw["sources"]["run"] == {"model": str(run / "model.pt"), "vecnormalize": None, "normalized": False}
    assert normal["sources"]["run"]["normalized"] is True
    assert raw["policies"]["run"]["return"]["mean"] != normal["policies"]["run"]["return"]["mean"]


def test_random_baseline_is_uniform_seeded_and_offered_on_every_env():
    import gymnasium as gym

    from prosthesis_agents.baselines import available_baselines, make_baseline
    from prosthesis_agents.evaluate import run_episodes

    for env_id in ("prosthesis_env:ProsthesisDrop-v0", "prosthesis_env:ProsthesisWalk-v1"):
        env = gym.make(env_id, max_episode_steps=30)
        assert "random" in available_baselines(env)
        runs = []
        for _ in range(2):
            pol = make_baseline("random", env)
            res = run_episodes(env, pol, 2, seed=5)
            runs.append([r.episode_return for r in res])
        assert runs[0] == runs[1]  # the same actions on the same episodes
        assert runs[0][0] != runs[0][1]  # but another draw for another episode
        pol = make_baseline("random", env, {"random": {"seed": 3}})
        pol.reset()
        acts = np.array([pol.predict(None)[0] for _ in range(2000)])
        assert acts.min() >= -1.0 and acts.max() <= 1.0 and abs(acts.mean()) < 0.05 and acts.std() > 0.5
        env.close()
    with pytest.raises(ConfigError, match="random.seed"):
        make_baseline("random", env, {"random": {"seed": -1}})


@pytest.mark.parametrize("path", sorted((ROOT / "configs" / "envs").glob("*.yaml")), ids=lambda p: p.name)
def test_every_committed_run_config_loads_and_builds_its_env(path):
    cfg, _ = load_run_config(path, {})
    validate_env(cfg.env_id, cfg.env_kwargs)
