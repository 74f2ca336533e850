"""The paper's passive prosthesis drop (§3): the hybrid simulation, its parameters and its CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from prosthesis_env import drop
from prosthesis_env.commands.drop import run as drop_run
from prosthesis_env.config import ConfigError
from prosthesis_env.devices import design
from prosthesis_env.drop import CONTACT, FLIGHT, simulate_event
from prosthesis_env.model.drop_model import DropParams

G = 9.81


@pytest.fixture(scope="module")
def paper():
    return simulate_event(DropParams())


@pytest.fixture(scope="module")
def bouncy():
    return simulate_event(DropParams(eps=0.5))


# --- parameters and design formulas ------------------------------------------------------------


def test_design_values_of_the_paper():
    p = DropParams()
    assert p.d_m == pytest.approx(0.31)
    assert p.k_value == pytest.approx(40 * G / (0.2 * 0.15))
    assert p.beta_value == pytest.approx(2 * math.sqrt(2) / 2 * math.sqrt(40 * p.k_value))
    assert design.natural_frequency(40, p.k_value) == pytest.approx(math.sqrt(p.k_value / 40))
    assert design.damping_ratio(40, p.k_value, p.beta_value) == pytest.approx(math.sqrt(2) / 2)
    assert DropParams(k=5000.0, beta=300.0).beta_value == 300.0


@pytest.mark.parametrize(
    "overrides, field",
    [
        ({"m0": -1.0}, "m0"),
        ({"m1": -40.0}, "m1"),
        ({"l0": 0.0}, "l0"),
        ({"g": float("nan")}, "g"),
        ({"k": float("inf")}, "k"),
        ({"eps": 1.5}, "eps"),
        ({"beta": -1.0}, "beta"),
        ({"q0": 0.1}, "q0"),
        ({"t_end": 0.0}, "t_end"),
    ],
)
def test_bad_parameters_are_rejected_naming_the_field(overrides, field):
    with pytest.raises(ConfigError, match=rf"\b{field}\b"):
        DropParams.from_overrides(overrides)
    with pytest.raises(ConfigError, match=rf"\b{field}\b"):
        DropParams(**overrides)


def test_unknown_parameter_lists_the_known_names():
    with pytest.raises(ConfigError, match=r"mass.*d1, d2, d3, d4, l0, m0, m1"):
        DropParams.from_overrides({"mass": 3})


@pytest.mark.parametrize(
    "call",
    [
        lambda: design.spring_stiffness(-1.0, 0.15),
        lambda: design.spring_stiffness(40.0, 0.0),
        lambda: design.spring_stiffness(40.0, 0.15, compression=2.0),
        lambda: design.damping_coefficient(40.0, float("nan")),
        lambda: design.natural_frequency(0.0, 100.0),
    ],
)
def test_design_functions_validate(call):
    with pytest.raises(ValueError, match=r"m1|l0|compression|k"):
        call()


# --- the paper's case ----------------------------------------------------------------------------


def test_impact_time_is_free_fall(paper):
    m = paper.metrics()
    assert m["impact_time_s"] == pytest.approx(math.sqrt(2 * 0.1 / G), abs=1e-6)
    assert m["impact_count"] == 1
    assert paper.events[0].v0_minus == pytest.approx(-math.sqrt(2 * G * 0.1), abs=1e-6)


def test_settles_at_the_static_deflection(paper):
    p = paper.params
    expected = p.d1 + p.d_m - p.m1 * p.g / p.k_value
    assert expected == pytest.approx(0.43)
    assert paper.metrics()["final_q1_m"] == pytest.approx(expected, abs=1e-4)


def test_base_stays_down_after_a_plastic_impact(paper):
    t_i = paper.events[0].t
    after = paper.t > t_i
    assert np.all(paper.phase[after] == CONTACT)
    assert np.all(paper.phase[paper.t < t_i] == FLIGHT)
    assert np.all(paper.q0[after] == paper.params.d1)
    assert np.all(paper.v0[after] == 0.0)
    assert np.all(paper.f_n[after] >= 0.0)


def test_stump_velocity_is_continuous_across_the_impact(paper):
    e = paper.events[0]
    assert e.v0_plus == 0.0 and e.v0_minus < -1.0
    assert e.v1 == pytest.approx(-G * e.t, abs=1e-6)  # free fall of the stump up to the impact
    i = int(np.searchsorted(paper.t, e.t))  # first grid point after the impact
    dt = paper.t[i] - paper.t[i - 1]
    jump = abs(paper.v1[i] - paper.v1[i - 1])
    assert jump < 30.0 * dt  # |q1''| < 30 m/s² around the impact: no velocity jump
    assert abs(paper.v0[i] - paper.v0[i - 1]) > 1.0  # while the base's velocity does jump


def test_the_papers_claims(paper):
    late = paper.t > 0.143
    assert np.all(np.abs(paper.q0[late] - 0.15) < 1e-12)
    assert np.min(paper.q1) > 0.40
    m = paper.metrics()
    assert m["min_q1_m"] > 0.40
    assert m["max_compression_fraction"] < 0.40


def test_metrics_definitions(paper):
    m = paper.metrics()
    p = paper.params
    # peak deceleration: right after the impact, q1'' = beta |v| / m1 - g (spring at rest)
    v = math.sqrt(2 * G * 0.1)
    assert m["peak_stump_decel_g"] == pytest.approx((p.beta_value * v / p.m1 - G) / G, rel=1e-6)
    assert m["peak_stump_decel_time_s"] == pytest.approx(m["impact_time_s"])
    # spring length at the lowest point
    assert m["max_compression_fraction"] == pytest.approx((p.l0 - (m["min_q1_m"] - 0.15 - 0.16)) / p.l0, abs=1e-9)
    # the stump stays below 0.05 m/s after stump_stop_time_s, not just before
    stop = m["stump_stop_time_s"]
    assert m["impact_time_s"] < stop < p.t_end
    assert np.all(np.abs(paper.v1[paper.t >= stop]) < drop.STUMP_STOP_SPEED)
    assert np.any(np.abs(paper.v1[paper.t < stop - 1e-3]) >= drop.STUMP_STOP_SPEED)
    assert m["mean_stump_decel_g"] == pytest.approx(
        m["impact_speed_m_per_s"] / (G * m["compression_stroke_time_s"]), rel=1e-3
    )
    assert m["impact_energy_loss_j"] == pytest.approx(0.5 * p.m0 * v * v, rel=1e-6)
    assert m["method"] == "event"


def test_energy_balance(paper):
    assert abs(paper.energy_balance_error()) < 0.01
    assert abs(paper.metrics()["energy_balance_error"]) < 1e-6
    # the dissipated energy is what the drop released: the fall plus the static deflection
    p = paper.params
    e0 = (p.m0 * p.q0 + p.m1 * p.q1) * G
    s_static = -p.m1 * G / p.k_value
    ef = (p.m0 * p.d1 + p.m1 * (p.d1 + p.d_m + s_static)) * G + 0.5 * p.k_value * s_static**2
    m = paper.metrics()
    assert m["dissipated_energy_j"] + m["impact_energy_loss_j"] == pytest.approx(e0 - ef, rel=1e-4)


# --- bounces -------------------------------------------------------------------------------------


def test_bounces_with_restitution(bouncy):
    impacts = bouncy.impacts
    assert len(impacts) >= 3
    for e in impacts[:-1]:
        assert e.v0_plus == pytest.approx(-0.5 * e.v0_minus)
        assert e.phase_after == FLIGHT
    assert impacts[-1].v0_plus == 0.0 and impacts[-1].phase_after == CONTACT
    assert abs(impacts[-1].v0_minus) * 0.5 <= drop.BOUNCE_REST_SPEED
    # time order and the base never below the ground
    times = [e.t for e in bouncy.events]
    assert times == sorted(times)
    assert np.min(bouncy.q0) >= bouncy.params.d1 - 1e-9
    assert abs(bouncy.energy_balance_error()) < 0.01
    assert bouncy.metrics()["final_q1_m"] == pytest.approx(bouncy.params.static_q1, abs=1e-4)


def test_lift_off_when_the_ground_would_pull():
    # released on the ground with the spring compressed and little damping: the stump shoots up,
    # stretches the spring and pulls the base off the ground (f_n reaches 0), which lands again
    p = DropParams(q0=0.15, q1=0.35, beta=50.0, t_end=0.5)
    r = simulate_event(p)
    assert r.phase[0] == CONTACT
    lift = [e for e in r.events if e.kind == "lift_off"]
    assert lift and lift[0].t > 0.0
    i = int(np.searchsorted(r.t, lift[0].t))
    assert r.f_n[i - 1] >= 0.0 and abs(r.f_n[i - 1]) < 50.0  # the force was running out
    assert np.all(r.f_n >= 0.0)
    assert np.max(r.q0) > p.d1 + 1e-3
    assert any(e.kind == "impact" and e.t > lift[0].t for e in r.events)
    assert abs(r.energy_balance_error()) < 0.01


# --- the command line ----------------------------------------------------------------------------


def test_cli_json_in_a_subprocess():
    out = subprocess.run(
        [sys.executable, "-m", "prosthesis_env.cli", "drop", "--json", "--set", "t_end=0.6"],
        capture_output=True, text=True, timeout=60, check=True,
    )
    metrics = json.loads(out.stdout)
    for key in (
        "impact_time_s", "min_q1_m", "max_compression_fraction", "peak_stump_decel_g",
        "stump_stop_time_s", "final_q1_m", "dissipated_energy_j", "impact_energy_loss_j",
        "energy_balance_error", "method",
    ):
        assert key in metrics
    assert metrics["impact_time_s"] == pytest.approx(0.142784, abs=1e-6)


def test_cli_plot_writes_a_png(tmp_path, capsys):
    from prosthesis_env.cli import main

    target = tmp_path / "fig5.png"
    assert main(["drop", "--plot", str(target), "--set", "t_end=0.4"]) == 0
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig5.png"]  # no temporary left
    assert "peak_stump_decel_g" in capsys.readouterr().out


def test_cli_bad_parameter_exits_2_and_lcp_method_runs(capsys):
    from prosthesis_env.cli import main

    assert main(["drop", "--set", "m1=-1"]) == 2
    assert "m1" in capsys.readouterr().err
    assert main(["drop", "--method", "lcp", "--json"]) == 0
    assert '"method": "lcp"' in capsys.readouterr().out


def test_unknown_drop_method_is_rejected():
    with pytest.raises(ValueError, match="unknown drop method"):
        drop.simulate(DropParams(), method="magic")
    assert drop_run.__name__ == "run"
