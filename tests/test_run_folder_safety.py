"""Issue 31: run folders that run no code and lose no training.

The lock that cannot jam, faults that are one line, the run folder's safe (code-free) format, and
resumes that never lose work.  Bad-input rows of the same issue are in tests/test_agents.py
(BAD_INPUTS) and tests/test_bad_input.py (BAD)."""

from __future__ import annotations

import errno
import json
import os
import time

import pytest

from prosthesis_agents.runlock import UNREADABLE_GRACE_S, RunLock
from prosthesis_env.errors import UsageError

# ---- the lock ------------------------------------------------------------------------------------


def _full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_while_the_lock_is_written_leaves_no_lock(tmp_path, monkeypatch):
    lock = RunLock(tmp_path / "train.lock")
    with monkeypatch.context() as m:
        m.setattr(os, "fsync", _full_disk)
        with pytest.raises(UsageError, match="cannot write the lock .*No space left on device; nothing was left"):
            lock.acquire("prosthesis train ...")
    assert os.listdir(tmp_path) == [] and not lock.held
    lock.acquire("prosthesis train ...")  # the disk has room again: nothing jams
    assert json.loads(lock.path.read_text())["pid"] == os.getpid()
    lock.release()
    assert os.listdir(tmp_path) == []


def test_an_unreadable_lock_is_stale_after_a_minute(tmp_path, capsys):
    assert UNREADABLE_GRACE_S == 60.0
    path = tmp_path / "train.lock"
    path.write_bytes(b"")  # what a trainer killed between creating and writing an older lock left
    young = time.time() - 30
    os.utime(path, (young, young))
    with pytest.raises(UsageError, match="being written"):
        RunLock(path).acquire()
    old = time.time() - 61
    os.utime(path, (old, old))
    lock = RunLock(path)
    lock.acquire()
    err = capsys.readouterr().err
    assert "taking over the stale lock" in err and "unreadable for 6" in err, err
    assert json.loads(path.read_text())["pid"] == os.getpid()
    lock.release()
    assert not path.exists()


# ---- a run folder holds data, not code -----------------------------------------------------------

import base64  # noqa: E402
import contextlib  # noqa: E402
import hashlib  # noqa: E402
import io  # noqa: E402
import pathlib  # noqa: E402
import pickle  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import zipfile  # noqa: E402

