"""TOST (omniq.study.analysis.equivalence): each one-sided p is scipy's Welch test of shifted data;
equal means at many seeds are equivalent, a shift past the margin is not, and the verdicts follow
the interval."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from omniq.study.analysis.equivalence import relative_margin, tost


def test_the_one_sided_p_values_are_welchs_on_shifted_samples() -> None:
    rng = np.random.default_rng(0)
    a, b, margin = rng.normal(1.0, 0.3, 15), rng.normal(1.1, 0.5, 12), 0.2
    result = tost(a, b, margin)
    lower = stats.ttest_ind(a + margin, b, equal_var=False, alternative="greater").pvalue
    upper = stats.ttest_ind(a - margin, b, equal_var=False, alternative="less").pvalue
    assert result.p_lower == pytest.approx(lower) and result.p_upper == pytest.approx(upper)
    assert result.difference == pytest.approx(a.mean() - b.mean())
    assert result.p_value == pytest.approx(max(lower, upper))
    inside = -margin < result.low and result.high < margin
    assert inside == (result.p_value < 0.05)  # the 90 % interval inside the margin is the same decision


def test_verdicts() -> None:
    rng = np.random.default_rng(1)
    base = rng.normal(2.0, 0.1, 15)
    assert tost(base + rng.normal(0, 0.02, 15), base, 0.1).verdict == "equivalent"
    assert tost(base - 0.5, base, 0.1).verdict == "smaller"
    assert tost(base + 0.5, base, 0.1).verdict == "larger"
    few = rng.normal(2.0, 1.0, 3)
    assert tost(few, few[::-1] + 0.3, 0.1).verdict == "undecided"
    assert tost([1.0, 1.0], [1.0, 1.0], 0.1).verdict == "equivalent"
    assert tost(base, base, 0.1).to_dict()["verdict"] == "equivalent"
    with pytest.raises(ValueError):
        tost([1.0], [1.0, 2.0], 0.1)
    with pytest.raises(ValueError):
        tost(base, base, 0.0)


def test_the_margin_is_a_share_of_the_excess_over_the_floor() -> None:
    assert relative_margin([3.0, 5.0], floor=2.0, share=0.15) == pytest.approx(0.3)
    with pytest.raises(ValueError):
        relative_margin([3.0], 2.0, 1.5)
