"""Robust aggregate statistics with bootstrap intervals over whole policies (after Agarwal et al. 2021, rliable).

Scores are 2-D arrays of shape (n_seeds, n_tasks) per method: one row per trained policy (seed),
one column per task (test set). Intervals come from a percentile bootstrap over whole policies: a
resampled seed brings its row, all its tasks, along. That keeps what a policy does on one set tied
to what it does on the others: where a good policy is good on every set, resampling seeds
independently within each task (rliable's `StratifiedBootstrap`) averages that away and gives too
narrow an interval. Two calls with the same `rng` and seed count draw the same rows, so several
measures of one method (time, success, smoothness) share one bootstrap. Each function with
randomness takes `rng` (a seed or a numpy Generator); the same seed always gives the same numbers.
Only numpy is used. These are a method's own intervals; two methods are compared, with p-values and
intervals that hold their level at few seeds, in `omniq.study.analysis.inference`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Statistic = Callable[[np.ndarray], float]
RngLike = np.random.Generator | int


@dataclass(frozen=True)
class Interval:
    """A point estimate with a confidence interval [low, high]."""

    point: float
    low: float
    high: float

    def as_dict(self) -> dict[str, float]:
        """JSON-ready form."""
        return {"point": self.point, "low": self.low, "high": self.high}


def _scores(scores: np.ndarray, name: str = "scores", undefined: bool = False) -> np.ndarray:
    """`scores` as a finite float (n_seeds, n_tasks) array (nan allowed, as undefined entries, where
    `undefined`), or ValueError."""
    array = np.asarray(scores, dtype=float)
    if array.ndim != 2:
        raise ValueError(f"{name} must be 2-D (n_seeds, n_tasks), got shape {array.shape}")
    if array.size == 0:
        raise ValueError(f"{name} is empty (shape {array.shape})")
    if not np.all(np.isfinite(array) | (undefined & np.isnan(array))):
        raise ValueError(f"{name} contains nan or inf")
    return array


def _pair(x: np.ndarray, y: np.ndarray, undefined: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Two score arrays over the same tasks (seed counts may differ), or ValueError."""
    x, y = _scores(x, "x", undefined), _scores(y, "y", undefined)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"x and y have different task counts ({x.shape[1]} vs {y.shape[1]})")
    return x, y


def _check_confidence(confidence: float) -> None:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all entries: sort, drop floor(n/4) from each end, average the rest."""
    values = np.sort(np.asarray(scores, dtype=float), axis=None)
    if values.size == 0:
        raise ValueError("iqm of an empty array")
    cut = int(0.25 * values.size)
    return float(values[cut : values.size - cut].mean())


def defined_mean(scores: np.ndarray) -> float:
    """Mean of the entries that are not nan (undefined); nan if none is defined."""
    values = np.asarray(scores, dtype=float)
    defined = values[~np.isnan(values)]
    return float(defined.mean()) if defined.size else float("nan")


def _policy_resample(scores: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One bootstrap replicate: whole rows (policies, with all their tasks) drawn with replacement."""
    return scores[rng.integers(0, scores.shape[0], size=scores.shape[0])]


def _iqm_rows(values: np.ndarray) -> np.ndarray:
    cut = int(0.25 * values.shape[1])
    return np.sort(values, axis=1)[:, cut : values.shape[1] - cut].mean(axis=1)


# Statistics that have a form over many replicates at once, each row one replicate's entries: the same
# numbers as one call a replicate (a test compares them bit for bit), without a Python call each.
_ROWWISE: tuple[tuple[Callable[[np.ndarray], float], Callable[[np.ndarray], np.ndarray]], ...] = (
    (np.mean, lambda values: values.mean(axis=1)),
    (np.median, lambda values: np.median(values, axis=1)),
    (iqm, _iqm_rows),
)
_ROWWISE_ENTRIES = 4_000_000  # replicates are drawn and reduced in chunks of at most this many entries


