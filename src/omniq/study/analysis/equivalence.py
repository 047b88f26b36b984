"""Equivalence: "no difference" as a claim that can be decided (issue 36), by two one-sided tests.

`tost(a, b, margin)` tests H0: mean(a) - mean(b) <= -margin and H0: mean(a) - mean(b) >= +margin,
each by a one-sided Welch t test on the per-seed values (the seed is the unit), and declares the two
equivalent within the margin where both are rejected at `alpha`: the larger of the two p-values is
the TOST p-value, and equivalently the (1 - 2 alpha) Welch interval of the difference lies inside
(-margin, +margin). The margin is stated before the run (experiments/factorial/plan.json:
`relative_margin`, a share of the baseline's excess over a floor such as the oracle's).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

ALPHA = 0.05


@dataclass(frozen=True)
class Equivalence:
    """The TOST of mean(a) - mean(b) against +-margin."""

    difference: float
    low: float  # the (1 - 2 alpha) Welch interval of the difference
    high: float
    margin: float
    p_lower: float  # H0: difference <= -margin
    p_upper: float  # H0: difference >= +margin
    alpha: float = ALPHA
    p_difference: float = 1.0  # two-sided Welch p of H0: difference = 0 (a direction's evidence)
    se: float = 0.0  # the Welch standard error of the difference
    df: float = math.inf  # its Welch-Satterthwaite degrees of freedom

    @property
    def mde(self) -> float:
        """The smallest difference these seeds would decide from zero with 80 % power (two-sided Welch
        test at 0.05): (t_0.975 + t_0.80) x se."""
        return float((stats.t.ppf(0.975, self.df) + stats.t.ppf(0.80, self.df)) * self.se)

    @property
    def p_value(self) -> float:
        """The TOST p-value: the larger one-sided p."""
        return max(self.p_lower, self.p_upper)

    @property
    def verdict(self) -> str:
        """ "equivalent" (the interval inside +-margin), "smaller" or "larger" (the interval on one side
        of 0), else "undecided"."""
        if self.p_value < self.alpha:
            return "equivalent"
        if self.high < 0:
            return "smaller"
        return "larger" if self.low > 0 else "undecided"

    def to_dict(self) -> dict:
        """JSON-ready, with the p-value and the verdict."""
        return {**asdict(self), "p_value": self.p_value, "verdict": self.verdict, "mde": self.mde}


def relative_margin(baseline: Sequence[float], floor: float, share: float) -> float:
    """`share` of the baseline's mean excess over `floor` (e.g. 0.15 of conventional's curvature above
    the oracle's): the margin of a claim stated relative to what there is to improve."""
    if not 0 < share < 1:
        raise ValueError(f"the margin's share must lie in (0, 1), got {share}")
    return share * abs(float(np.mean(baseline)) - floor)


def tost(a: Sequence[float], b: Sequence[float], margin: float, alpha: float = ALPHA) -> Equivalence:
    """Two one-sided Welch t tests of mean(a) - mean(b) against +-margin (module docstring); needs at
    least 2 values a side and a positive margin."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size < 2 or y.size < 2:
        raise ValueError("a TOST needs at least 2 values a side")
    if not margin > 0:
        raise ValueError(f"the equivalence margin must be positive, got {margin}")
    va, vb = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    se = math.sqrt(va + vb)
    difference = float(x.mean() - y.mean())
    if se == 0:
        inside = abs(difference) < margin
        p = 0.0 if inside else 1.0
        p_zero = 1.0 if difference == 0 else 0.0
        return Equivalence(difference, difference, difference, margin, p, p, alpha, p_zero)
    df = (va + vb) ** 2 / (va**2 / (x.size - 1) + vb**2 / (y.size - 1))
    half = float(stats.t.ppf(1 - alpha, df)) * se
    p_lower = float(stats.t.sf((difference + margin) / se, df))
    p_upper = float(stats.t.cdf((difference - margin) / se, df))
    p_zero = float(2 * stats.t.sf(abs(difference) / se, df))
    return Equivalence(
        difference, difference - half, difference + half, margin, p_lower, p_upper, alpha, p_zero, se, df
    )
