"""agents/sweep.py: ``prosthesis sweep``'s plan, resume logic, failure reporting and summary without
Ray (fast), and one tiny sweep on a local Ray end to end (slow)."""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys

import pytest
import yaml

pytest.importorskip("stable_baselines3")

from prosthesis_agents import sweep, sweep_report, sweep_trials  # noqa: E402
from prosthesis_agents.config import ConfigError, RunPaths  # noqa: E402
from prosthesis_agents.stats import iqm  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]

# the drop env (100-step episodes), one env, 2 rollouts of 64 steps: seconds per trial
TINY = {
    "env_id": "ProsthesisDrop-v0",
    "n_envs": 1,
    "total_timesteps": 128,
    "seed": 0,
    "eval_freq": 64,
    "eval_episodes": 1,
    "checkpoint_freq": 64,
    "keep_checkpoints": 1,
    "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 1},
}


def _config(tmp_path: pathlib.Path, **extra) -> pathlib.Path:
    p = tmp_path / "tiny.yaml"
    p.write_text(yaml.safe_dump({**TINY, **extra}), encoding="utf-8")
    return p


def _args(config, out, **kw) -> argparse.Namespace:
    base = dict(config=str(config), seeds=2, grid=[], overrides=[], out=str(out), resume=False, address=None,
                num_cpus=1, cpus_per_trial=1.0, episodes=1, eval_seed=0, bootstrap_reps=500, eval_envs=None)
    return argparse.Namespace(**{**base, **kw})


def _fake_run(run_dir: pathlib.Path, total: int, last_eval: int | None, model: bool) -> None:
    """The files trial_state reads, as train leaves them (config first, model.zip last)."""
    p = RunPaths(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    p.config.write_text(yaml.safe_dump({**TINY, "total_timesteps": total}))
    if last_eval is not None:
        p.evaluations_json.write_text(json.dumps([{"timesteps": 0, "mean_return": 1.0},
                                                  {"timesteps": last_eval, "mean_return": 2.0}]))
    if model:
        p.model.write_bytes(b"not read by trial_state")


# ---- the plan ------------------------------------------------------------------------------------


def test_grid_parsing():
    assert sweep.parse_grid(["ppo.learning_rate=1e-4,3e-4", "ppo.net_arch=[64,64],[128, 128]"]) == [
        ("ppo.learning_rate", ["1e-4", "3e-4"]), ("ppo.net_arch", ["[64,64]", "[128, 128]"])]
    for bad in (["ppo.learning_rate"], ["=1,2"], ["a=1,,2"], ["a=1,1"], ["a=1", "a=2"], ["seed=1,2"]):
        with pytest.raises(ConfigError):
            sweep.parse_grid(bad)


def test_configurations_are_the_grid_product_in_order():
    confs = sweep.configurations(sweep.parse_grid(["a=1,2", "env_kwargs.m=x/y,z"]))
    assert [c[1] for c in confs] == [["a=1", "env_kwargs.m=x/y"], ["a=1", "env_kwargs.m=z"],
                                     ["a=2", "env_kwargs.m=x/y"], ["a=2", "env_kwargs.m=z"]]
    assert confs[0][0] == "a=1,env_kwargs.m=x_y"  # a folder name: no path separator
    assert sweep.configurations([]) == [("base", [])]
    specs = sweep.plan_trials(pathlib.Path("/s"), ["n_envs=1"], confs[:1], [3, 4])
    assert [s.name for s in specs] == ["a=1,env_kwargs.m=x_y/seed3", "a=1,env_kwargs.m=x_y/seed4"]
    assert specs[0].overrides == ("n_envs=1", "a=1", "env_kwargs.m=x/y")  # the grid's value wins
    assert specs[1].run_dir == "/s/trials/a=1,env_kwargs.m=x_y/seed4"


def test_trial_state(tmp_path):
    assert sweep.trial_state(tmp_path / "none") == "new"
    _fake_run(tmp_path / "started", 128, None, model=False)
    _fake_run(tmp_path / "checkpointed", 128, 64, model=False)
    _fake_run(tmp_path / "extended", 256, 128, model=True)  # model.zip of a shorter budget
    _fake_run(tmp_path / "done", 128, 128, model=True)
    assert [sweep.trial_state(tmp_path / d) for d in ("started", "checkpointed", "extended", "done")] == [
        "unfinished", "unfinished", "unfinished", "finished"]


# ---- the eval sets (--eval-envs) -----------------------------------------------------------------

# two drop envs beside the training one: lighter and heavier loads (the same spaces)
EVAL_SETS = {"light": {"load_mass_range": [30.0, 35.0]},
             "heavy": {"load_mass_range": [45.0, 50.0], "drop_height_range": [0.1, 0.15]}}


def _eval_file(tmp_path, sets, name="eval.yaml") -> pathlib.Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(sets, sort_keys=False), encoding="utf-8")
    return p


