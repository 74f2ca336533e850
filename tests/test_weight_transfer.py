"""The prosthetic → sound weight transfer: the hop, and the hips' activation lag.

On the v1 gait the trailing prosthetic hip's pre-swing pull, reacted by the leading leg's locked
knee, launches the body at every sound heel strike; the total vGRF then falls to about 0.12 BW
(docs/walking.md, "The patient issue").  ``gait.activation_time`` passes the hips' torques through a
muscle's first-order activation lag (0, the v0 and v1 gaits: none).
"""

import pytest

from prosthesis_env.config import ConfigError
from prosthesis_env.gait.params import GaitParams

SIMILAR = {"gait.similarity": 1.0}
SECONDS = 8.0


@pytest.fixture(scope="module")
def walks():
    from prosthesis_env.commands.walk import run_walk

    out = {}
    for name, extra in (("v1", {}), ("lagged", {"gait.activation_time": 0.01})):
        m, *_ = run_walk(SECONDS, overrides={**SIMILAR, **extra})
        out[name] = m
    return out


def test_the_v1_gait_hops_at_the_weight_transfer(walks):
    m = walks["v1"]
    assert not m["fell"]
    assert m["min_total_vgrf_bw"] < 0.2  # measured 0.16 over 3-8 s


def test_the_activation_lag_smooths_the_hips_torques_and_softens_the_hop(walks):
    base, m = walks["v1"], walks["lagged"]
    assert not m["fell"]
    for side in ("r", "l"):  # measured 1.98 -> 0.51 and 2.41 -> 0.81 N·m/kg
        key = f"max_torque_change_5ms_hip_nm_per_kg_{side}"
        assert m[key] < 0.6 * base[key], key
    assert m["min_total_vgrf_bw"] > base["min_total_vgrf_bw"] + 0.15  # 0.16 -> 0.45 BW
    assert m["at_torque_limit_hip_pct_r"] < base["at_torque_limit_hip_pct_r"]  # 7.5 -> 4.4 %


def test_the_lag_state_is_used_only_when_asked():
    """At 0 the hips' activation slots stay 0 (the v1 walk, bit for bit); with a lag they carry the
    torques the hips apply."""
    from prosthesis_env.commands.walk import run_walk
    from prosthesis_env.gait import controller as gc

    _, w, *_ = run_walk(1.0, overrides=SIMILAR)
    assert w.cs[gc.S_ACT_R] == 0.0 and w.cs[gc.S_ACT_L] == 0.0
    _, w, *_ = run_walk(1.0, overrides={**SIMILAR, "gait.activation_time": 0.01})
    assert w.cs[gc.S_ACT_R] != 0.0 and w.cs[gc.S_ACT_L] != 0.0


@pytest.mark.parametrize("value", [-0.01, 0.5, float("nan")])
def test_out_of_range_lags_are_refused(value):
    with pytest.raises(ConfigError, match="activation_time"):
        GaitParams(activation_time=value)
