"""The same gait controller on both backends: the in-house LCP loop and PyBullet."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pybullet")

from prosthesis_env.gait.metrics import gait_metrics  # noqa: E402
from prosthesis_env.gait.walker import WalkConfig, Walker  # noqa: E402
from prosthesis_env.gait.walker_pybullet import PyBulletWalker, make_walker  # noqa: E402
from prosthesis_env.resources import default_walk_config_path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SECONDS = 20.0
T_START = 5.0


@pytest.fixture(scope="module")
def cfg():
    return WalkConfig.load(default_walk_config_path())


@pytest.fixture(scope="module")
def walks(cfg):
    """20 s on each backend from the same start; (walker, metrics) per backend."""
    out = {}
    for backend in ("lcp", "pybullet"):
        w = make_walker(cfg, backend, max_seconds=SECONDS + 1.0)
        w.reset()
        w.run(SECONDS)
        m = gait_metrics(w.signals(), w.events(), cfg.biped.patient.mass_kg, t_start=T_START)
        out[backend] = (w, m)
    yield out
    out["pybullet"][0].close()


def test_make_walker_backends(cfg):
    assert type(make_walker(cfg, max_seconds=1.0)) is Walker
    w = make_walker(cfg, "pybullet", max_seconds=1.0)
    try:
        assert isinstance(w, PyBulletWalker) and isinstance(w, Walker)
    finally:
        w.close()
    with pytest.raises(ValueError, match="lcp.*pybullet"):
        make_walker(cfg, "mujoco")


def test_same_controller_walks_20s_on_both_backends(walks):
    for backend, (w, m) in walks.items():
        assert not w.fell, backend
        assert w.time == pytest.approx(SECONDS), backend
        assert m["strides"] >= 8, backend
    ml, mb = walks["lcp"][1], walks["pybullet"][1]
    for key in ("speed_m_s", "step_length_m", "cadence_steps_min"):
        assert mb[key] == pytest.approx(ml[key], rel=0.10), key


def test_pybullet_walk_respects_torque_limits_and_keeps_the_kinematic_model(walks, cfg):
    w, _ = walks["pybullet"]
    g, mass = cfg.gait, cfg.biped.patient.mass_kg
    sig = w.signals()
    lim = {"hip": g.hip_torque_limit, "knee": g.knee_torque_limit, "ankle": g.ankle_torque_limit}
    for j in ("hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l"):
        # the recorded torques are the ones Bullet applied
        assert np.abs(sig[f"tau_{j}"]).max() <= lim[j[:-2]] * mass * (1 + 1e-9), j
    # the in-house backend carries Bullet's state: observation() and the recorded signals agree
    np.testing.assert_array_equal(w.sim.q, w.bullet.q)
    np.testing.assert_array_equal(w.sim.v, w.bullet.v)
    assert w.bullet.time == pytest.approx(w.time)
    obs = w.observation()
    assert obs["speed_m_s"] == pytest.approx(sig["com_vx"][-1])
    assert w.counts[0] == round(SECONDS / cfg.h)


def test_cli_walk_pybullet_json():
    cmd = [sys.executable, "-c", "import sys; from prosthesis_env.cli import main; sys.exit(main())",
           "walk", "--backend", "pybullet", "--seconds", "1", "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    # pybullet's C library may print its build time on stdout too
    res, _ = json.JSONDecoder().raw_decode(out.stdout[out.stdout.index("{"):])
    assert res["backend"] == "pybullet" and not res["fell"] and res["physics_error"] is None
    assert res["seconds"] == pytest.approx(1.0)


def test_cli_walk_pybullet_series(tmp_path):
    from prosthesis_env.gait.series import SERIES_COLUMNS

    csv = tmp_path / "pb.csv"
    cmd = [sys.executable, "-c", "import sys; from prosthesis_env.cli import main; sys.exit(main())",
           "walk", "--backend", "pybullet", "--seconds", "0.5", "--series", str(csv)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    with open(csv) as fh:
        assert fh.readline().strip().split(",")[: len(SERIES_COLUMNS)] == list(SERIES_COLUMNS)
        assert sum(1 for _ in fh) == 500


def test_missing_pybullet_names_the_extra():
    code = (
        "import sys\n"
        "sys.modules['pybullet'] = None  # as if not installed\n"
        "from prosthesis_env.gait.walker_pybullet import make_walker\n"
        "make_walker(None, 'lcp', max_seconds=1.0)  # the in-house walker needs no pybullet\n"
        "try:\n"
        "    make_walker(None, 'pybullet', max_seconds=1.0)\n"
        "except ImportError as exc:\n"
        "    print(type(exc).__name__, exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO,
                         env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ImportError") and "pip install 'prosthesis_env[pybullet]'" in out.stdout