def test_eval_sets_are_parsed_and_validated(tmp_path):
    dotted = {"randomize.mass_kg": [1, 2]}
    sets = sweep.load_eval_sets(_eval_file(tmp_path, {"train": {}, **EVAL_SETS, "dotted": dotted}))
    assert [n for n, _ in sets] == ["train", "light", "heavy", "dotted"]  # the file's order
    assert sets[2][1] == {"load_mass_range": [45.0, 50.0], "drop_height_range": [0.1, 0.15]}
    assert sets[3][1] == {"randomize": {"mass_kg": [1, 2]}}
    assert sweep.eval_env_kwargs({"randomize": {"mass_kg": [55, 100], "tau_s": [0.01, 0.02]}, "a": 1},
                                 {"randomize": {"mass_kg": [100, 130]}}) == {
        "randomize": {"mass_kg": [100, 130], "tau_s": [0.01, 0.02]}, "a": 1}  # deep-merged
    assert sweep.eval_env_kwargs({"randomize": {"mass_kg": [55, 100]}}, {"randomize": None}) == {"randomize": None}
    (tmp_path / "list.yaml").write_text("- 1\n")
    (tmp_path / "empty.yaml").write_text("")
    for bad, said in [("list.yaml", "mapping"), ("empty.yaml", "no eval sets"), ("missing.yaml", "missing.yaml"),
                      (_eval_file(tmp_path, {"a": 3}, "n.yaml"), "[a]"),
                      (_eval_file(tmp_path, {"a": None}, "z.yaml"), "[a]"),
                      (_eval_file(tmp_path, {1: {}}, "i.yaml"), "name 1")]:
        with pytest.raises(ConfigError, match="--eval-envs") as e:
            sweep.load_eval_sets(tmp_path / bad)
        assert said in str(e.value)

    confs = sweep.configurations(sweep.parse_grid(["env_kwargs.comfort_decel_g=1.0,2.0"]))
    envs = sweep._configuration_envs(confs, str(_config(tmp_path)), [])
    sweep.validate_eval_sets(sweep.load_eval_sets(_eval_file(tmp_path, EVAL_SETS)), envs, "e.yaml")
    for overrides, said in [({"randomize": None}, "unknown key 'randomize'"),  # the drop env has none
                            ({"load_mass_range": [50.0, 30.0]}, "load_mass_range"),
                            ({"action_mode": "both"}, "a trained policy cannot run on it")]:
        with pytest.raises(ConfigError) as e:
            sweep.validate_eval_sets([("light", {}), ("bad", overrides)], envs, "e.yaml")
        assert str(e.value).startswith("--eval-envs e.yaml [bad] (configuration env_kwargs.comfort_decel_g=1.0)")
        assert said in str(e.value)


def test_the_committed_heldout_sets_build_over_the_headline_env():
    sets = sweep.load_eval_sets(ROOT / "configs" / "eval" / "heldout.yaml")
    assert [n for n, _ in sets] == ["default", "heldout"] and sets[0][1] == {"randomize": None}
    envs = sweep._configuration_envs([("base", [])], str(ROOT / "configs" / "envs" / "walk_headline.yaml"), [])
    sweep.validate_eval_sets(sets, envs, "heldout.yaml")
    train = envs["base"]["env_kwargs"]["randomize"]
    held = sweep.eval_env_kwargs(envs["base"]["env_kwargs"], sets[1][1])["randomize"]
    assert held["mass_kg"][0] >= train["mass_kg"][1] and held["height_m"][0] >= train["height_m"][1]  # held out
    assert held["tau_s"] == train["tau_s"]  # the device stays randomised as in training


