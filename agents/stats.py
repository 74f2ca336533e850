"""Aggregate statistics over training seeds: the interquartile mean (IQM) and percentile
stratified-bootstrap confidence intervals, as Agarwal et al. (2021, "Deep reinforcement learning at
the edge of the statistical precipice") define them and their ``rliable`` library computes them.

Both follow ``rliable`` exactly (``tests/test_stats.py`` checks them against it when it imports):

* :func:`iqm` is ``rliable.metrics.aggregate_iqm``, i.e. ``scipy.stats.trim_mean(scores, 0.25)``
  over all entries: ``floor(0.25 n)`` values cut from each end, the rest averaged (5 seeds: the
  middle 3; 8 seeds: the middle 4).
* :func:`probability_of_improvement` is ``rliable.metrics.probability_of_improvement``: per task,
  the Mann–Whitney U statistic of X's runs against Y's over (runs_x · runs_y), ties counting
  one half, then the mean over tasks: the probability that a run of X beats a run of Y on a
  task drawn at random.  :func:`poi_estimate` adds its interval, each replicate resampling X's
  and Y's runs within each task (rliable's ``StratifiedBootstrap`` of a pair of score arrays).
* :func:`stratified_bootstrap_ci` is ``rliable.library.get_interval_estimates(method="percentile")``:
  each bootstrap replicate resamples the runs (seeds) with replacement *within each task*
  (column), the statistic is recomputed, and the interval is the (2.5, 97.5) percentiles of the
  replicates (numpy's linear interpolation, like ``arch``).

``rliable`` is in the extra ``sweep`` (pinned with ``pandas<3``: its ``arch < 8`` does not import
beside pandas 3), and the tests hold these functions to it.  The sweep computes with these,
vectorised: rliable's bootstrap resamples in a Python loop (``arch``), 14 s for one 5-seed interval
at 50 000 replicates on this 2-core machine, against 0.016 s here, with the same interval.  The sweep
(:mod:`prosthesis_agents.sweep`) reports these per configuration; ``docs/sweeps.md`` says how.

Only numpy and scipy.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Optional

import numpy as np

__all__ = ["iqm", "stratified_bootstrap_ci", "interval_estimate", "probability_of_improvement",
           "poi_estimate"]


def iqm(scores, axis: Optional[int] = None) -> Any:
    """The 25 %-trimmed mean of ``scores`` (over all entries when ``axis`` is None).

    ``floor(0.25 n)`` values are cut from each end (``scipy.stats.trim_mean``, which
    ``rliable.metrics.aggregate_iqm`` calls), so with 1-3 values it is the plain mean.
    """
    from scipy.stats import trim_mean

    return trim_mean(np.asarray(scores, dtype=float), proportiontocut=0.25, axis=axis)


def _as_runs_by_tasks(scores) -> np.ndarray:
    a = np.asarray(scores, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"scores: expected (runs,) or (runs, tasks) with at least one run, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("scores: every entry must be finite (drop the runs without a value first)")
    return a


def stratified_bootstrap_ci(
    scores,
    statistic: Callable[..., Any] = iqm,
    reps: int = 50_000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile stratified-bootstrap confidence interval of ``statistic(scores)``.

    ``scores``: ``(runs,)`` or ``(runs, tasks)``; each replicate draws ``runs`` row indices with
    replacement independently for every task column.  ``statistic(array, axis=1)`` must reduce
    each replicate (flattened to one row) to a scalar: :func:`iqm` and ``np.mean`` do.
    ``reps`` is rliable's default; the replicates are drawn in blocks to bound memory.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: must be in (0, 1), got {confidence}")
    if reps < 1:
        raise ValueError(f"reps: must be >= 1, got {reps}")
    a = _as_runs_by_tasks(scores)
    n_runs, n_tasks = a.shape
    rng = np.random.default_rng(seed)
    columns = np.arange(n_tasks)[None, None, :]
    block = max(1, 2_000_000 // (n_runs * n_tasks))
    values = []
    for start in range(0, reps, block):
        k = min(block, reps - start)
        rows = rng.integers(0, n_runs, size=(k, n_runs, n_tasks))
        values.append(np.asarray(statistic(a[rows, columns].reshape(k, -1), axis=1), dtype=float))
    v = np.concatenate(values)
    alpha = (1.0 - confidence) / 2.0
    low, high = np.percentile(v, [100.0 * alpha, 100.0 * (1.0 - alpha)])
    return float(low), float(high)


def interval_estimate(values: Sequence[Optional[float]], reps: int = 50_000, confidence: float = 0.95,
                      seed: int = 0) -> dict[str, Any]:
    """IQM and its stratified-bootstrap CI over the finite entries of ``values`` (one per seed;
    a None or NaN, e.g. a symmetry index undefined because the episode ended first, is left out
    and ``n`` says how many counted).  All None when no value is finite."""
    finite = [float(v) for v in values if v is not None and np.isfinite(v)]
    if not finite:
        return {"iqm": None, "ci_low": None, "ci_high": None, "n": 0}
    low, high = stratified_bootstrap_ci(finite, iqm, reps=reps, confidence=confidence, seed=seed)
    return {"iqm": float(iqm(finite)), "ci_low": low, "ci_high": high, "n": len(finite)}


def probability_of_improvement(x, y, axis: Optional[int] = None) -> Any:
    """P(X > Y) of ``x`` ``(runs_x, tasks)`` against ``y`` ``(runs_y, tasks)`` (module docstring).
    ``axis`` is ignored (the signature of a bootstrap statistic)."""
    a, b = _as_runs_by_tasks(x), _as_runs_by_tasks(y)
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"x and y: the same tasks (columns) expected, got {a.shape} and {b.shape}")
    diff = a[:, None, :] - b[None, :, :]  # (runs_x, runs_y, tasks)
    u = (diff > 0).sum(axis=(0, 1)) + 0.5 * (diff == 0).sum(axis=(0, 1))
    return float(np.mean(u / (a.shape[0] * b.shape[0])))


def poi_estimate(x, y, reps: int = 50_000, confidence: float = 0.95, seed: int = 0) -> dict[str, Any]:
    """P(X > Y) with its percentile stratified-bootstrap interval: each replicate draws X's runs
    and Y's runs with replacement within each task (vectorised in blocks, as
    :func:`stratified_bootstrap_ci`).  ``{"poi", "ci_low", "ci_high", "runs_x", "runs_y", "tasks"}``."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: must be in (0, 1), got {confidence}")
    if reps < 1:
        raise ValueError(f"reps: must be >= 1, got {reps}")
    a, b = _as_runs_by_tasks(x), _as_runs_by_tasks(y)
    point = probability_of_improvement(a, b)
    rng = np.random.default_rng(seed)
    (nx, nt), ny = a.shape, b.shape[0]
    cols = np.arange(nt)[None, None, :]
    block = max(1, 2_000_000 // (nx * ny * nt))
    values = []
    for start in range(0, reps, block):
        k = min(block, reps - start)
        ax = a[rng.integers(0, nx, size=(k, nx, nt)), cols]
        by = b[rng.integers(0, ny, size=(k, ny, nt)), cols]
        diff = ax[:, :, None, :] - by[:, None, :, :]  # (k, runs_x, runs_y, tasks)
        u = (diff > 0).sum(axis=(1, 2)) + 0.5 * (diff == 0).sum(axis=(1, 2))
        values.append((u / (nx * ny)).mean(axis=1))
    alpha = (1.0 - confidence) / 2.0
    low, high = np.percentile(np.concatenate(values), [100.0 * alpha, 100.0 * (1.0 - alpha)])
    return {"poi": point, "ci_low": float(low), "ci_high": float(high), "runs_x": nx, "runs_y": ny, "tasks": nt}
