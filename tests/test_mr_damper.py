"""The MR damper shared by the environments: bounds, lag, rate limit, dissipativity, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from prosthesis_env.devices import design
from prosthesis_env.devices.mr_damper import (
    MRDamper,
    MRDamperParams,
    action_to_value,
    damper_force,
    damper_step,
    first_order_lag,
)


def test_defaults_relative_to_the_paper_design():
    p = MRDamperParams()
    beta_d = design.damping_coefficient(40.0, design.spring_stiffness(40.0, 0.15))
    assert p.beta_max == pytest.approx(2.5 * beta_d)
    assert p.beta_max / p.beta_min == pytest.approx(10.0)
    assert p.beta_min < beta_d < p.beta_max
    assert p.tau_s == 0.015
    assert not p.variable_stiffness
    assert MRDamperParams.for_load(40.0, 0.15) == p


def test_mapping_endpoints():
    d = MRDamper()
    p = d.params
    d.command(-1.0)
    assert d.beta_target == pytest.approx(p.beta_min)
    d.command(1.0)
    assert d.beta_target == pytest.approx(p.beta_max)
    d.command(0.0)
    assert d.beta_target == pytest.approx(0.5 * (p.beta_min + p.beta_max))
    d.command(np.array([7.0], dtype=np.float32))  # clipped, arrays of one element accepted
    assert d.beta_target == pytest.approx(p.beta_max)
    assert action_to_value(np.array([-1.0, 1.0]), 2.0, 4.0).tolist() == [2.0, 4.0]


def test_lag_time_constant():
    d = MRDamper(MRDamperParams(tau_s=0.02))
    d.reset(beta0=d.params.beta_min)
    d.command(1.0)
    span = d.params.beta_max - d.params.beta_min
    for _ in range(20):
        d.step(0.001)  # 20 ms in 1 ms steps = one tau
    assert (d.beta - d.params.beta_min) / span == pytest.approx(1 - math.exp(-1), rel=1e-9)
    one = MRDamper(MRDamperParams(tau_s=0.02))
    one.command(1.0)
    one.step(0.02)  # the same in one step: the lag is exact, not Euler
    assert one.beta == pytest.approx(d.beta, rel=1e-12)
    assert first_order_lag(1.0, 3.0, 0.5, 0.0) == 3.0


def test_bounds_hold_for_any_command_sequence():
    rng = np.random.default_rng(0)
    d = MRDamper()
    for a in rng.uniform(-3, 3, size=500):
        d.command(a)
        d.step(float(rng.uniform(0, 0.05)))
        assert d.params.beta_min <= d.beta <= d.params.beta_max


def test_force_is_dissipative():
    d = MRDamper()
    rng = np.random.default_rng(1)
    for a, v in zip(rng.uniform(-1, 1, 100), rng.normal(0, 2, 100)):
        d.command(a)
        d.step(0.01)
        f = d.force(0.0, v)
        assert f * v <= 0.0
    assert damper_force(0.0, 1.0, 0.0, -5.0) == 0.0  # a negative beta never injects energy
    assert np.all(damper_force(0.0, np.array([-1.0, 1.0]), 0.0, 10.0) == [10.0, -10.0])


def test_nan_and_inf_actions_are_rejected():
    d = MRDamper()
    with pytest.raises(ValueError, match="action_beta.*finite"):
        d.command(float("nan"))
    with pytest.raises(ValueError, match="action_beta.*finite"):
        d.command(np.array([np.inf]))
    with pytest.raises(ValueError, match="dt"):
        d.step(float("nan"))


def test_variable_stiffness_and_rate_limit():
    p = MRDamperParams(k_min=5000.0, k_max=20000.0, k_rate_limit=1.0e5)
    d = MRDamper(p)
    assert d.k == 5000.0
    d.command(0.0, action_k=1.0)
    assert d.k_target == 20000.0
    d.step(0.01)  # at most 1e5 N/m/s * 0.01 s = 1000 N/m
    assert d.k == pytest.approx(6000.0)
    for _ in range(100):
        d.step(0.01)
    assert d.k == pytest.approx(20000.0)
    assert d.force(0.01, 0.0) == pytest.approx(-200.0)
    with pytest.raises(ValueError, match="action_k"):
        d.command(0.0, action_k=float("nan"))
    with pytest.raises(ValueError, match="action_k"):
        MRDamper().command(0.0, action_k=0.5)  # no variable stiffness
    assert damper_step(0.0, 0.0, 0.0, 10.0, 0.1, 0.0, 0.0, math.inf, math.inf) == (0.0, 10.0)  # no rate limit


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"beta_min": -1.0}, "beta_min"),
        ({"beta_max": 10.0, "beta_min": 20.0}, "beta_max"),
        ({"tau_s": float("nan")}, "tau_s"),
        ({"k_min": 1.0}, "k_min"),
        ({"k_min": 10.0, "k_max": 5.0}, "k_max"),
        ({"k_rate_limit": 0.0}, "k_rate_limit"),
    ],
)
def test_params_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        MRDamperParams(**kwargs)


def test_reset_checks_bounds():
    d = MRDamper()
    with pytest.raises(ValueError, match="beta0"):
        d.reset(beta0=1e9)
    d.reset(beta0=d.params.beta_max, k0=1000.0)
    assert d.beta == d.params.beta_max and d.k == 1000.0 and d.beta_target == d.beta