def test_two_eval_sets_give_two_blocks_and_per_set_aggregates(tmp_path, monkeypatch, capsys):
    cfg, out = _config(tmp_path), tmp_path / "sweep"
    specs = sweep.plan_trials(out, [], [("base", [])], [0, 1])
    for s in specs:
        _fake_run(pathlib.Path(s.run_dir), 128, 128, model=True)
    returns = {"light": 10.0, "heavy": 20.0}
    seen = []

    def fake_evaluate(run_dir, episodes, seed, eval_sets):
        seen.append(eval_sets)
        k = float(run_dir.endswith("seed1"))
        return {name: _fake_summary(returns[name] + k) for name, _ in eval_sets}

    monkeypatch.setattr(sweep_trials, "evaluate_trial", fake_evaluate)
    rc = sweep.run(_args(cfg, out, resume=True, eval_envs=str(_eval_file(tmp_path, EVAL_SETS))))
    assert rc == 0
    assert seen == [list(EVAL_SETS.items())] * 2
    s = json.loads((out / "summary.json").read_text())
    assert s["eval_sets"] == [{"name": n, "overrides": o} for n, o in EVAL_SETS.items()]
    agg = s["configurations"][0]["aggregate"]
    assert list(agg) == ["light", "heavy"]
    assert agg["light"]["return"]["iqm"] == pytest.approx(10.5) and agg["heavy"]["return"]["iqm"] == pytest.approx(20.5)
    assert s["configurations"][0]["trials"][1]["values"]["heavy"]["return"] == 21.0
    for name, overrides in EVAL_SETS.items():  # the controllers on each set's env, for real
        ctls = s["controllers"][name]
        assert [c["eval_set"] for c in ctls] == [name] * 3
        assert all(c["env_kwargs"] == {**TINY.get("env_kwargs", {}), **overrides} for c in ctls)
    assert s["controllers"]["light"][0]["values"]["return"] != s["controllers"]["heavy"][0]["values"]["return"]
    table = capsys.readouterr().out
    assert "evaluated on 2 eval set(s)" in table
    light = table.index("eval set light: the trial's env with load_mass_range=[30.0, 35.0]")
    heavy = table.index("eval set heavy: the trial's env with load_mass_range=[45.0, 50.0] "
                        "drop_height_range=[0.1, 0.15]")
    assert light < heavy and table.count("constant (classical)") == 2
    assert "10.500 [10.000, 11.000]" in table[light:heavy] and "20.500 [20.000, 21.000]" in table[heavy:]

    # a bad file is refused before anything runs
    monkeypatch.setattr(sweep_trials, "_run_on_ray", lambda *a, **kw: pytest.fail("trained with a bad --eval-envs"))
    with pytest.raises(ConfigError, match=r"\[bad\].*unknown key 'nope'"):
        sweep.run(_args(cfg, tmp_path / "other", eval_envs=str(_eval_file(tmp_path, {"bad": {"nope": 1}}, "b.yaml"))))
    assert not (tmp_path / "other").exists()


@pytest.mark.slow
def test_eval_sets_match_a_hand_run_and_a_changed_file_reevaluates_on_resume(tmp_path, monkeypatch):
    """One tiny trial trained for real (no Ray): its per-set numbers are run_episodes on the merged
    env_kwargs with the same seeds; a changed eval file re-evaluates only the changed sets on
    --resume, without retraining."""
    from prosthesis_agents import config as cfgmod
    from prosthesis_agents.baselines import make_baseline
    from prosthesis_agents.evaluate import load_policy, run_episodes, summarize

    cfg, out = _config(tmp_path), tmp_path / "sweep"
    spec = sweep.plan_trials(out, [], [("base", [])], [0])[0]
    assert sweep.run_trial(vars(spec), str(cfg), episodes=2, eval_seed=3)["status"] == "ok"  # the trial's own env
    run_dir = pathlib.Path(spec.run_dir)
    stamp = (run_dir / "model.zip").stat().st_mtime_ns
    monkeypatch.setattr(sweep_trials, "_run_on_ray", lambda *a, **kw: pytest.fail("a finished trial was retrained"))
    calls = []
    real = sweep_trials._evaluate_policy
    monkeypatch.setattr(sweep_trials, "_evaluate_policy", lambda env_id, kw, policy, *a, **k: (
        calls.append(kw) if policy is not None else None) or real(env_id, kw, policy, *a, **k))

    def resume(sets):
        calls.clear()
        f = _eval_file(tmp_path, sets)
        assert sweep.run(_args(cfg, out, seeds=1, resume=True, episodes=2, eval_seed=3, eval_envs=str(f))) == 0
        return json.loads((out / "summary.json").read_text())

    def by_hand(env_kwargs, controller=None):
        env = cfgmod.make_env("ProsthesisDrop-v0", env_kwargs)
        policy = make_baseline(controller, env) if controller else load_policy(run_dir).policy
        try:
            return sweep.trial_values(summarize(run_episodes(env, policy, 2, 3, deterministic=True)))
        finally:
            env.close()

    s = resume({"train": {}, **EVAL_SETS})
    assert calls == [EVAL_SETS["light"], EVAL_SETS["heavy"]]  # train: the trial's own evaluation, cached
    values = s["configurations"][0]["trials"][0]["values"]
    def same(got, want, name):  # per key: pytest.approx takes no list inside a dict (episode_returns)
        assert got.keys() == want.keys(), name
        for key in want:
            assert got[key] == pytest.approx(want[key], nan_ok=True), (name, key)

    for name, overrides in {"train": {}, **EVAL_SETS}.items():
        same(values[name], by_hand(overrides), name)
        ctl = next(c for c in s["controllers"][name] if c["controller"] == "constant")
        same(ctl["values"], by_hand(overrides, "constant"), name)
    assert values["light"]["return"] != values["heavy"]["return"]

    assert resume({"train": {}, **EVAL_SETS})["configurations"][0]["trials"][0]["values"] == values
    assert calls == []  # nothing changed: all from the cache
    heavier = {"load_mass_range": [48.0, 50.0]}
    s = resume({"light": EVAL_SETS["light"], "heavy": heavier})
    assert calls == [heavier]  # only the changed set
    same(s["configurations"][0]["trials"][0]["values"]["heavy"], by_hand(heavier), "heavy")
    assert list(json.loads((run_dir / sweep.EVALUATION_FILE).read_text())["sets"]) == ["light", "heavy"]
    assert (run_dir / "model.zip").stat().st_mtime_ns == stamp  # not retrained


