"""agents/stats.py: IQM and stratified-bootstrap intervals against hand-computed values and, where
it imports, against rliable itself."""

from __future__ import annotations

import numpy as np
import pytest

from prosthesis_agents.stats import interval_estimate, iqm, stratified_bootstrap_ci


def _rliable():
    try:  # rliable's arch dependency raises a TypeError (not ImportError) on import with pandas >= 3
        from rliable import library, metrics
    except Exception as exc:  # noqa: BLE001
        pytest.skip(f"rliable does not import here: {type(exc).__name__}: {exc}")
    return library, metrics


@pytest.mark.parametrize("values, expected", [
    ([5.0], 5.0),
    ([1.0, 3.0], 2.0),                      # floor(0.5) = 0 cut: the mean
    ([1.0, 2.0, 3.0, 4.0, 100.0], 3.0),     # 5 seeds: floor(1.25) = 1 cut each end -> mean(2, 3, 4)
    ([8.0, 1.0, 7.0, 2.0, 6.0, 3.0, 5.0, 4.0], 4.5),  # 8 (unsorted): mean(3, 4, 5, 6)
    ([0.0, 0.0, 0.0, 10.0, -50.0, 1.0, 2.0], 0.6),  # 7: floor(1.75) = 1 cut -> mean(0, 0, 0, 1, 2)
])
def test_iqm_by_hand(values, expected):
    assert iqm(values) == pytest.approx(expected)


def test_iqm_pools_runs_and_tasks_like_rliable():
    scores = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0], [4.0, 40.0]])  # 8 entries: middle 4
    assert iqm(scores) == pytest.approx(np.mean([3.0, 4.0, 10.0, 20.0]))


def test_bootstrap_of_two_values_by_hand():
    # resamples of [0, 1]: mean 0 (p 1/4), 0.5 (1/2), 1 (1/4): the 2.5 / 97.5 percentiles are 0 and 1
    assert stratified_bootstrap_ci([0.0, 1.0], np.mean, reps=4000) == (0.0, 1.0)
    assert stratified_bootstrap_ci([3.0, 3.0, 3.0], reps=100) == (3.0, 3.0)


def test_bootstrap_is_stratified_by_task():
    # runs resampled within each column: the mean of every replicate is in [(0 + 10) / 2, (1 + 11) / 2];
    # resampling whole pooled entries would reach 0 and 11
    scores = np.array([[0.0, 10.0], [1.0, 11.0]])
    low, high = stratified_bootstrap_ci(scores, np.mean, reps=4000)
    assert (low, high) == (5.0, 6.0)


def test_bootstrap_is_seeded_and_brackets_the_point():
    x = [0.2, 1.5, -0.3, 0.9, 2.2]
    a = stratified_bootstrap_ci(x, reps=2000, seed=1)
    assert a == stratified_bootstrap_ci(x, reps=2000, seed=1)
    assert a[0] <= iqm(x) <= a[1] and a[0] < a[1]
    assert stratified_bootstrap_ci(x, reps=2000, confidence=0.5)[1] <= a[1]


def test_interval_estimate_drops_missing_values():
    e = interval_estimate([1.0, None, float("nan"), 3.0], reps=500)
    assert e["n"] == 2 and e["iqm"] == pytest.approx(2.0) and e["ci_low"] >= 1.0 and e["ci_high"] <= 3.0
    assert interval_estimate([None, None]) == {"iqm": None, "ci_low": None, "ci_high": None, "n": 0}


def test_bad_scores_are_refused():
    with pytest.raises(ValueError):
        stratified_bootstrap_ci([])
    with pytest.raises(ValueError):
        stratified_bootstrap_ci([1.0, float("nan")])
    with pytest.raises(ValueError):
        stratified_bootstrap_ci([1.0, 2.0], confidence=1.0)


@pytest.mark.parametrize("shape", [(5, 1), (10, 3)])
def test_against_rliable(shape):
    library, metrics = _rliable()
    rng = np.random.default_rng(7)
    scores = rng.gamma(2.0, 1.0, size=shape)
    assert iqm(scores) == pytest.approx(metrics.aggregate_iqm(scores))
    np.random.seed(3)  # rliable's StratifiedBootstrap draws from numpy's global generator
    point, interval = library.get_interval_estimates(
        {"x": scores}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=20_000)
    theirs = interval["x"][:, 0]
    ours = stratified_bootstrap_ci(scores, reps=20_000, seed=3)
    assert point["x"][0] == pytest.approx(iqm(scores))
    # two Monte-Carlo estimates of the same percentiles: equal up to the resampling noise
    spread = float(scores.max() - scores.min())
    assert ours == pytest.approx(tuple(theirs), abs=0.02 * spread)


def test_probability_of_improvement_against_rliable():
    _, metrics = _rliable()
    from prosthesis_agents.stats import poi_estimate, probability_of_improvement

    rng = np.random.default_rng(11)
    for nx, ny, tasks in ((5, 1, 20), (4, 6, 3)):
        x, y = rng.normal(0.3, 1.0, (nx, tasks)), rng.normal(0.0, 1.0, (ny, tasks))
        assert probability_of_improvement(x, y) == pytest.approx(metrics.probability_of_improvement(x, y), abs=1e-12)
    same = np.ones((3, 2))
    assert probability_of_improvement(same, same) == 0.5  # ties count one half
    est = poi_estimate(x, y, reps=500)
    assert est["ci_low"] <= est["poi"] <= est["ci_high"]
    with pytest.raises(ValueError, match="the same tasks"):
        probability_of_improvement(np.ones((2, 3)), np.ones((2, 2)))
