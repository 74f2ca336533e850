"""scripts/tune_gait.py's pieces: the heel rise's window kept valid, the scenarios' devices used."""

import dataclasses

import numpy as np
import pytest
from _helpers import load_script

from prosthesis_env.gait.walker import GaitParams


@pytest.fixture(scope="module")
def tune_gait():
    return load_script("tune_gait")


def test_heel_rise_window_is_always_one_gait_params_accepts(tune_gait):
    rng = np.random.default_rng(0)
    space = tune_gait.HEELRISE_SPACE
    for _ in range(200):
        c = {k: float(rng.uniform(*space[k])) for k in ("heelrise_start", "heelrise_peak", "heelrise_end")}
        c = tune_gait.ordered_heelrise(c)
        assert c["heelrise_start"] < c["heelrise_peak"] < c["heelrise_end"]
        GaitParams(**c)  # raises ConfigError on a window it refuses


def default_gait():
    """The package's default gait as the tuner's dict."""
    from prosthesis_env.commands.walk import default_walk_config_path
    from prosthesis_env.config import load_yaml

    return {**dataclasses.asdict(GaitParams()), **load_yaml(default_walk_config_path())["gait"]}


def test_scenarios_run_their_device_and_prosthesis(tune_gait):
    gait = default_gait()
    model = {"biped.prosthesis.kind": "ideal"}
    scores = {}
    for name in ("default", "fsm_device", "semi_active"):
        pen, m = tune_gait.score_walk(gait, {**model, **tune_gait.SCENARIOS[name]}, 6.0)
        assert np.isfinite(pen) and "fell_at" not in m, name
        scores[name] = (pen, m["step_length_si"])
    # each scenario walks a different walk: the pylon's fsm controller and the MR knee are really used
    assert len({s for s in scores.values()}) == 3


def test_default_20s_scenario_walks_the_tests_20_s_whatever_the_search_seconds(tune_gait):
    gait = default_gait()
    model = {"biped.prosthesis.kind": "ideal"}
    pen20, m20 = tune_gait.score_walk(gait, {**model, **tune_gait.SCENARIOS["default_20s"]}, 6.0)
    pen, m = tune_gait.score_walk(gait, model, 20.0)
    assert "fell_at" not in m20 and pen20 == pen and m20["strides"] == m["strides"]
    assert tune_gait.score_walk(gait, model, 6.0)[1]["strides"] < m20["strides"]


def test_log_aggregate_weighs_a_bad_scenario_by_its_factor_not_its_size(tune_gait):
    # mean: one scenario at 600 rules the score (halving a good one's penalty is invisible);
    # log: halving any scenario's penalty counts alike; a fall costs more than two bad walks
    a, b = [10.0, 600.0], [5.0, 600.0]
    assert tune_gait.aggregate(b, "mean") / tune_gait.aggregate(a, "mean") > 0.99
    assert tune_gait.aggregate(a, "log") - tune_gait.aggregate(b, "log") > 0.25
    assert tune_gait.aggregate([0.0, 1100.0], "log") > tune_gait.aggregate([500.0, 500.0], "log")
    assert tune_gait.aggregate([0.0, 1500.0], "log") > tune_gait.aggregate([0.0, 1100.0], "log")  # later is better
    assert tune_gait.aggregate([1.0, 3.0]) == 2.0


def test_semi_active_scenario_scores_its_knee_curve_and_fsm_10s_its_test_walk(tune_gait):
    gait = default_gait()
    model = {"biped.prosthesis.kind": "ideal"}
    pen, m = tune_gait.score_walk(gait, {**model, **tune_gait.SCENARIOS["semi_active"]}, 8.0)
    assert "corr_knee_r" in m and "rom_knee_deg_r" in m
    # a curve off its bar costs; inside it, nothing
    good, bad = dict(m, corr_knee_r=0.95, rom_knee_deg_r=65.0), dict(m, corr_knee_r=0.3, rom_knee_deg_r=65.0)
    assert tune_gait.semi_active_penalty(good) == 0.0 and tune_gait.semi_active_penalty(bad) > 100
    _, m10 = tune_gait.score_walk(gait, {**model, **tune_gait.SCENARIOS["fsm_10s"]}, 60.0)
    _, m_fsm = tune_gait.score_walk(gait, {**model, **tune_gait.SCENARIOS["fsm_device"]}, 10.0)
    assert m10["strides"] == m_fsm["strides"] and m10["cadence_steps_min"] == m_fsm["cadence_steps_min"]


def test_written_params_read_back_exactly(tune_gait, tmp_path):
    from prosthesis_env.config import load_yaml

    g = {k: v for k, v in default_gait().items() if isinstance(v, float)}
    g["step_time"] = 0.1 + 0.2  # 0.30000000000000004: 5 digits would lose it
    tune_gait.write_yaml_atomic(str(tmp_path / "g.yaml"), {"gait": g})
    assert load_yaml(tmp_path / "g.yaml")["gait"] == g


def test_scenario_weights_weigh_the_score_and_bad_ones_are_refused(tune_gait):
    assert tune_gait.aggregate([1.0, 4.0], "mean", [3.0, 1.0]) == pytest.approx(1.75)
    assert tune_gait.parse_weights("default_20s=4,small=0.5", ["default_20s", "small"]) == {
        "default_20s": 4.0, "small": 0.5}
    for bad in ("nonsense=2", "small=0", "small=x"):
        with pytest.raises(SystemExit, match="--weights"):
            tune_gait.parse_weights(bad, ["default_20s", "small"])


def test_start_scenarios_start_the_walk_at_their_speed(tune_gait):
    from prosthesis_env.config import apply_overrides
    from prosthesis_env.gait.walker import WalkConfig, Walker

    for name, speed in (("start_slow", 0.9), ("start_fast", 1.1)):
        cfg = apply_overrides(WalkConfig(), tune_gait.SCENARIOS[name])
        w = Walker(cfg, max_seconds=1)
        _, v = w.reset()
        assert v[0] == pytest.approx(speed), name


def test_falls_only_start_costs_nothing_when_it_walks_and_a_fall_when_it_does_not(tune_gait):
    gait = default_gait()
    model = {"biped.prosthesis.kind": "ideal"}
    pen, _ = tune_gait.score_walk(gait, {**model, "_seconds": 3.0, "_falls_only": True}, 60.0, seed=1000)
    full, m = tune_gait.score_walk(gait, {**model, "_seconds": 3.0}, 60.0, seed=1000)
    assert pen == 0.0 and full > 0.0 and "fell_at" not in m
    # a gait that cannot stand (no trunk loop) falls, and a falls-only start says so
    weak = dict(gait, kp_trunk=0.0, kd_trunk=0.0)
    pen, m = tune_gait.score_walk(weak, {**model, "_seconds": 3.0, "_falls_only": True}, 60.0, seed=1000)
    assert pen >= 1000.0 and m["fell_at"] < 3.0


def test_short_heavy_scenario_is_the_tables_shortest_heaviest_patient(tune_gait):
    from prosthesis_env.config import apply_overrides
    from prosthesis_env.gait.walker import WalkConfig

    p = apply_overrides(WalkConfig(), tune_gait.SCENARIOS["short_heavy"]).biped.patient
    assert (p.mass_kg, p.height_m) == (100.0, 1.70)