# ---- one trial, no Ray ---------------------------------------------------------------------------


def test_an_invalid_grid_value_is_a_failed_trial(tmp_path):
    spec = sweep.plan_trials(tmp_path / "s", [], [("bad", ["env_kwargs.action_mode=bogus"])], [0])[0]
    out = sweep.run_trial(vars(spec), str(_config(tmp_path)), episodes=1, eval_seed=0)
    assert json.loads(spec.outcome_file.read_text()) == out and out["status"] == "failed"
    assert out["error"].startswith("ConfigError: env_kwargs.action_mode") and "bogus" in out["error"]
    assert "ConfigError" in pathlib.Path(spec.log).read_text()  # the traceback is in the trial's log


def test_run_trial_resumes_an_unfinished_run(tmp_path, monkeypatch):
    from prosthesis_agents import train

    seen = []
    monkeypatch.setattr(train, "run", lambda args: seen.append(args) or 0)
    monkeypatch.setattr(sweep_trials, "evaluate_trial", lambda *a: {})
    spec = sweep.plan_trials(tmp_path / "s", ["n_envs=1"], [("base", [])], [5])[0]
    assert sweep.run_trial(vars(spec), "cfg.yaml", 1, 0)["status"] == "ok"
    _fake_run(pathlib.Path(spec.run_dir), 128, 64, model=False)
    sweep.run_trial(vars(spec), "cfg.yaml", 1, 0)
    assert [(a.resume, a.seed, a.out, a.overrides) for a in seen] == [
        (False, 5, spec.run_dir, ["n_envs=1"]), (True, 5, spec.run_dir, ["n_envs=1"])]
    monkeypatch.setattr(train, "run", lambda args: 130)  # interrupted
    assert sweep.run_trial(vars(spec), "cfg.yaml", 1, 0) == {
        "status": "failed", "error": "RuntimeError: prosthesis train exited with status 130"}


def test_a_ray_trial_gets_the_eval_sets(tmp_path, monkeypatch):
    """The Ray trainable's config as _run_on_ray builds it (Ray replaced): the eval sets arrive."""
    import dataclasses
    import types

    reports, seen = [], []
    fake_ray = types.ModuleType("ray")
    fake_ray.tune = types.SimpleNamespace(report=reports.append)
    monkeypatch.setitem(sys.modules, "ray", fake_ray)
    monkeypatch.setattr(sweep_trials, "run_trial", lambda *a: seen.append(a) or {"status": "ok", "error": ""})
    spec = sweep.plan_trials(tmp_path, [], [("base", [])], [0])[0]
    sets = [("default", {"randomize": None}), ("heavy", EVAL_SETS["heavy"])]
    shared = sweep_trials._shared_config("c.yaml", 3, 7, sets)
    sweep_trials._ray_trainable({"trial": dataclasses.asdict(spec), **shared})
    assert seen == [(dataclasses.asdict(spec), "c.yaml", 3, 7, sets)] and reports == [{"status": "ok", "error": ""}]


# ---- the driver, Ray replaced --------------------------------------------------------------------


def _fake_summary(ret: float) -> dict:
    return {"return": {"mean": ret}, "failures": {"rate": 0.0},
            "metrics": {"peak_stump_decel_g_mean": {"mean": ret / 10}, "step_length_si": {"mean": None}}}


