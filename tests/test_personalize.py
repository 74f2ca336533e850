"""The ask/tell tuners, one clinic visit, ``prosthesis personalize`` and its benchmark
(agents/personalize.py, agents/personalize_bench.py)."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from prosthesis_env.errors import UsageError

pytest.importorskip("cma")
pytest.importorskip("optuna")

from prosthesis_agents.personalize import make_tuner, regret_curve, run_visit  # noqa: E402
from prosthesis_agents.personalize_bench import benchmark, load_reference  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHORT = {"trial_seconds": 4.0}  # 4 s: a few strides from 1 s on (2 s measures none)
TARGET = np.array([0.5, -0.3, 0.2])


def sphere(x):
    return float(np.sum((np.asarray(x) - TARGET) ** 2))


def _tune(method, seed, n):
    if method == "bo":  # optuna's GPSampler fits its Gaussian process with torch (the extra train)
        pytest.importorskip("torch")
    t = make_tuner(method, 3, seed=seed, x0=np.zeros(3))
    for _ in range(n):
        x = t.ask()
        assert x.shape == (3,) and np.all(np.abs(x) <= 1.0)
        t.tell(x, sphere(x))
    return t


@pytest.mark.parametrize("method, n, factor", [("random", 30, 1.0), ("cma", 40, 0.2), ("bo", 20, 0.2)])
def test_tuners_improve_on_a_toy_objective_within_bounds(method, n, factor):
    t = _tune(method, 0, n)
    assert np.array_equal(t.history[0][0], np.zeros(3))  # the first trial is the default fit x0
    x_best, f_best = t.best
    f0 = sphere(np.zeros(3))
    assert f_best < f0 and f_best <= factor * f0, (method, f_best, f0)
    assert f_best == min(f for _, f in t.history) and sphere(x_best) == f_best


@pytest.mark.parametrize("method", ["random", "cma", "bo"])
def test_tuners_are_seed_deterministic(method):
    a, b, c = _tune(method, 3, 8), _tune(method, 3, 8), _tune(method, 4, 8)
    xa, xb, xc = (np.array([x for x, _ in t.history]) for t in (a, b, c))
    assert np.array_equal(xa, xb)
    assert not np.array_equal(xa, xc)


def test_cma_handles_one_dimension():
    t = make_tuner("cma", 1, seed=0, x0=[0.2])
    for _ in range(12):
        x = t.ask()
        assert x.shape == (1,)
        t.tell(x, float((x[0] - 0.7) ** 2))
    assert abs(t.best[0][0] - 0.7) < 0.2


def test_the_protocol_is_checked():
    t = make_tuner("random", 2, seed=0)
    with pytest.raises(RuntimeError, match="ask"):
        t.tell(np.zeros(2), 1.0)
    x = t.ask()
    with pytest.raises(RuntimeError, match="tell"):
        t.ask()
    with pytest.raises(ValueError, match="last asked"):
        t.tell(x + 0.1, 1.0)
    with pytest.raises(ValueError, match="objective"):
        t.tell(x, float("nan"))
    with pytest.raises(ValueError, match="x0"):
        make_tuner("cma", 2, x0=[2.0, 0.0])
    with pytest.raises(ValueError, match="seed"):
        make_tuner("bo", 2, seed=-1)
    with pytest.raises(UsageError, match="method: choose one of random, cma, bo, policy"):
        make_tuner("grid", 2)


def test_policy_without_a_model_says_how_to_train_one(tmp_path):
    obs = np.zeros(17, np.float32)
    with pytest.raises(UsageError, match="train_tune_policy.py"):
        make_tuner("policy", 7, observation=obs, model=tmp_path / "missing.zip")


def test_regret_curve():
    assert regret_curve([3.0, 2.0, 2.0, 1.5], 1.0) == [2.0, 1.0, 1.0, 0.5]
    assert regret_curve([3.0, 0.5], 1.0) == [2.5, 0.0]  # a visit below the reference lowers f*


# ---- a visit on ProsthesisTune-v0 -------------------------------------------------------------------


def test_a_visit_starts_at_the_default_fit_and_keeps_its_best():
    v = run_visit("cma", 2, trials=4, seed=0, env_kwargs=SHORT)
    assert len(v["trials"]) == 4 and v["patient"]["seed"] == 2
    objs = [r["objective"] for r in v["trials"]]
    assert objs[0] == v["default"]["objective"]  # trial 1 walks the default fit on the same walk
    assert v["best_so_far"] == list(np.minimum.accumulate(objs))
    assert v["best"]["objective"] == min(objs)
    assert set(v["heldout"]) == {"best_objective", "default_objective"}
    assert v["heldout"]["default_objective"] != v["default"]["objective"]  # another walk
    again = run_visit("cma", 2, trials=4, seed=0, env_kwargs=SHORT)
    assert again["trials"] == v["trials"] and again["heldout"] == v["heldout"]


@pytest.mark.parametrize("kwargs, match", [({"trials": 0}, "trials"), ({"patient_seed": -1}, "patient seed"),
                                           ({"method": "grid"}, "method")])
def test_a_visit_refuses_bad_input(kwargs, match):
    args = {"method": "random", "patient_seed": 0, "trials": 2, **kwargs}
    with pytest.raises(UsageError, match=match):
        run_visit(args.pop("method"), args.pop("patient_seed"), env_kwargs=SHORT, **args)


def _cli(*argv, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "prosthesis_env.cli", "personalize", *argv], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


@pytest.mark.parametrize("argv, match", [
    (["--patient-seed", "0", "--trials", "0"], "trials: must be >= 1"),
    (["--patient-seed", "-2"], "patient seed: must be >= 0"),
    (["--patient-seed", "x"], "patient seed: expected an int"),
    (["--patient-seed", "0", "--method", "grid"], "invalid choice"),
    ([], "--patient-seed"),
    (["--benchmark"], "--out"),
    (["--patient-seed", "0", "--params", "stance_damping,knee_stiffness"], "--params: params: unknown"),
])
def test_the_command_refuses_bad_input(argv, match):
    out = _cli(*argv)
    assert out.returncode == 2 and match in out.stderr, out.stderr


def test_the_command_prints_the_best_setting_and_writes_its_files(tmp_path):
    out = _cli("--patient-seed", "1", "--method", "random", "--trials", "3", "--trial-seconds", "4",
               "--json", str(tmp_path / "v.json"), "--plot", str(tmp_path / "r.png"))
    assert out.returncode == 0, out.stderr
    v = json.loads((tmp_path / "v.json").read_text())
    assert "stance_damping" in out.stdout and "default fit" in out.stdout and "held-out walk" in out.stdout
    assert f"best {v['best']['objective']:.4f}, default fit {v['default']['objective']:.4f}" in out.stdout
    assert len(v["regret"]) == 3 and v["regret"][-1] == 0.0 and v["regret_reference"] == "the best of this visit"
    assert (tmp_path / "r.png").stat().st_size > 1000
    sub = _cli("--patient-seed", "1", "--method", "cma", "--trials", "2", "--trial-seconds", "4",
               "--params", "terminal_damping,load_on", "--json", str(tmp_path / "s.json"))
    assert sub.returncode == 0, sub.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    assert list(s["best"]["params"]) == ["terminal_damping", "load_on"] and len(s["trials"][0]["setting"]) == 2


# ---- the benchmark ----------------------------------------------------------------------------------


def test_the_quick_benchmark_writes_its_files_and_reuses_its_reference(tmp_path):
    kw = {"patients": 3, "seeds": 1, "trials": 5, "methods": ("random", "cma"), "reference_trials": 6,
          "env_kwargs": SHORT, "bootstrap_reps": 200, "log": lambda s: None}
    res = benchmark(tmp_path, **kw)
    for name in ("results.json", "summary.md", "regret.png", "reference.json"):
        assert (tmp_path / name).stat().st_size > 100, name
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["setup"]["patients"] == 3 and set(saved["table"]) == {"random", "cma"}
    for m, c in res["curves"].items():
        assert len(c["iqm"]) == 5
        assert all(lo <= q + 1e-12 and q <= hi + 1e-12 for lo, q, hi in zip(c["ci_low"], c["iqm"], c["ci_high"]))
        assert np.all(np.diff(c["iqm"]) <= 1e-12) and all(0.0 <= q <= 1.0 + 1e-12 for q in c["iqm"]), m
        assert res["table"][m]["visits"] == 3
    for p in res["patients"]:
        assert p["f_star"] <= p["reference"]["objective"] and p["f_star"] <= p["default"]
    md = (tmp_path / "summary.md").read_text()
    assert "| random |" in md and "| cma |" in md and "median / IQM regret at 5" in md
    env_kwargs = saved["setup"]["env_kwargs"]
    ref = load_reference(tmp_path / "reference.json", 0, env_kwargs)
    assert ref is not None and ref["trials"] == 6 and ref["objective"] == res["patients"][0]["reference"]["objective"]
    # a second run reads the cached references (a cache it could not have written: a marked value)
    cache = json.loads((tmp_path / "reference.json").read_text())
    (key,) = cache
    cache[key]["0"]["objective"] = -123.0
    (tmp_path / "reference.json").write_text(json.dumps(cache))
    res2 = benchmark(tmp_path, **{**kw, "methods": ("random",)})
    assert res2["patients"][0]["reference"]["objective"] == -123.0 and res2["patients"][0]["f_star"] == -123.0


def test_the_benchmark_refuses_bad_input(tmp_path):
    with pytest.raises(UsageError, match="methods"):
        benchmark(tmp_path, patients=1, methods=("grid",))
    with pytest.raises(UsageError, match="trials"):
        benchmark(tmp_path, patients=0)


# ---- the RL tuner ------------------------------------------------------------------------------------


@pytest.mark.slow
def test_the_policy_training_script_smoke_and_the_policy_tuner(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "train_tune_policy.py"), "--out", str(tmp_path),
                          "--timesteps", "8", "--n-steps", "4", "--n-envs", "1", "--visit-trials", "2",
                          "--trial-seconds", "1"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-3000:]
    model = tmp_path / "model.zip"
    assert model.is_file() and json.loads((tmp_path / "train.json").read_text())["timesteps"] == 8
    # the tuner loads the weights as data (model.pt), never SB3's pickled zip: it may be gone
    assert (tmp_path / "model.pt").is_file()
    model.unlink()
    a = run_visit("policy", 0, trials=2, env_kwargs={"trial_seconds": 1.0}, model=model, heldout=False)
    b = run_visit("policy", 0, trials=2, env_kwargs={"trial_seconds": 1.0}, model=model, heldout=False)
    assert len(a["trials"]) == 2
    pairs = [[(r["setting"], r["objective"]) for r in v["trials"]] for v in (a, b)]
    assert pairs[0] == pairs[1]
    assert all(np.all(np.abs(r["setting"]) <= 1.0) for r in a["trials"])
