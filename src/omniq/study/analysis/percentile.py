"""The percentile bootstraps the analysis keeps, batched over studies, so that the size and coverage
of the very procedure the analysis runs can be measured at a study's n
(`omniq.study.analysis.calibration.percentile_calibration`).

A bootstrap draw of a (seeds, sets) matrix is a vector of multinomial counts: how often each row
(policy) is drawn and, in the two-way bootstrap, how often each column (test set), one draw of the
columns shared by both methods of a comparison, so a hard set stays hard for both. Each statistic is
computed from the counts, without building the resampled matrix:

- `ratio_iqm`: the ratio of the two methods' interquartile means of all entries (the entries sorted
  once, each weighted by its row's count, a quarter of the weight trimmed at each end);
- `p_better`: rliable's probability of improvement (lower is better), the rows' counts against the
  table of every pair of policies' comparisons, averaged over sets;
- `two_way`: the ratio or difference of mean scores over policies and sets.

Leading axes of `x` and `y` are separate studies (a batch), the last two (seeds, sets). Each
function returns (point, low, high): the statistic of the data and the percentile interval of
`reps` draws. The same `rng` gives the same numbers.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from omniq.study.analysis.statistics import Interval

REPS = 2000
CONFIDENCE = 0.95

Bounds = tuple[np.ndarray, np.ndarray, np.ndarray]
Procedure = Callable[[np.ndarray, np.ndarray, int, np.random.Generator], Bounds]

NAMES = {
    "ratio_iqm": "percentile bootstrap over whole policies of the ratio of interquartile means",
    "p_better": "percentile bootstrap over whole policies of the probability of improvement",
    "two_way": "percentile two-way bootstrap over policies and sets (sets shared by both methods)",
}


def counts(gen: np.random.Generator, batch: tuple[int, ...], reps: int, n: int) -> np.ndarray:
    """Counts (int32) of n rows drawn with replacement, shape batch + (reps, n)."""
    draws = int(np.prod(batch, dtype=int)) * reps
    flat = gen.integers(0, n, (draws, n)) + (np.arange(draws) * n)[:, None]
    return np.bincount(flat.ravel(), minlength=draws * n).reshape(*batch, reps, n).astype(np.int32)


def _percentiles(point: np.ndarray, draws: np.ndarray, confidence: float) -> Bounds:
    tail = 50.0 * (1.0 - confidence)
    low, high = np.percentile(draws, [tail, 100.0 - tail], axis=-1)
    return point, low, high


def _weighted_iqm(x: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """IQM of all entries of x (batch + (n, sets)) with row weights (batch + (reps, n)) summing to n:
    batch + (reps,). One study at a time (its sorted entries' rows index its weights' columns)."""
    n, sets = x.shape[-2:]
    total = n * sets
    cut = int(0.25 * total)
    flat = x.reshape(-1, total)
    counts_ = np.broadcast_to(weights, (*x.shape[:-2], *weights.shape[-2:])).reshape(len(flat), -1, n)
    out = np.empty(counts_.shape[:2])
    for k, (entries, weight) in enumerate(zip(flat, counts_)):
        order = np.argsort(entries, kind="stable")
        per_entry = weight.astype(np.int32)[:, order // sets]  # the weight of each sorted entry
        upper = np.cumsum(per_entry, axis=-1, dtype=np.int32)
        kept = np.clip(upper, cut, total - cut) - np.clip(upper - per_entry, cut, total - cut)
        out[k] = kept @ entries[order] / (total - 2 * cut)
    return out.reshape(*x.shape[:-2], -1)


def ratio_iqm(
    x: np.ndarray, y: np.ndarray, reps: int, gen: np.random.Generator, confidence: float = CONFIDENCE
) -> Bounds:
    """IQM(x) / IQM(y), each method's policies resampled independently."""
    batch = x.shape[:-2]
    with np.errstate(divide="ignore", invalid="ignore"):
        point = (
            _weighted_iqm(x, np.ones((*batch, 1, x.shape[-2])))[..., 0]
            / _weighted_iqm(y, np.ones((*batch, 1, y.shape[-2])))[..., 0]
        )
        draws = _weighted_iqm(x, counts(gen, batch, reps, x.shape[-2])) / _weighted_iqm(
            y, counts(gen, batch, reps, y.shape[-2])
        )
    return _percentiles(point, draws, confidence)