def test_resume_skips_finished_trials_and_summarizes(tmp_path, monkeypatch, capsys):
    cfg, out = _config(tmp_path), tmp_path / "sweep"
    grid = ["ppo.learning_rate=1e-4,3e-4"]
    specs = sweep.plan_trials(out, [], sweep.configurations(sweep.parse_grid(grid)), [0, 1])
    _fake_run(pathlib.Path(specs[0].run_dir), 128, 128, model=True)   # finished
    _fake_run(pathlib.Path(specs[1].run_dir), 128, 64, model=False)   # unfinished
    pending = []

    def fake_ray(todo, *a, **kw):  # trains the first two, the third's worker dies
        pending.extend(s.name for s in todo)
        for s in todo[:2]:
            _fake_run(pathlib.Path(s.run_dir), 128, 128, model=True)
        return {todo[2].name: "RuntimeError: boom"}

    returns = {s.run_dir: float(i) for i, s in enumerate(specs)}
    monkeypatch.setattr(sweep_trials, "_run_on_ray", fake_ray)
    monkeypatch.setattr(sweep_trials, "evaluate_trial", lambda run_dir, *a: {"train": _fake_summary(returns[run_dir])})
    with pytest.raises(ConfigError, match="--resume"):
        sweep.run(_args(cfg, out, grid=grid))
    rc = sweep.run(_args(cfg, out, grid=grid, resume=True))
    assert rc == 1  # one trial failed
    assert pending == [s.name for s in specs[1:]]
    def no_nan(token):
        raise AssertionError(f"summary.json is not strict JSON: {token}")

    s = json.loads((out / "summary.json").read_text(), parse_constant=no_nan)
    assert [c["label"] for c in s["configurations"]] == ["ppo.learning_rate=1e-4", "ppo.learning_rate=3e-4"]
    first, second = s["configurations"]
    assert (first["finished"], first["failed"], second["finished"], second["failed"]) == (2, 0, 1, 1)
    assert s["eval_sets"] == [{"name": "train", "overrides": {}}]  # no --eval-envs: the trials' own env
    assert first["aggregate"]["train"]["return"]["iqm"] == pytest.approx(iqm([0.0, 1.0]))
    assert second["aggregate"]["train"]["peak_stump_decel_g"]["iqm"] == pytest.approx(0.2)
    assert first["aggregate"]["train"]["step_length_si"] == {"iqm": None, "ci_low": None, "ci_high": None, "n": 0}
    assert first["aggregate"]["train"]["peak_stump_decel_stride_g"]["n"] == 0  # the drop env has no strides
    assert s["failed_trials"] == [{"trial": "ppo.learning_rate=3e-4/seed1", "error": "RuntimeError: boom"}]
    ctls = s["controllers"]["train"]
    assert {c["name"] for c in ctls} == {"constant", "fsm", "random"}  # the drop env's, evaluated for real
    assert all(c["values"]["return"] is not None for c in ctls)
    assert (out / "training_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = capsys.readouterr().out
    assert "FAILED trials (1):" in table and "ppo.learning_rate=3e-4/seed1: RuntimeError: boom" in table
    assert "constant (classical)" in table and "0.500 [0.000, 1.000]" in table  # IQM [CI] of returns 0, 1
    assert "stride peak (g)" in table and table.count("eval set ") == 1
    assert "eval set train: the trial's own training env" in table


def test_report_summarises_the_finished_trials_and_trains_nothing(tmp_path, monkeypatch, capsys):
    cfg, out = _config(tmp_path), tmp_path / "sweep"
    specs = sweep.plan_trials(out, [], [("base", [])], [0, 1, 2])
    _fake_run(pathlib.Path(specs[0].run_dir), 128, 128, model=True)   # finished
    _fake_run(pathlib.Path(specs[1].run_dir), 128, 128, model=True)   # finished
    _fake_run(pathlib.Path(specs[2].run_dir), 128, 64, model=False)   # stopped early

    def no_ray(*a, **kw):
        raise AssertionError("--report must not train")

    returns = {specs[0].run_dir: 1.0, specs[1].run_dir: 3.0}
    monkeypatch.setattr(sweep_trials, "_run_on_ray", no_ray)
    monkeypatch.setattr(sweep_trials, "evaluate_trial", lambda run_dir, *a: {"train": _fake_summary(returns[run_dir])})
    with pytest.raises(ConfigError, match="--report: .* holds no trial"):
        sweep.run(_args(cfg, tmp_path / "empty", seeds=3, report=True))
    assert sweep.run(_args(cfg, out, seeds=3, report=True)) == 1  # the stopped trial is listed, not hidden
    s = json.loads((out / "summary.json").read_text())
    (c,) = s["configurations"]
    assert (c["finished"], c["failed"]) == (2, 1)
    ret = c["aggregate"]["train"]["return"]
    assert ret["iqm"] == pytest.approx(2.0) and ret["n"] == 2
    assert s["failed_trials"] == [{"trial": "base/seed2", "error": sweep.DID_NOT_FINISH}]
    assert "FAILED trials (1):" in capsys.readouterr().out


def test_an_unfinished_trial_says_why(tmp_path):
    spec = sweep.plan_trials(tmp_path, [], [("base", [])], [0])[0]
    assert sweep.trial_outcome(spec, {}, 1, 0) == ({"status": "failed", "error": sweep.DID_NOT_FINISH}, {})
    assert "--resume" in sweep.DID_NOT_FINISH
    assert sweep.trial_outcome(spec, {spec.name: "ActorDiedError: x"}, 1, 0)[0]["error"] == "ActorDiedError: x"
    spec.outcome_file.parent.mkdir(parents=True)
    spec.outcome_file.write_text(json.dumps({"status": "failed", "error": "ConfigError: bad"}))
    assert sweep.trial_outcome(spec, {}, 1, 0)[0] == {"status": "failed", "error": "ConfigError: bad"}


def test_table_marks_the_controllers_of_each_env():
    ctl = {"train": [{"name": "constant [env 1]", "controller": "constant", "configurations": ["a"], "values": {}},
                     {"name": "constant [env 2]", "controller": "constant", "configurations": ["b"], "values": {}}]}
    trials = [{"label": "a", "seed": 0, "status": "ok", "error": "", "values": {"train": {"return": 1.0}}},
              {"label": "b", "seed": 0, "status": "ok", "error": "", "values": {"train": {"return": 2.0}}}]
    table = sweep.format_sweep_table(sweep.summarize_sweep({"episodes": 1, "eval_seed": 0}, trials, ctl, reps=10))
    assert "constant [env 2]: on the env of b" in table and "FAILED" not in table


def test_the_command_is_registered_without_importing_ray():
    code = ("import sys; from prosthesis_env.cli import build_parser; build_parser(); "
            "print(sorted(m for m in ('ray', 'torch', 'stable_baselines3') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


# ---- end to end on a local Ray -------------------------------------------------------------------


@pytest.mark.slow
def test_sweep_on_local_ray(tmp_path):
    pytest.importorskip("ray.tune")
    from prosthesis_agents.evaluate import load_policy

    cfg, out = _config(tmp_path), tmp_path / "sweep"
    sets = _eval_file(tmp_path, {"train": {}, "heavy": EVAL_SETS["heavy"]})  # through Ray's param space
    cmd = [sys.executable, "-m", "prosthesis_env.cli", "sweep", "--config", str(cfg), "--seeds", "2",
           "--grid", "env_kwargs.action_mode=damping,bogus", "--set", "ppo.learning_rate=1e-4", "--out", str(out),
           "--num-cpus", "2", "--episodes", "2", "--bootstrap-reps", "1000", "--eval-envs", str(sets)]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert r.returncode == 1, r.stdout + r.stderr  # the bogus trials failed, and said so
    s = json.loads((out / "summary.json").read_text())
    good, bad = s["configurations"]
    assert (good["finished"], bad["failed"]) == (2, 2)
    assert all(f["error"].startswith("ConfigError: env_kwargs.action_mode") for f in s["failed_trials"])
    for name in ("train", "heavy"):
        assert good["aggregate"][name]["return"]["n"] == 2 and good["aggregate"][name]["peak_stump_decel_g"]["iqm"] > 0
    assert "FAILED trials (2)" in r.stdout and r.stdout.count("fsm (classical)") == 2
    runs = [pathlib.Path(t["run_dir"]) for t in good["trials"]]
    for run in runs:  # ordinary run folders: prosthesis evaluate loads them
        assert sweep.trial_state(run) == "finished"
        assert list(json.loads((run / sweep.EVALUATION_FILE).read_text())["sets"]) == ["train", "heavy"]
        assert load_policy(run).config["ppo"]["learning_rate"] == 1e-4
    stamps = [(run / "model.zip").stat().st_mtime_ns for run in runs]
    r2 = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert r2.returncode == 1 and "2 finished (skipped)" in r2.stdout, r2.stdout + r2.stderr
    assert [(run / "model.zip").stat().st_mtime_ns for run in runs] == stamps  # not retrained


@pytest.mark.slow
@pytest.mark.parametrize("kept,env_id", [("headline", "ProsthesisWalk-v0"), ("headline_v1", "ProsthesisWalk-v1")])
def test_the_kept_headline_policy_reproduces_its_evaluation(kept, env_id):
    """docs/results/headline (the README's headline on -v0, seed 4 of the 5-seed sweep) and
    headline_v1 (the same sweep on -v1, seed 3, its median): its first episodes on both eval sets,
    re-run, give the kept per-episode numbers; the sweep's summary says 5/5 trials and an IQM fall
    rate of 0."""
    from prosthesis_agents import config as cfgmod
    from prosthesis_agents.evaluate import load_policy, run_episode
    from prosthesis_agents.sweep import eval_env_kwargs, load_eval_sets

    kept = ROOT / "docs" / "results" / kept
    assert json.loads((kept / "sweep_summary.json").read_text())["request"]["env_id"] == env_id
    summary = json.loads((kept / "sweep_summary.json").read_text())
    (conf,) = summary["configurations"]
    assert conf["finished"] == 5 and conf["failed"] == 0
    evaluation = json.loads((kept / "sweep_evaluation.json").read_text())["sets"]
    sets = dict(load_eval_sets(ROOT / "configs" / "eval" / "heldout.yaml"))
    assert set(evaluation) == set(sets) == {"default", "heldout"}
    lp = load_policy(kept)
    for name, overrides in sets.items():
        kw = eval_env_kwargs(lp.config["env_kwargs"], overrides)
        env = cfgmod.make_env(lp.config["env_id"], kw)
        stored = evaluation[name]["summary"]["per_episode"][0]
        r = run_episode(env, lp.policy, stored["seed"])
        env.close()
        # across library builds the policy's float32 forward pass differs in its last bits and a 20-s
        # walk carries it on (tests/test_quickstart.py): 7e-9 on the default patient, 3.6e-4 on
        # -v1's held-out episode (a 130-kg class patient), with SB3 2.9.2 / numpy 2.4.6
        assert not r.failed and r.episode_return == pytest.approx(stored["return"], rel=2e-3), name
        assert r.metrics["peak_stump_decel_g_mean"] == pytest.approx(stored["metrics"]["peak_stump_decel_g_mean"],
                                                                     rel=2e-3)
        assert conf["aggregate"][name]["fall_rate"]["iqm"] == 0.0


def test_the_reduction_against_the_constant_device_is_per_seed():
    ctl = {"train": [{"name": "constant", "controller": "constant", "configurations": ["a"],
                      "values": {"peak_stump_decel_g": 2.0, "peak_stump_decel_stride_g": 4.0}}]}
    trials = [{"label": "a", "seed": k, "status": "ok", "error": "",
               "values": {"train": {"peak_stump_decel_g": g, "peak_stump_decel_stride_g": 2.0}}}
              for k, g in enumerate((1.0, 1.5, 1.0, 1.5))]
    s = sweep.summarize_sweep({"episodes": 1, "eval_seed": 0}, trials, ctl, reps=200)
    red = s["configurations"][0]["reduction_vs_constant"]["train"]
    assert red["peak_stump_decel_g"]["iqm"] == pytest.approx(iqm([0.5, 0.25, 0.5, 0.25]))
    assert red["peak_stump_decel_stride_g"]["iqm"] == pytest.approx(0.5)
    assert 0.25 <= red["peak_stump_decel_g"]["ci_low"] <= red["peak_stump_decel_g"]["ci_high"] <= 0.5
    assert "a against the constant device" in sweep.format_sweep_table(s)
    # no constant device on the set (the drop's grid without it, or a failed controller): no line
    assert sweep.summarize_sweep({"episodes": 1, "eval_seed": 0}, trials, {"train": []},
                                 reps=10)["configurations"][0]["reduction_vs_constant"] == {"train": {}}


def test_the_probability_of_improvement_is_over_the_episodes_and_seeds():
    """P(a seed's return > the constant's) with the episodes as tasks: seed 0 beats the constant on
    2 of 3 episodes, seed 1 on all 3, seed 2 ties one and loses two: (2 + 3 + 0.5) / 9."""
    ctl = {"train": [{"name": "constant", "controller": "constant", "configurations": ["a"],
                      "values": {"return": 2.0, "episode_returns": [1.0, 2.0, 3.0]}}]}
    runs = ([2.0, 3.0, 2.0], [1.5, 2.5, 3.5], [1.0, 1.0, 1.0])
    trials = [{"label": "a", "seed": k, "status": "ok", "error": "",
               "values": {"train": {"return": sum(r) / 3, "episode_returns": list(r)}}} for k, r in enumerate(runs)]
    s = sweep.summarize_sweep({"episodes": 3, "eval_seed": 0}, trials, ctl, reps=300)
    poi = s["configurations"][0]["poi_vs_constant"]["train"]
    assert poi["poi"] == pytest.approx(5.5 / 9) and (poi["runs_x"], poi["runs_y"], poi["tasks"]) == (3, 1, 3)
    assert 0.0 <= poi["ci_low"] <= poi["poi"] <= poi["ci_high"] <= 1.0
    assert "P(return > constant's) 0.61" in sweep.format_sweep_table(s)
    # a summary from before the episodes' returns were kept, or another episode count: none
    for bad in (None, [1.0, 2.0]):
        ctl["train"][0]["values"]["episode_returns"] = bad
        assert sweep.summarize_sweep({"episodes": 3, "eval_seed": 0}, trials, ctl,
                                     reps=10)["configurations"][0]["poi_vs_constant"] == {"train": None}


def test_rebaseline_reruns_the_classical_rows_and_keeps_the_trials(monkeypatch):
    """scripts/rebaseline_sweep.py's function: the controllers' rows run again on their own env and
    episode seeds (here a stale constant row is replaced by what evaluating it gives), the trials'
    values are kept and the reductions follow the new constant."""
    calls = []

    def fake_eval(env_id, env_kwargs, policy, episodes, seed, controller=None):
        calls.append((env_id, json.dumps(env_kwargs, sort_keys=True), episodes, seed, controller))
        return {"peak_stump_decel_g": {"mean": 2.0}}

    monkeypatch.setattr(sweep_trials, "_evaluate_policy", fake_eval)
    monkeypatch.setattr(sweep_report, "trial_values", lambda s: {"peak_stump_decel_g": s["peak_stump_decel_g"]["mean"]})
    row = {"name": "constant", "controller": "constant", "eval_set": "train", "env_id": "E", "env_kwargs": {"a": 1},
           "configurations": ["a"], "values": {"peak_stump_decel_g": 4.0}}
    trials = [{"label": "a", "seed": k, "status": "ok", "error": "", "values": {"train": {"peak_stump_decel_g": 1.0}}}
              for k in range(3)]
    old = sweep.summarize_sweep({"episodes": 7, "eval_seed": 3}, trials, {"train": [row]}, reps=10,
                                eval_sets=[("train", {})])
    assert old["configurations"][0]["reduction_vs_constant"]["train"]["peak_stump_decel_g"]["iqm"] == 0.75
    new = sweep.rebaseline(json.loads(json.dumps(old)), reps=10)
    assert calls == [("E", '{"a": 1}', 7, 3, "constant")]
    assert new["controllers"]["train"][0]["values"] == {"peak_stump_decel_g": 2.0}
    assert new["configurations"][0]["trials"] == old["configurations"][0]["trials"]
    assert new["configurations"][0]["reduction_vs_constant"]["train"]["peak_stump_decel_g"]["iqm"] == 0.5


def test_the_resume_command_is_shell_quoted(tmp_path):
    args = _args("my configs/drop.yaml", tmp_path / "a b", grid=["ppo.net_arch=[64,64],[32]"],
                 overrides=["env_kwargs.x=it's"], episodes=20, num_cpus=None)
    cmd = sweep._resume_command(args, tmp_path / "a b")
    import shlex

    assert shlex.split(cmd) == ["prosthesis", "sweep", "--config", "my configs/drop.yaml", "--seeds", "2", "--grid",
                                "ppo.net_arch=[64,64],[32]", "--set", "env_kwargs.x=it's", "--out",
                                str(tmp_path / "a b"), "--resume"]


@pytest.mark.slow
def test_sigterm_on_a_sweep_says_how_to_resume(tmp_path):
    """The issue's case: SIGTERM on a sweep printed Ray's crash dump and no hint to resume."""
    import signal
    import time

    pytest.importorskip("ray.tune")
    cfg, out = _config(tmp_path, total_timesteps=10_000_000, eval_freq=0), tmp_path / "sweep"
    cmd = [sys.executable, "-m", "prosthesis_env.cli", "sweep", "--config", str(cfg), "--seeds", "1", "--out",
           str(out), "--num-cpus", "1", "--episodes", "1"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.time() + 300
        while not (out / "trials" / "base" / "seed0" / "checkpoints" / "latest.json").is_file():
            assert proc.poll() is None and time.time() < deadline, proc.communicate()
            time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        stdout, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            import os

            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, stdout + err
    assert "sweep: interrupted" in err and f"continue with: prosthesis sweep --config {cfg}" in err, err
    assert "SIGTERM received" not in err and "Traceback" not in err, err


def test_the_population_eval_sets_build_over_their_config_and_draw_what_they_say():
    """configs/eval/population.yaml over configs/envs/walk_population.yaml: every set builds, the
    population set draws the training population at the eval seeds, the out-of-range set patients
    taller and heavier than any in training."""
    from prosthesis_agents import config as cfgmod
    from prosthesis_agents.sweep_plan import eval_env_kwargs

    cfg, _ = cfgmod.load_run_config(ROOT / "configs" / "envs" / "walk_population.yaml", {})
    sets = yaml.safe_load((ROOT / "configs" / "eval" / "population.yaml").read_text())
    assert set(sets) == {"default", "population", "out_of_range"}
    drawn = {}
    for name, overrides in sets.items():
        env = cfgmod.make_env(cfg.env_id, eval_env_kwargs(cfg.env_kwargs, overrides))
        drawn[name] = [env.reset(seed=1_000_000 + i)[1] for i in range(3)]
        env.close()
    assert all(i["patient_mass_kg"] == 75.0 for i in drawn["default"])
    for i in drawn["population"]:
        assert 1.5 <= i["patient_height_m"] <= 2.0 and 18.0 <= i["randomized_bmi"] <= 35.0
    for i in drawn["out_of_range"]:
        assert i["patient_height_m"] >= 2.0 and i["patient_mass_kg"] >= 120.0
