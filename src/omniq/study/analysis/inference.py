"""Two-method comparisons that hold their nominal level at a study's few seeds.

The unit is the seed (one trained policy): each method's (seeds, sets) matrix becomes one score per
seed, the mean over its sets (undefined entries left out; a seed with none defined is dropped).

- **p-values**: a two-sided permutation test of the difference of mean per-seed scores
  (`scipy.stats.permutation_test`, the seeds of both methods relabelled): exact, every relabelling
  enumerated, where there are at most `EXACT_LIMIT` (up to 7 seeds a side), else Monte Carlo over
  `RESAMPLES` relabellings (p = (k + 1) / (R + 1), valid at any R). Its null is "the two methods'
  seeds come from one distribution", which gives a ratio of 1 and a difference of 0 alike, so the
  ratio and the difference of one comparison share their p-value. An exact test cannot go below
  2 / C(n_x + n_y, n_x) (`smallest_p_value`): 2/252 = 0.0079 at 5 seeds a side, 0.1 at 3.
- **Intervals**: Welch's t interval on the per-seed means for a difference; for a ratio of means,
  Welch's t on the log scale (log mean x - log mean y with its delta-method standard error and the
  Welch-Satterthwaite degrees of freedom), exponentiated. Chosen by measured coverage
  (`omniq.study.analysis.calibration`): on normal seeds with the 30-seed study's means and
  spreads, the percentile bootstrap of the ratio covered 84 % and BCa 85 % at 5 seeds a side (89 %
  and 90 % at 10; 300 replicates each), these 95 % (4,000 replicates).
- **Minimum detectable effect** (`mde_ratio`): the smallest ratio of means above 1 that the test
  decides with 80 % power at these seed counts and this variance, (t_{1-a/2} + t_{power}) SE over
  the baseline's mean, added to 1 (None where the exact test cannot reach `ALPHA` at all).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from omniq.study.analysis.statistics import Interval

ALPHA = 0.05
CONFIDENCE = 0.95
POWER = 0.8
EXACT_LIMIT = 5000  # relabellings enumerated exactly up to this many (C(14, 7) = 3432)
RESAMPLES = 9999  # Monte Carlo relabellings above it
RNG_SEED = 0  # of the Monte Carlo relabellings: the same data always give the same p-value
MIN_SEEDS = 3  # a side: fewer and no size, coverage or minimum detectable effect is computed

TEST_NAME = "two-sided permutation test of the difference of mean per-seed scores"
RATIO_INTERVAL = "Welch t interval on the log ratio of mean per-seed scores"
DIFFERENCE_INTERVAL = "Welch t interval on the difference of mean per-seed scores"


def per_seed(matrix: np.ndarray) -> np.ndarray:
    """One score per seed (row) of a (seeds, sets) matrix: its mean over the defined (non-nan) sets;
    rows with none defined are dropped."""
    array = np.asarray(matrix, dtype=float)
    if array.ndim == 1:
        return array[~np.isnan(array)]
    defined = ~np.isnan(array).all(axis=1)
    with np.errstate(invalid="ignore"):
        return np.nanmean(array[defined], axis=1)


def relabellings(n_x: int, n_y: int) -> int:
    """How many distinct ways the pooled seeds split into groups of n_x and n_y."""
    return math.comb(n_x + n_y, n_x)


def exact(n_x: int, n_y: int) -> bool:
    """Whether the permutation test at these seed counts enumerates every relabelling."""
    return relabellings(n_x, n_y) <= EXACT_LIMIT


def test_name(n_x: int, n_y: int) -> str:
    """The p-value's procedure at these seed counts, in words."""
    how = (
        f"exact, {relabellings(n_x, n_y)} relabellings"
        if exact(n_x, n_y)
        else f"Monte Carlo, {RESAMPLES} relabellings"
    )
    return f"{TEST_NAME} ({how})"


def smallest_p_value(n_x: int, n_y: int) -> float:
    """The smallest two-sided p-value the permutation test can give at these seed counts."""
    return 2.0 / relabellings(n_x, n_y) if exact(n_x, n_y) else 2.0 / (RESAMPLES + 1)


