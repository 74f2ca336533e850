"""The patient's motor noise (``patient.motor_noise``, gait/motor_noise.py): stride-to-stride
variability that is a function of the walk's seed."""

import pickle

import numpy as np
import pytest

from prosthesis_env.commands.walk import run_walk
from prosthesis_env.errors import ConfigError
from prosthesis_env.gait.motor_noise import NOISE_TAU_S, noise_torques
from prosthesis_env.gait.walker import WalkConfig, Walker


def _walk(noise, seed, seconds=3.0):
    w = Walker(WalkConfig.load(overrides={"patient.motor_noise": noise}))
    w.reset(rng=None if seed is None else np.random.default_rng(seed))
    w.run(seconds)
    return w


def test_the_noise_is_a_band_limited_gaussian_of_the_given_deviation():
    h, n = 1e-3, 200_000
    state, tau = np.zeros(4), np.zeros(10)
    out = np.empty(n)
    for i in range(n):
        tau[:] = 0.0
        noise_torques(12345.0, float(i), 2.0, h, state, tau)
        out[i] = tau[3]
    assert out.std() == pytest.approx(2.0, rel=0.05) and abs(out.mean()) < 0.1
    lag = int(NOISE_TAU_S / h)  # first-order low-pass: correlation exp(-1) one time constant apart
    r = np.corrcoef(out[:-lag], out[lag:])[0, 1]
    assert r == pytest.approx(np.exp(-1.0), abs=0.05)
    assert tau[5] == tau[6] == 0.0  # the prosthetic knee and ankle are the device's, not the patient's


def test_no_noise_leaves_the_walk_as_it_was_and_noise_follows_the_seed():
    base, off = _walk(0.0, 4), _walk(0.0, None)
    assert np.array_equal(base.sim.q, off.sim.q)  # no draw from the reset's generator without noise
    a, b, c = _walk(0.002, 4), _walk(0.002, 4), _walk(0.002, 5)
    assert np.array_equal(a.sim.q, b.sim.q)
    assert not np.array_equal(a.sim.q, c.sim.q) and not np.array_equal(a.sim.q, base.sim.q)


def test_a_noisy_walker_pickles_and_continues_bit_for_bit():
    w = _walk(0.002, 9, seconds=1.0)
    twin = pickle.loads(pickle.dumps(w))
    w.run(1.0)
    twin.run(1.0)
    assert np.array_equal(w.sim.q, twin.sim.q)


def test_noise_gives_the_strides_variability_without_a_fall():
    quiet, *_ = run_walk(30.0)
    noisy, *_ = run_walk(30.0, overrides={"patient.motor_noise": 0.002})
    assert not noisy["fell"]
    assert quiet["stride_time_cv_pct_l"] < 1.0 < noisy["stride_time_cv_pct_l"]


def test_the_noise_is_bounded():
    with pytest.raises(ConfigError, match="motor_noise"):
        WalkConfig.load(overrides={"patient.motor_noise": -0.01})
    with pytest.raises(ConfigError, match="motor_noise"):
        WalkConfig.load(overrides={"patient.motor_noise": 0.5})
