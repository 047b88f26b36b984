"""How many seeds a comparison needs: the seed count that decides a true SCT ratio with a given power.

`seeds_for_power` is analytic: the smallest n a side at which Welch's t (the study's interval) has
its detectable difference (`inference.detectable_difference`) at or below the true difference, and
the exact permutation test can reach `ALPHA` at all. `simulated_power` checks it with the study's
own test: normal seeds with the two methods' means and standard deviations, the permutation test of
`inference` on each simulated study, the share that rejects.

Where only a study's summary is known (mean and 95 % interval of each method's mean over n seeds),
`spread_from_interval` recovers the per-seed standard deviation from the interval's width (half
width = 1.96 sd / sqrt(n)): how the default seed count was derived from the README's 30-seed study.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from omniq.study.analysis import inference as inf
from omniq.study.analysis.calibration import CALIBRATION_RESAMPLES

MAX_SEEDS = 1000


def spread_from_interval(
    mean: float, low: float, high: float, seeds: int, confidence: float = 0.95
) -> inf.Spread:
    """The per-seed spread behind a mean's normal-theory interval [low, high] over `seeds` seeds."""
    z = stats.norm.ppf(0.5 + confidence / 2)
    return inf.Spread(mean, float((high - low) / (2 * z) * math.sqrt(seeds)), seeds)


def _at(spread: inf.Spread, seeds: int, mean: float | None = None) -> inf.Spread:
    return inf.Spread(spread.mean if mean is None else mean, spread.sd, seeds)


def seeds_for_power(
    x: inf.Spread, y: inf.Spread, ratio: float, power: float = inf.POWER, alpha: float = inf.ALPHA
) -> int:
    """The fewest seeds a side at which a true ratio of means `ratio` (x over y, with x's and y's
    standard deviations) is decided with probability `power` (Welch's t, analytic)."""
    difference = abs(ratio - 1.0) * y.mean
    if difference <= 0:
        raise ValueError(f"ratio must differ from 1, got {ratio}")
    for n in range(2, MAX_SEEDS + 1):
        reachable = inf.smallest_p_value(n, n) <= alpha
        if reachable and inf.detectable_difference(_at(x, n), _at(y, n), alpha, power) <= difference:
            return n
    raise ValueError(f"more than {MAX_SEEDS} seeds a side would be needed")


def simulated_power(
    x: inf.Spread,
    y: inf.Spread,
    ratio: float,
    seeds: int,
    *,
    replicates: int = 2000,
    resamples: int = CALIBRATION_RESAMPLES,
    rng: int = 0,
) -> float:
    """The share of simulated studies of `seeds` seeds a side (normal seeds, x's mean `ratio` times
    y's) in which the study's permutation test rejects at ALPHA."""
    gen = np.random.default_rng(rng)
    draw_x = gen.normal(ratio * y.mean, x.sd, size=(replicates, seeds))
    draw_y = gen.normal(y.mean, y.sd, size=(replicates, seeds))
    p = inf.permutation_p_value(draw_x, draw_y, resamples=resamples, rng=rng)
    return round(float(np.mean(p <= inf.ALPHA)), 4)