import yaml  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
# 2 workers x 64 steps = 128 steps per rollout; 3 rollouts; a checkpoint and an evaluation each 128
TINY = {"env_id": "ProsthesisDrop-v0", "n_envs": 2, "total_timesteps": 384, "seed": 3, "eval_freq": 128,
        "eval_episodes": 2, "checkpoint_freq": 128, "keep_checkpoints": 2,
        "ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 2}}


def _cli(*args, timeout=180) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "prosthesis_env.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def _main(*args) -> tuple[int, str, str]:
    from prosthesis_env.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def _hashes(root: pathlib.Path) -> dict[str, str]:
    return {str(p.relative_to(root)): ("dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(root.rglob("*"))}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("safety")
    (tmp / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    run = tmp / "run"
    r = _cli("train", "--config", tmp / "tiny.yaml", "--out", run)
    assert r.returncode == 0, r.stdout + r.stderr
    return run


class _Payload:
    """Unpickling this creates the file ``marker`` (code a run folder must never run)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _plant_pickle(path: pathlib.Path, marker) -> None:
    path.write_bytes(pickle.dumps(_Payload(marker)))


def _plant_zip(path: pathlib.Path, marker) -> None:
    """Replace the cloudpickled entries of an SB3 ``model.zip``'s ``data`` (clip_range, lr_schedule, ...)."""
    with zipfile.ZipFile(path) as z:
        members = {name: z.read(name) for name in z.namelist()}
    data = json.loads(members["data"])
    planted = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
    n = 0
    for value in data.values():
        if isinstance(value, dict) and ":serialized:" in value:
            value[":serialized:"] = planted
            n += 1
    assert n >= 2, "no cloudpickled entry to plant into"
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(path, "w") as z:
        for name, content in members.items():
            z.writestr(name, content)


def test_a_planted_payload_never_runs_on_evaluate_or_resume(trained, tmp_path):
    """The issue's case: a ``__reduce__`` payload planted into every pickle of a run folder
    (vecnormalize.pkl and model.zip's data entries, the best model's and the checkpoints') never
    runs on evaluate nor on --resume; the folder evaluates and resumes from its safe files."""
    run = tmp_path / "run"
    shutil.copytree(trained, run)
    marker = tmp_path / "PAYLOAD_RAN"
    for p in run.rglob("*.pkl"):
        _plant_pickle(p, marker)
    for p in run.rglob("*.zip"):
        _plant_zip(p, marker)
    probe = tmp_path / "probe"  # the planted files are live: unpickling one runs the payload
    _plant_pickle(tmp_path / "live.pkl", probe)
    pickle.loads((tmp_path / "live.pkl").read_bytes())
    assert probe.exists()

    for load in ("final", "best", "checkpoint"):
        rc, out, err = _main("evaluate", run, "--episodes", 1, "--load", load)
        assert not marker.exists(), f"evaluate --load {load} ran the planted payload"
        assert rc == 0, err
    r = _cli("train", "--out", run, "--resume", "--total-timesteps", 512)
    assert not marker.exists(), "--resume ran the planted payload"
    assert r.returncode == 0 and "from step 384" in r.stdout, r.stdout + r.stderr
    rc, out, err = _main("evaluate", run, "--episodes", 1)
    assert rc == 0 and not marker.exists(), err


# ---- resume never loses work ---------------------------------------------------------------------


def _weights_step(path: pathlib.Path) -> int:
    from prosthesis_agents.safe_format import load_weights

    return load_weights(path)["num_timesteps"]


ESCAPE = {"step": 999, "weights": "../../otherrun/checkpoints/ckpt_0000000999.pt",
          "statistics": "../../otherrun/checkpoints/ckpt_0000000999_vecnormalize.npz",
          "model": "../../otherrun/checkpoints/ckpt_0000000999.zip"}


@pytest.mark.parametrize("manifest, why", [
    ('{"step": 3', "not a valid manifest"),                 # the truncated manifest
    ("[1, 2]", "not a valid manifest"),                     # was an AttributeError traceback
    (json.dumps(ESCAPE), "not a valid manifest"),           # was followed outside the folder
    ('{"step": 384, "weights": "ckpt_0000000384.pt", "statistics": "gone.npz", "model": "x.zip"}', "does not load"),
    (None, "is missing"),
], ids=["truncated", "a-list", "escaping", "missing-file", "no-manifest"])
def test_a_bad_manifest_resumes_from_the_newest_checkpoint_that_loads(trained, tmp_path, manifest, why):
    run = tmp_path / "run"
    shutil.copytree(trained, run)
    other = tmp_path / "otherrun" / "checkpoints"  # what the escaping manifest names: never read
    other.mkdir(parents=True)
    (other / "ckpt_0000000999.pt").write_bytes(b"not to be read")
    latest = run / "checkpoints" / "latest.json"
    if manifest is None:
        latest.unlink()
    else:
        latest.write_text(manifest)
    best = (run / "best_model.pt").read_bytes()
    r = _cli("train", "--out", run, "--resume", "--total-timesteps", 512)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and why in r.stderr, r.stderr
    assert "resuming from the newest checkpoint that loads, ckpt_0000000384.pt" in r.stderr, r.stderr
    assert "from step 384" in r.stdout and "starting from step 0" not in r.stdout, r.stdout
    assert _weights_step(run / "model.pt") == 512
    assert json.loads(latest.read_text())["step"] == 512
    steps = [e["timesteps"] for e in json.loads((run / "evaluations.json").read_text())]
    assert steps == [0, 128, 256, 384, 512]
    if (run / "best_model.pt").read_bytes() != best:  # replaced only by a better evaluation after 384
        assert json.loads((run / "best_model.json").read_text())["timesteps"] == 512
    assert os.listdir(other) == ["ckpt_0000000999.pt"]


def test_a_damaged_newest_checkpoint_falls_back_to_the_one_before(trained, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(trained, run)
    newest = run / "checkpoints" / "ckpt_0000000384.pt"
    newest.write_bytes(newest.read_bytes()[:100])
    r = _cli("train", "--out", run, "--resume", "--total-timesteps", 384)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ckpt_0000000384.pt, which does not load" in r.stderr and "from step 256" in r.stdout, r.stdout + r.stderr
    assert _weights_step(run / "model.pt") == 384


def test_a_run_with_the_largest_seed_resumes(tmp_path):
    """The issue's case: seed 2**32 - 1 trained, but --resume crashed at seed + start (and had
    changed config.yaml and history.json first): seed + offset is taken modulo 2**32."""
    cfg = tmp_path / "one.yaml"
    cfg.write_text(yaml.safe_dump({**TINY, "n_envs": 1, "total_timesteps": 64, "eval_freq": 0, "eval_episodes": 1,
                                   "checkpoint_freq": 64, "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 1}}))
    run = tmp_path / "run"
    r = _cli("train", "--config", cfg, "--out", run, "--seed", 2**32 - 1)
    assert r.returncode == 0, r.stdout + r.stderr
    r = _cli("train", "--out", run, "--resume", "--total-timesteps", 128)
    assert r.returncode == 0 and "from step 64" in r.stdout, r.stdout + r.stderr
    assert yaml.safe_load((run / "config.yaml").read_text())["seed"] == 2**32 - 1
    assert [h["from_step"] for h in json.loads((run / "history.json").read_text())] == [0, 64]


# ---- SIGTERM stops training within seconds, at any moment ----------------------------------------

import signal  # noqa: E402

#: evaluations and checkpoints every rollout, several epochs per update: a signal lands in any phase
BUSY = {**TINY, "total_timesteps": 10_000_000, "eval_freq": 128, "eval_episodes": 1, "checkpoint_freq": 128,
        "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 8}}


def _sigterm_after(tmp_path, name: str, delay_s: float, vec_env: str, group: bool = False):
    """Start a training run, wait until it trains, wait ``delay_s``, SIGTERM it (its whole process
    group with ``group``: what a scheduler or Ctrl-C does); returns the process after it exited,
    its stderr, the seconds it took to exit and the run folder."""
    cfg = tmp_path / f"{name}.yaml"
    cfg.write_text(yaml.safe_dump({**BUSY, "vec_env": vec_env}))
    run = tmp_path / name
    proc = subprocess.Popen([sys.executable, "-m", "prosthesis_env.cli", "train", "--config", str(cfg), "--out",
                             str(run)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.time() + 120
        while not (run / "checkpoints" / "latest.json").is_file():  # training, one checkpoint written
            assert proc.poll() is None and time.time() < deadline, proc.communicate()
            time.sleep(0.02)
        time.sleep(delay_s)
        t0 = time.time()
        if group:
            os.killpg(proc.pid, signal.SIGTERM)
        else:
            proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)  # a deadlock fails here
        return proc, err, time.time() - t0, run
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _stopped_cleanly(proc, err, took, run):
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted; continue with: prosthesis train --out" in err, err
    assert took < 15, f"{took:.1f} s to stop"
    assert not (run / "train.lock").exists()


def test_sigterm_stops_training_and_the_run_resumes(tmp_path):
    proc, err, took, run = _sigterm_after(tmp_path, "subproc", 0.7, "subproc")
    _stopped_cleanly(proc, err, took, run)
    step = json.loads((run / "checkpoints" / "latest.json").read_text())["step"]
    r = _cli("train", "--out", run, "--resume", "--total-timesteps", step + 128)
    assert r.returncode == 0 and f"from step {step}" in r.stdout, r.stdout + r.stderr


MOMENTS = ([("subproc", False, d) for d in (0.0, 0.13, 0.31, 0.55, 0.9, 1.4, 2.2)]
           + [("subproc", True, d) for d in (0.2, 0.7, 1.6)] + [("batched", False, d) for d in (0.1, 0.6, 1.5)])


@pytest.mark.slow
@pytest.mark.parametrize("vec_env, group, delay_s", MOMENTS)
def test_sigterm_at_many_moments(tmp_path, delay_s, vec_env, group):
    """Rollouts, updates, evaluations and checkpoints follow one another every ~0.2 s here: a
    signal at these delays lands in each of them (the issue's deadlock: the trainer and its
    SubprocVecEnv workers blocked on their pipes after a SIGTERM mid-exchange)."""
    _stopped_cleanly(*_sigterm_after(tmp_path, f"{vec_env}{int(group)}", delay_s, vec_env, group))


# ---- faults are one line each --------------------------------------------------------------------

_FULL_DISK = """
import errno, os, sys
import prosthesis_agents.run_files as rf
real, seen = rf.atomic_write, []
def atomic_write(path, mode="wb"):
    if {match!r} in str(path):
        seen.append(path)
        if len(seen) >= {nth}:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
    return real(path, mode)
rf.atomic_write = atomic_write
from prosthesis_env.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("match, nth, kept", [
    ("checkpoints/ckpt_", 5, "its last complete checkpoint is step 128"),  # the second checkpoint (4 files each)
    ("evaluations.json", 3, "its last complete checkpoint is step 128"),   # the evaluation at step 256
    ("training_curve.png", 1, "it has no checkpoint yet"),                 # the first evaluation's plot
], ids=["checkpoint", "evaluation", "plot"])
def test_a_full_disk_while_training_is_one_line_and_the_run_resumes(tmp_path, match, nth, kept):
    """The issue's case: a full disk during a checkpoint printed 4 tracebacks.  Now one line, exit 1,
    the lock released, every file complete, and the run resumes from its last checkpoint."""
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump({**TINY, "total_timesteps": 640}))
    run = tmp_path / "run"
    r = subprocess.run([sys.executable, "-c", _FULL_DISK.format(match=match, nth=nth), "train", "--config", str(cfg),
                        "--out", str(run)], cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert r.returncode == 1, r.stdout + r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "No space left on device" in lines[0] and f"consistent ({kept})" in lines[0], lines[0]
    assert "continue with: prosthesis train --out" in lines[0] and not (run / "train.lock").exists()
    assert not list(run.rglob(".*.tmp"))  # no temporary left behind
    r = _cli("train", "--out", run, "--resume")
    assert r.returncode == 0, r.stdout + r.stderr
    assert _weights_step(run / "model.pt") == 640


def test_evaluate_plot_on_a_full_disk_is_one_line_after_the_table(trained, tmp_path, monkeypatch):
    import prosthesis_agents.media as media

    @contextlib.contextmanager
    def full(path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        yield  # pragma: no cover

    monkeypatch.setattr(media, "_atomic_path", full)
    rc, out, err = _main("evaluate", trained, "--episodes", 1, "--plot", tmp_path / "eval.png")
    assert rc == 1 and "return" in out, (out, err)  # the table was printed
    assert err.count("\n") == 1 and "cannot write the plot" in err and "No space left" in err, err
    assert not (tmp_path / "eval.png").exists()


@pytest.mark.parametrize("plot, named", [("a_file/x.png", "its folder"), ("no_such/x.png", "does not exist"),
                                         (".", "is a folder")])
def test_evaluate_checks_plot_and_video_before_it_runs(trained, tmp_path, monkeypatch, plot, named):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("x")
    for option in ("--plot", "--video"):
        before = _hashes(tmp_path)
        t0 = time.time()
        rc, out, err = _main("evaluate", trained, "--episodes", 50, option, plot)
        assert rc == 2 and option in err and named in err and err.count("\n") == 1, err
        assert time.time() - t0 < 5 and out == ""  # refused before the 50 episodes
        assert _hashes(tmp_path) == before