def _rowwise_replicates(
    scores: np.ndarray, rowwise: Callable[[np.ndarray], np.ndarray], reps: int, gen: np.random.Generator
) -> np.ndarray:
    """`reps` replicates of one sample, drawn as `_policy_resample` draws them one by one (one call of
    `integers` for many rows gives the rows the calls give in turn)."""
    n = scores.shape[0]
    chunk = max(1, _ROWWISE_ENTRIES // scores.size)
    parts = []
    for start in range(0, reps, chunk):
        rows = scores[gen.integers(0, n, size=(min(chunk, reps - start), n))]
        parts.append(rowwise(rows.reshape(len(rows), -1)))
    return np.concatenate(parts).astype(float)


def bootstrap_replicates(
    samples: tuple[np.ndarray, ...], estimate: Callable[..., float], reps: int, rng: RngLike
) -> np.ndarray:
    """`estimate(*samples)` over `reps` replicates, each sample resampled by whole rows (policies)."""
    if reps < 1:
        raise ValueError(f"reps must be at least 1, got {reps}")
    gen = np.random.default_rng(rng)
    rowwise = next((fast for statistic, fast in _ROWWISE if statistic is estimate), None)
    if rowwise is not None and len(samples) == 1 and np.size(samples[0]) > 0:
        return _rowwise_replicates(np.asarray(samples[0], dtype=float), rowwise, reps, gen)
    return np.array(
        [estimate(*(_policy_resample(s, gen) for s in samples)) for _ in range(reps)], dtype=float
    )


def _bootstrap(
    samples: tuple[np.ndarray, ...],
    estimate: Callable[..., float],
    reps: int,
    confidence: float,
    rng: RngLike,
    undefined: bool = False,
) -> Interval:
    """Percentile interval of `estimate(*samples)` with every sample resampled independently, by
    whole rows (policies); with `undefined`, replicates
    whose estimate is nan (every resampled entry undefined) are left out of the percentiles."""
    _check_confidence(confidence)
    replicates = bootstrap_replicates(samples, estimate, reps, rng)
    alpha = 1.0 - confidence
    if undefined and np.isnan(replicates).all():
        return Interval(point=float(estimate(*samples)), low=float("nan"), high=float("nan"))
    percentile = np.nanpercentile if undefined else np.percentile
    low, high = percentile(replicates, [100 * alpha / 2, 100 * (1 - alpha / 2)])
    return Interval(point=float(estimate(*samples)), low=float(low), high=float(high))


def bootstrap_ci(
    scores: np.ndarray,
    statistic: Statistic = iqm,
    *,
    reps: int = 2000,
    confidence: float = 0.95,
    rng: RngLike = 0,
    undefined: bool = False,
) -> Interval:
    """`statistic(scores)` with a percentile bootstrap interval over seeds (see the module docstring);
    `undefined`: nan entries are undefined values, which `statistic` must skip (`defined_mean`)."""
    return _bootstrap((_scores(scores, undefined=undefined),), statistic, reps, confidence, rng, undefined)


def probability_of_improvement(x: np.ndarray, y: np.ndarray, *, lower_is_better: bool = True) -> float:
    """rliable's P(X > Y): per task P(x_i better than y_j) + 0.5 P(tie) over all pairs, averaged over tasks."""
    x, y = _pair(x, y)
    a, b = x[:, None, :], y[None, :, :]  # (n_x, n_y, n_tasks): every pair of seeds within each task
    better = (a < b) if lower_is_better else (a > b)
    per_task = better.mean(axis=(0, 1)) + 0.5 * (a == b).mean(axis=(0, 1))
    return float(per_task.mean())


def probability_of_improvement_ci(
    x: np.ndarray,
    y: np.ndarray,
    *,
    lower_is_better: bool = True,
    reps: int = 2000,
    confidence: float = 0.95,
    rng: RngLike = 0,
) -> Interval:
    """P(X better than Y) with both samples bootstrapped independently."""

    def estimate(a: np.ndarray, b: np.ndarray) -> float:
        return probability_of_improvement(a, b, lower_is_better=lower_is_better)

    return _bootstrap(_pair(x, y), estimate, reps, confidence, rng)


def _ratio(statistic: Statistic) -> Callable[[np.ndarray, np.ndarray], float]:
    """statistic(a) / statistic(b) as a float (inf or nan where statistic(b) is 0)."""

    def ratio(a: np.ndarray, b: np.ndarray) -> float:
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(np.float64(statistic(a)) / np.float64(statistic(b)))

    return ratio


def ratio_ci(
    x: np.ndarray,
    y: np.ndarray,
    statistic: Statistic = iqm,
    *,
    reps: int = 2000,
    confidence: float = 0.95,
    rng: RngLike = 0,
) -> Interval:
    """statistic(x) / statistic(y) (e.g. fuzzy / conventional time), both resampled independently."""
    return _bootstrap(_pair(x, y), _ratio(statistic), reps, confidence, rng)


def difference_ci(
    x: np.ndarray,
    y: np.ndarray,
    statistic: Statistic = np.mean,
    *,
    reps: int = 2000,
    confidence: float = 0.95,
    rng: RngLike = 0,
    undefined: bool = False,
) -> Interval:
    """statistic(x) - statistic(y) (e.g. fuzzy minus conventional corners), both resampled
    independently; `undefined` as in `bootstrap_ci`."""

    return _bootstrap(_pair(x, y, undefined), _difference(statistic), reps, confidence, rng, undefined)


def _difference(statistic: Statistic) -> Callable[[np.ndarray, np.ndarray], float]:
    def difference(a: np.ndarray, b: np.ndarray) -> float:
        return float(statistic(a)) - float(statistic(b))

    return difference


def _subsets(n: int, size: int, draws: int, gen: np.random.Generator) -> np.ndarray:
    """`draws` random row subsets of `size` out of `n` (without replacement), shape (draws, size)."""
    if not 1 <= size <= n:
        raise ValueError(f"size must be 1..{n} (the seed count), got {size}")
    if draws < 1:
        raise ValueError(f"draws must be at least 1, got {draws}")
    return np.argsort(gen.random((draws, n)), axis=1)[:, :size]


def subsample_statistic(
    scores: np.ndarray, size: int, statistic: Statistic = iqm, *, draws: int = 1000, rng: RngLike = 0
) -> np.ndarray:
    """`statistic` of `draws` random groups of `size` seeds (rows, without replacement): a smaller study."""
    scores = _scores(scores)
    rows = _subsets(scores.shape[0], size, draws, np.random.default_rng(rng))
    return np.array([statistic(scores[r]) for r in rows], dtype=float)


def subsample_ratios(
    x: np.ndarray,
    y: np.ndarray,
    size: int,
    statistic: Statistic = iqm,
    *,
    draws: int = 1000,
    rng: RngLike = 0,
) -> np.ndarray:
    """`draws` ratios statistic(x[sub_x]) / statistic(y[sub_y]) over random `size`-seed subsets of each."""
    x, y = _pair(x, y)
    gen = np.random.default_rng(rng)
    rows_x = _subsets(x.shape[0], size, draws, gen)
    rows_y = _subsets(y.shape[0], size, draws, gen)
    ratio = _ratio(statistic)
    return np.array([ratio(x[rx], y[ry]) for rx, ry in zip(rows_x, rows_y)], dtype=float)
