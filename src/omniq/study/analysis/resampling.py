"""Resampling policies and target sets together, p-values from the bootstrap, and Holm's correction.

On drawn target sets (`omniq.task.target_sets`) a verdict should hold for other sets from the same
distribution too, so the sets are a sample as well as the policies. The two-way bootstrap
(`two_way_interval`) resamples, in each draw, the policies (rows) of each method independently and
one draw of the sets (columns) shared by both methods of a comparison: a hard set stays hard for
both. On the paper's four fixed sets only the policies are resampled (`statistics`).

A family of comparisons (the smoothness measures of one pair of methods) is corrected with Holm's
step-down procedure (`holm`) on the permutation p-values of `omniq.study.analysis.inference`. Only
numpy is used.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from omniq.study.analysis.statistics import Interval

PairStatistic = Callable[[np.ndarray, np.ndarray], float]


def _matrix(scores: np.ndarray, name: str) -> np.ndarray:
    array = np.asarray(scores, dtype=float)
    if array.ndim != 2 or array.size == 0 or not np.all(np.isfinite(array)):
        raise ValueError(
            f"{name} must be a finite, non-empty (policies, sets) array, got shape {array.shape}"
        )
    return array


def two_way_draws(
    x: np.ndarray, y: np.ndarray, statistic: PairStatistic, rng: np.random.Generator | int, reps: int = 2000
) -> np.ndarray:
    """`statistic(x*, y*)` over `reps` draws: the rows of x and of y resampled independently, one
    resample of the columns (sets) shared by both."""
    x, y = _matrix(x, "x"), _matrix(y, "y")
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"x and y must score the same sets ({x.shape[1]} vs {y.shape[1]})")
    rng = np.random.default_rng(rng)
    draws = np.empty(reps)
    for i in range(reps):
        sets = rng.integers(0, x.shape[1], x.shape[1])
        rows_x = rng.integers(0, x.shape[0], x.shape[0])
        rows_y = rng.integers(0, y.shape[0], y.shape[0])
        draws[i] = statistic(x[np.ix_(rows_x, sets)], y[np.ix_(rows_y, sets)])
    return draws


def two_way_interval(
    x: np.ndarray,
    y: np.ndarray,
    statistic: PairStatistic,
    rng: np.random.Generator | int,
    reps: int = 2000,
    confidence: float = 0.95,
) -> Interval:
    """Point `statistic(x, y)` with the percentile interval of `two_way_draws`."""
    draws = two_way_draws(x, y, statistic, rng, reps)
    tail = 50.0 * (1.0 - confidence)
    low, high = np.percentile(draws, [tail, 100.0 - tail])
    return Interval(float(statistic(np.asarray(x, float), np.asarray(y, float))), float(low), float(high))


def one_way_sets_interval(
    x: np.ndarray, rng: np.random.Generator | int, reps: int = 2000, confidence: float = 0.95
) -> Interval:
    """The mean of one method's scores with policies and sets both resampled."""
    return two_way_interval(x, x, lambda a, _: float(a.mean()), rng, reps, confidence)


def ratio_of_means(x: np.ndarray, y: np.ndarray) -> float:
    """mean(x) / mean(y) (nan where mean(y) is 0)."""
    denominator = float(np.mean(y))
    return float(np.mean(x)) / denominator if denominator else float("nan")


def difference_of_means(x: np.ndarray, y: np.ndarray) -> float:
    """mean(x) - mean(y)."""
    return float(np.mean(x)) - float(np.mean(y))


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (same order as given): reject where adjusted <= alpha."""
    p = np.asarray(p_values, dtype=float)
    order = np.argsort(p, kind="stable")
    adjusted = np.empty_like(p)
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, min(1.0, (len(p) - rank) * p[index]))
        adjusted[index] = running
    return adjusted.tolist()