def _improvement(x: np.ndarray, y: np.ndarray, w_x: np.ndarray, w_y: np.ndarray) -> np.ndarray:
    """P(x better than y) (lower is better, ties half) with row weights: batch + (reps,)."""
    a, b = x[..., :, None, :], y[..., None, :, :]
    table = ((a < b) + 0.5 * (a == b)).mean(axis=-1)  # batch + (n_x, n_y)
    return np.sum((w_x @ table) * w_y, axis=-1) / (x.shape[-2] * y.shape[-2])


def p_better(
    x: np.ndarray, y: np.ndarray, reps: int, gen: np.random.Generator, confidence: float = CONFIDENCE
) -> Bounds:
    """rliable's P(X better than Y), each method's policies resampled independently."""
    batch = x.shape[:-2]
    n_x, n_y = x.shape[-2], y.shape[-2]
    point = _improvement(x, y, np.ones((*batch, 1, n_x)), np.ones((*batch, 1, n_y)))[..., 0]
    w_x, w_y = (counts(gen, batch, reps, n).astype(float) for n in (n_x, n_y))
    draws = _improvement(x, y, w_x, w_y)
    return _percentiles(point, draws, confidence)


def _two_way_means(x: np.ndarray, rows: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """Mean of x over its rows and columns drawn with these counts: batch + (reps,)."""
    n, sets = x.shape[-2:]
    return np.sum((rows @ x) * columns, axis=-1) / (n * sets)


def two_way(
    x: np.ndarray,
    y: np.ndarray,
    reps: int,
    gen: np.random.Generator,
    confidence: float = CONFIDENCE,
    *,
    ratio: bool = True,
) -> Bounds:
    """Mean x over mean y (`ratio`) or their difference, each method's policies resampled
    independently and one draw of the sets shared by both."""
    if x.shape[-1] != y.shape[-1]:
        raise ValueError(f"x and y must score the same sets ({x.shape[-1]} vs {y.shape[-1]})")
    batch = x.shape[:-2]
    columns, rows_x, rows_y = (
        counts(gen, batch, reps, n).astype(float) for n in (x.shape[-1], x.shape[-2], y.shape[-2])
    )
    mean_x, mean_y = _two_way_means(x, rows_x, columns), _two_way_means(y, rows_y, columns)
    with np.errstate(divide="ignore", invalid="ignore"):
        if ratio:
            return _percentiles(x.mean(axis=(-2, -1)) / y.mean(axis=(-2, -1)), mean_x / mean_y, confidence)
        return _percentiles(x.mean(axis=(-2, -1)) - y.mean(axis=(-2, -1)), mean_x - mean_y, confidence)


def two_way_difference(
    x: np.ndarray, y: np.ndarray, reps: int, gen: np.random.Generator, confidence: float = CONFIDENCE
) -> Bounds:
    """`two_way` of the difference of means."""
    return two_way(x, y, reps, gen, confidence, ratio=False)


def interval(
    procedure: Procedure, x: np.ndarray, y: np.ndarray, reps: int = REPS, rng: int = 0, digits: int = 4
) -> Interval:
    """`procedure` on one study's (seeds, sets) matrices, rounded."""
    x, y = (np.asarray(a, dtype=float) for a in (x, y))
    for name, a in (("x", x), ("y", y)):
        if a.ndim != 2 or a.size == 0 or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be a finite, non-empty (seeds, sets) array, got shape {a.shape}")
    point, low, high = procedure(x, y, reps, np.random.default_rng(rng))
    return Interval(*(round(float(v), digits) for v in (point, low, high)))