def _mean_difference(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


def permutation_p_value(
    x: np.ndarray, y: np.ndarray, *, resamples: int = RESAMPLES, rng: int = RNG_SEED
) -> np.ndarray:
    """Two-sided permutation p-value of no difference between the mean scores of `x` and `y` along
    their last axis (leading axes: independent comparisons, as the calibration batches them);
    exact where `exact` says so, else Monte Carlo over `resamples` relabellings."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n_x, n_y = x.shape[-1], y.shape[-1]
    if min(n_x, n_y) < 1:
        raise ValueError("a permutation test needs at least one seed a side")
    result = stats.permutation_test(
        (x, y),
        _mean_difference,
        permutation_type="independent",
        vectorized=True,
        n_resamples=np.inf if exact(n_x, n_y) else resamples,
        alternative="two-sided",
        axis=-1,
        random_state=rng,
    )
    return np.minimum(np.asarray(result.pvalue, dtype=float), 1.0)


def p_value(x: np.ndarray, y: np.ndarray) -> float | None:
    """`permutation_p_value` of two methods' (seeds, sets) matrices, per seed; None below 2 seeds a side."""
    a, b = per_seed(x), per_seed(y)
    if min(a.size, b.size) < 2:
        return None
    return round(float(permutation_p_value(a, b)), 4)


def _moments(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Mean, variance of the mean, and count along the last axis."""
    n = x.shape[-1]
    return x.mean(axis=-1), x.var(axis=-1, ddof=1) / n, n


def _welch_df(v_x: np.ndarray, v_y: np.ndarray, n_x: int, n_y: int) -> np.ndarray:
    """Welch-Satterthwaite degrees of freedom of two variances of means (n - 1 where both are 0)."""
    total = v_x + v_y
    with np.errstate(divide="ignore", invalid="ignore"):
        df = total**2 / (v_x**2 / (n_x - 1) + v_y**2 / (n_y - 1))
    return np.where(total > 0, df, float(min(n_x, n_y) - 1))


def difference_bounds(x: np.ndarray, y: np.ndarray, confidence: float = CONFIDENCE) -> tuple:
    """(point, low, high) of mean x - mean y along the last axis: Welch's t interval."""
    m_x, v_x, n_x = _moments(np.asarray(x, dtype=float))
    m_y, v_y, n_y = _moments(np.asarray(y, dtype=float))
    point = m_x - m_y
    half = stats.t.ppf(0.5 + confidence / 2, _welch_df(v_x, v_y, n_x, n_y)) * np.sqrt(v_x + v_y)
    return point, point - half, point + half


def ratio_bounds(x: np.ndarray, y: np.ndarray, confidence: float = CONFIDENCE) -> tuple:
    """(point, low, high) of mean x / mean y along the last axis: Welch's t on the log scale (nan
    where a mean is not positive)."""
    m_x, v_x, n_x = _moments(np.asarray(x, dtype=float))
    m_y, v_y, n_y = _moments(np.asarray(y, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        positive = (m_x > 0) & (m_y > 0)
        log_x, log_y = v_x / m_x**2, v_y / m_y**2  # delta method: variances of log means
        centre = np.where(positive, np.log(np.abs(m_x)) - np.log(np.abs(m_y)), np.nan)
        half = stats.t.ppf(0.5 + confidence / 2, _welch_df(log_x, log_y, n_x, n_y)) * np.sqrt(log_x + log_y)
        return np.exp(centre), np.exp(centre - half), np.exp(centre + half)


def _rounded_interval(bounds: tuple, digits: int) -> Interval:
    return Interval(*(round(float(b), digits) for b in bounds))


def _point_or_interval(x: np.ndarray, y: np.ndarray, bounds, ratio: bool, digits: int) -> Interval | None:
    """`bounds` of the per-seed scores; the point alone (as low and high) with a single seed on a
    side; None where a side has no defined seed."""
    a, b = per_seed(x), per_seed(y)
    if min(a.size, b.size) == 0:
        return None
    if min(a.size, b.size) == 1:
        with np.errstate(divide="ignore", invalid="ignore"):
            point = a.mean() / b.mean() if ratio else a.mean() - b.mean()
        return _rounded_interval((point, point, point), digits)
    return _rounded_interval(bounds(a, b), digits)


def difference_interval(x: np.ndarray, y: np.ndarray, digits: int = 4) -> Interval | None:
    """Welch interval of the difference of two (seeds, sets) matrices' means, per seed (the point alone
    with one seed on a side)."""
    return _point_or_interval(x, y, difference_bounds, False, digits)


def ratio_interval(x: np.ndarray, y: np.ndarray, digits: int = 4) -> Interval | None:
    """Log-scale Welch interval of the ratio of two (seeds, sets) matrices' means, per seed (the point
    alone with one seed on a side)."""
    return _point_or_interval(x, y, ratio_bounds, True, digits)


@dataclass(frozen=True)
class Spread:
    """A method's per-seed scores summarised: mean, standard deviation, seeds."""

    mean: float
    sd: float
    seeds: int

    @classmethod
    def of(cls, values: np.ndarray) -> Spread:
        values = np.asarray(values, dtype=float)
        return cls(float(values.mean()), float(values.std(ddof=1)), int(values.size))


def detectable_difference(x: Spread, y: Spread, alpha: float = ALPHA, power: float = POWER) -> float:
    """The difference of means a two-sided level-`alpha` test decides with probability `power` at
    these seed counts and standard deviations (Welch's t, its degrees of freedom)."""
    v_x, v_y = x.sd**2 / x.seeds, y.sd**2 / y.seeds
    df = float(_welch_df(np.float64(v_x), np.float64(v_y), x.seeds, y.seeds))
    return float((stats.t.ppf(1 - alpha / 2, df) + stats.t.ppf(power, df)) * math.sqrt(v_x + v_y))


MDE_STUDIES = 4000  # simulated studies behind `simulated_detectable_difference`
MDE_SEED = 0


def attainable_alpha(n_x: int, n_y: int, alpha: float = ALPHA) -> float:
    """The largest p-value the exact permutation test can give at these seed counts that is still below
    `alpha`, what it effectively tests at: its two-sided p-values (twice the smaller tail) step by
    2 / C(n_x + n_y, n_x); `alpha` itself where relabellings are drawn, not enumerated; 0 where even
    the smallest p-value is not below `alpha`."""
    if not exact(n_x, n_y):
        return alpha
    step = 2.0 / relabellings(n_x, n_y)
    below = math.ceil(alpha / step - 1e-9) - 1  # the most steps strictly below alpha
    return max(below, 0) * step


def simulated_detectable_difference(
    x: Spread, y: Spread, alpha: float = ALPHA, power: float = POWER
) -> float | None:
    """The difference of means that the comparison decides with probability `power`, found by
    simulation: the shift that a two-sided Welch t test at the exact permutation test's attainable
    level (`attainable_alpha`) decides in a share `power` of `MDE_STUDIES` studies like this one
    (normal scores, these seeds and spreads, seeded; bisection). At 5 seeds a side and 0.05 / 6 the
    analytic `detectable_difference` is decided in about 72 % of studies by Welch's test and 69 % by the
    permutation test; at this shift both reach about 80 % (tests/study/analysis/test_planned.py). None
    where no effect is decidable (the exact test's smallest p-value is not below `alpha`) or neither
    sample varies."""
    level = attainable_alpha(x.seeds, y.seeds, alpha)
    se = math.sqrt(x.sd**2 / x.seeds + y.sd**2 / y.seeds)
    if level <= 0 or se == 0:
        return None
    gen = np.random.default_rng(MDE_SEED)
    m_a, v_a, n_a = _moments(gen.standard_normal((MDE_STUDIES, x.seeds)) * x.sd)
    m_b, v_b, n_b = _moments(gen.standard_normal((MDE_STUDIES, y.seeds)) * y.sd)
    critical = stats.t.ppf(1 - level / 2, _welch_df(v_a, v_b, n_a, n_b))  # a shift moves the means only
    error = np.sqrt(v_a + v_b)

    def decided(shift: float) -> float:
        return float(np.mean(np.abs(m_a + shift - m_b) > critical * error))

    low, high = 0.0, 2.0 * detectable_difference(x, y, level, power) + se
    while decided(high) < power:
        high *= 2.0
    for _ in range(30):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if decided(middle) < power else (low, middle)
    return float(high)


def mde_ratio(x: Spread, y: Spread, alpha: float = ALPHA, power: float = POWER) -> float | None:
    """The smallest ratio of means above 1 decided with `power` (None where the exact test's smallest
    p-value is not below `alpha`, so no effect is decidable, or the baseline's mean is not positive)."""
    if smallest_p_value(x.seeds, y.seeds) >= alpha or y.mean <= 0:
        return None
    return round(1.0 + detectable_difference(x, y, alpha, power) / y.mean, 4)
