"""One set of trained tables run by two execution rules, compared seed by seed.

An evaluation-only variant (`learned_by` in the study's config: conventional-exec-blend runs
conventional's tables with the fuzzy blend, fuzzy-exec-crisp fuzzy's tables crisply) and the variant
whose tables it runs share every seed's policy, so they are paired: the unit is the seed's log SCT
ratio d = log(mean SCT of the variant) - log(mean SCT of its tables' own execution), each mean over
the seed's test sets (a pair where either mean is not positive is left out, and counted).

- **p-value**: the two-sided sign-flip permutation test of mean d = 0 (`scipy.stats.permutation_test`,
  one sample, signs flipped): its null is "the two rules' scores of one policy are exchangeable", so d
  is symmetric about 0. Exact, every one of the 2^n sign patterns, up to 12 pairs
  (`inference.EXACT_LIMIT`), else Monte Carlo over `inference.RESAMPLES`; the smallest p-value the
  exact test gives is 2 / 2^n (0.0625 at 5 pairs, 0.0005 at 12).
- **Interval**: the paired t interval of mean d, exponentiated: the ratio of the geometric means over
  seeds of the two rules' per-seed SCT, with n - 1 degrees of freedom.
- **Minimum detectable effect** (`mde_ratio`): exp((t_{1-a/2} + t_{power}) sd / sqrt(n)), the smallest
  ratio above 1 decided with 80 % power at this spread (None where the exact test cannot reach 0.05).

Their size and coverage at n are measured on the pairs' own d (`omniq.study.analysis.calibration.
calibrate_paired`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from omniq.study.analysis import inference as inf
from omniq.study.analysis.statistics import Interval

TEST_NAME = "two-sided sign-flip permutation test of the mean per-seed log SCT ratio"
INTERVAL = "paired t interval on the mean per-seed log SCT ratio (a ratio of geometric means over seeds)"


def log_ratios(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, int]:
    """Per pair (row) of two (seeds, sets) matrices of the same seeds, log(mean x) - log(mean y) over
    the defined sets, and how many pairs were left out (a mean undefined or not positive)."""
    a, b = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if a.shape[0] != b.shape[0]:
        raise ValueError(f"paired matrices need the same seeds ({a.shape[0]} vs {b.shape[0]})")
    with np.errstate(invalid="ignore", divide="ignore"):
        m_x, m_y = np.nanmean(a, axis=-1), np.nanmean(b, axis=-1)
        kept = (m_x > 0) & (m_y > 0)
        return np.log(m_x[kept]) - np.log(m_y[kept]), int((~kept).sum())


def exact(n: int, limit: int = inf.EXACT_LIMIT) -> bool:
    """Whether the sign-flip test of n pairs enumerates every sign pattern (at most `limit`)."""
    return 2**n <= limit


def test_name(n: int) -> str:
    """The p-value's procedure at n pairs, in words."""
    how = f"exact, {2**n} sign patterns" if exact(n) else f"Monte Carlo, {inf.RESAMPLES} sign patterns"
    return f"{TEST_NAME} ({how})"


def smallest_p_value(n: int) -> float:
    """The smallest two-sided p-value the sign-flip test can give at n pairs."""
    return 2.0 / 2**n if exact(n) else 2.0 / (inf.RESAMPLES + 1)


def _mean(d: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(d, axis=axis)


def sign_flip_p_value(
    d: np.ndarray, *, resamples: int = inf.RESAMPLES, rng: int = inf.RNG_SEED, limit: int = inf.EXACT_LIMIT
) -> np.ndarray:
    """Two-sided sign-flip p-value of mean d = 0 along the last axis (leading axes: separate tests),
    exact up to `limit` sign patterns, else Monte Carlo over `resamples`."""
    d = np.asarray(d, dtype=float)
    if d.shape[-1] < 1:
        raise ValueError("a sign-flip test needs at least one pair")
    result = stats.permutation_test(
        (d,),
        _mean,
        permutation_type="samples",
        vectorized=True,
        n_resamples=np.inf if exact(d.shape[-1], limit) else resamples,
        alternative="two-sided",
        axis=-1,
        random_state=rng,
    )
    return np.minimum(np.asarray(result.pvalue, dtype=float), 1.0)


def log_bounds(d: np.ndarray, confidence: float = inf.CONFIDENCE) -> tuple:
    """(point, low, high) of mean d along the last axis: the paired t interval, on the log scale."""
    d = np.asarray(d, dtype=float)
    n = d.shape[-1]
    point = d.mean(axis=-1)
    half = stats.t.ppf(0.5 + confidence / 2, n - 1) * d.std(axis=-1, ddof=1) / math.sqrt(n)
    return point, point - half, point + half


def ratio_interval(d: np.ndarray, digits: int = 4) -> Interval | None:
    """The paired interval of the ratio (exp of `log_bounds`); the point alone from one pair; None
    from none."""
    if d.size == 0:
        return None
    bounds = (d.mean(),) * 3 if d.size == 1 else log_bounds(d)
    return Interval(*(round(float(np.exp(b)), digits) for b in bounds))


def p_value(d: np.ndarray) -> float | None:
    """`sign_flip_p_value` of the pairs' d, rounded; None under 2 pairs."""
    return None if d.size < 2 else round(float(sign_flip_p_value(d)), 4)


def mde_ratio(d: np.ndarray, alpha: float = inf.ALPHA, power: float = inf.POWER) -> float | None:
    """The smallest ratio above 1 the paired test decides with `power` at the spread of d (None where
    the exact test cannot reach `alpha`)."""
    n = d.size
    if n < 2 or smallest_p_value(n) > alpha:
        return None
    quantiles = stats.t.ppf(1 - alpha / 2, n - 1) + stats.t.ppf(power, n - 1)
    return round(float(np.exp(quantiles * d.std(ddof=1) / math.sqrt(n))), 4)
