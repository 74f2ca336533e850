"""``prosthesis quickstart`` (``make run``): a short version of the README's main job.

The committed config (``configs/envs/quickstart.yaml``) with a tiny budget: it trains, evaluates
the policy beside the constant and finite-state devices on the same seeds, writes the table, the
figure and ``summary.json`` with the headline keys, and a second call only re-prints.  The numbers
of the full job are the README's (docs/results/quickstart)."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

import prosthesis_env  # noqa: E402,F401
from prosthesis_env.gait.metrics import STUMP_WINDOW_S, gait_metrics, stump_peaks  # noqa: E402
from prosthesis_env.gait.walker import WalkConfig, Walker  # noqa: E402
from prosthesis_env.resources import default_walk_config_path  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "envs" / "quickstart.yaml"


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "prosthesis_env.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def test_make_run_is_the_quickstart_on_the_walking_task():
    make = (ROOT / "Makefile").read_text()
    run = make.split("\nrun:", 1)[1].split("\n\n", 1)[0]
    assert "prosthesis quickstart" in run and "configs/envs/quickstart.yaml" in run
    cfg = yaml.safe_load(CONFIG.read_text())
    assert cfg["env_id"] == "ProsthesisWalk-v1" and cfg["vec_env"] == "batched"


def test_stump_peaks_are_the_strides_of_gait_metrics():
    w = Walker(WalkConfig.load(default_walk_config_path()), max_seconds=6)
    w.reset()
    assert w.run(5.0)
    sig, ev = w.signals(), w.events()
    rows = stump_peaks(sig, ev, t_start=0.05)
    m = gait_metrics(sig, ev, 75.0, t_start=0.05)
    assert len(rows) == m["strides"] >= 2
    assert np.mean(rows[:, 1]) == pytest.approx(m["peak_stump_decel_g_mean"], rel=1e-12)
    assert np.mean(rows[:, 2]) == pytest.approx(m["peak_stump_decel_stride_g_mean"], rel=1e-12)
    assert np.all(rows[:, 1] <= rows[:, 2] + 1e-12)  # the window's peak never exceeds the stride's
    inside = rows[:, 3] < STUMP_WINDOW_S
    np.testing.assert_allclose(rows[inside, 1], rows[inside, 2])
    assert np.mean(inside) == pytest.approx(m["stump_peak_in_window_fraction"])


@pytest.mark.slow
def test_quickstart_trains_compares_and_reprints(tmp_path):
    cfg = yaml.safe_load(CONFIG.read_text())
    cfg.update(n_envs=4, total_timesteps=2048, eval_freq=1024, eval_episodes=1, checkpoint_freq=1024)
    cfg["ppo"].update(n_steps=256, batch_size=256, n_epochs=1)
    cfg["env_kwargs"]["randomize"] = None
    small = tmp_path / "quick.yaml"
    small.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "quickstart"
    r = _cli("quickstart", "--config", small, "--out", out, "--episodes", 2)
    assert r.returncode == 0, r.stdout + r.stderr
    for name in ("summary.json", "quickstart.png", "quickstart.txt", "model.zip"):
        assert (out / name).is_file(), name
    assert (out / "quickstart.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    s = json.loads((out / "summary.json").read_text())
    for key in ("policy_peak_stump_decel_g", "constant_peak_stump_decel_g", "fsm_peak_stump_decel_g",
                "policy_falls", "episodes", "reduction_vs_constant", "model_sha256"):
        assert key in s, key
    assert s["episodes"] == 2 and set(s["controllers"]) == {"policy", "constant", "fsm"}
    c = s["controllers"]
    assert s["reduction_vs_constant"] == pytest.approx(1 - s["policy_peak_stump_decel_g"]
                                                       / s["constant_peak_stump_decel_g"])
    assert c["constant"]["falls"] == 0 and 0.5 < s["constant_peak_stump_decel_g"] < 2.0
    table = (out / "quickstart.txt").read_text()
    assert table in r.stdout and "peak stump decel. at prosthetic HS" in table
    assert str(out / "quickstart.png") in r.stdout and "prosthesis evaluate" in r.stdout
    # the second call reuses the finished run: nothing trained, nothing rewritten
    stamps = {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()}
    r2 = _cli("quickstart", "--config", small, "--out", out, "--episodes", 2)
    assert r2.returncode == 0, r2.stdout + r2.stderr
    assert "is finished and evaluated" in r2.stdout and table in r2.stdout and "train:" not in r2.stdout
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()} == stamps
    # other episodes: evaluated again, the run reused
    r3 = _cli("quickstart", "--config", small, "--out", out, "--episodes", 1)
    assert r3.returncode == 0, r3.stdout + r3.stderr
    assert json.loads((out / "summary.json").read_text())["episodes"] == 1


def test_quickstart_refuses_bad_arguments_in_one_line(tmp_path):
    for args, named in ((["--episodes", "0"], "--episodes"), (["--seed", "-1"], "--seed"),
                        (["--config", tmp_path / "none.yaml"], "none.yaml")):
        r = _cli("quickstart", "--out", tmp_path / "q", *args)
        assert r.returncode == 2, r.stdout + r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and named in lines[0] and "Traceback" not in r.stderr
        assert not (tmp_path / "q").exists()


@pytest.mark.slow
@pytest.mark.parametrize("kept,env_id", [("quickstart", "ProsthesisWalk-v1"), ("quickstart_v0", "ProsthesisWalk-v0")])
def test_the_kept_quickstart_run_reproduces_its_summary(kept, env_id):
    """docs/results/quickstart (the README's table, on -v1) and quickstart_v0 (the same job on the v0
    gait, kept): the first episodes, re-run, give the kept per-episode numbers (deterministic policy,
    same seeds), and the table's headline holds."""
    from prosthesis_agents.quickstart import evaluate_quickstart
    from prosthesis_env.config import load_yaml

    kept = ROOT / "docs" / "results" / kept
    assert load_yaml(kept / "config.yaml")["env_id"] == env_id
    s = json.loads((kept / "summary.json").read_text())
    assert s["episodes"] == 20 and s["policy_falls"] == 0
    assert s["reduction_vs_constant"] >= 0.15  # the target: >= 15 % below the constant device
    again, _ = evaluate_quickstart(kept, 2, s["seed"])
    # the constant device reproduces to the bit; the policy's episodes to ~1e-6: its float32 forward
    # pass differs in the last bits across library builds (stable-baselines3 2.9.2 / numpy 2.4.6 /
    # torch 2.13.0: 3e-8 on -v1, 1.5e-6 on -v0, from a run kept on an earlier build) and 20 s of
    # walking carries such a difference on
    for name, rel in (("policy", 1e-5), ("constant", 1e-9)):
        want = s["controllers"][name]
        got = again["controllers"][name]
        assert got["per_episode_peak_stump_decel_g"] == pytest.approx(want["per_episode_peak_stump_decel_g"][:2],
                                                                      rel=rel)
        assert got["per_episode_return"] == pytest.approx(want["per_episode_return"][:2], rel=rel)
