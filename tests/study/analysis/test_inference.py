"""The comparisons' procedures (`omniq.study.analysis.inference`) and the power analysis
(`omniq.study.analysis.power`) on numbers known by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from omniq.study.analysis import inference as inf
from omniq.study.analysis.power import seeds_for_power, simulated_power, spread_from_interval
from omniq.study.design.study import POWERED_SEEDS


def test_the_exact_test_enumerates_every_relabelling_and_its_floor_is_two_over_their_count() -> None:
    x, y = np.arange(5.0), np.arange(5.0) + 10  # completely separated: the most extreme relabelling
    assert inf.exact(5, 5) and inf.relabellings(5, 5) == 252
    assert float(inf.permutation_p_value(x, y)) == pytest.approx(2 / 252)
    assert inf.smallest_p_value(5, 5) == pytest.approx(2 / 252) and inf.smallest_p_value(3, 3) == 0.1
    assert float(inf.permutation_p_value(y, x)) == pytest.approx(2 / 252)  # two-sided
    assert float(inf.permutation_p_value(x, x.copy())) == 1.0
    assert not inf.exact(10, 10) and inf.smallest_p_value(10, 10) == pytest.approx(2 / 10_000)
    assert "exact, 252 relabellings" in inf.test_name(5, 5) and "Monte Carlo" in inf.test_name(10, 10)


def test_monte_carlo_p_values_are_repeatable_and_batched_rows_are_separate_tests() -> None:
    gen = np.random.default_rng(3)
    x, y = gen.normal(size=(3, 12)), gen.normal(size=(3, 12))
    x[1] += 5.0  # only the second row differs
    p = inf.permutation_p_value(x, y)
    assert p.shape == (3,) and p[1] == pytest.approx(1 / (inf.RESAMPLES + 1) * 2, rel=1e-9)
    assert [float(inf.permutation_p_value(x[k], y[k])) for k in (0, 2)] == pytest.approx([p[0], p[2]])
    assert np.array_equal(p, inf.permutation_p_value(x, y))


def test_welch_intervals_by_hand_and_the_ratio_on_the_log_scale() -> None:
    x, y = np.array([[1.0], [2.0], [3.0]]), np.array([[2.0], [4.0], [6.0], [8.0]])
    difference = inf.difference_interval(x, y)
    v_x, v_y = 1.0 / 3, (20.0 / 3) / 4
    df = (v_x + v_y) ** 2 / (v_x**2 / 2 + v_y**2 / 3)
    half = stats.t.ppf(0.975, df) * math.sqrt(v_x + v_y)
    assert difference.point == -3.0 and difference.high == pytest.approx(-3.0 + half, abs=1e-4)
    ratio = inf.ratio_interval(x, y)
    l_x, l_y = v_x / 4.0, v_y / 25.0  # variances of the log means (delta method)
    df = (l_x + l_y) ** 2 / (l_x**2 / 2 + l_y**2 / 3)
    log_half = stats.t.ppf(0.975, df) * math.sqrt(l_x + l_y)
    assert ratio.point == 0.4 and ratio.low == pytest.approx(0.4 * math.exp(-log_half), abs=1e-4)
    assert ratio.high == pytest.approx(0.4 * math.exp(log_half), abs=1e-4)
    assert inf.ratio_interval(x[:1], y) == inf.Interval(0.2, 0.2, 0.2)  # one seed: the point alone
    assert inf.p_value(x[:1], y) is None


def test_per_seed_scores_leave_undefined_sets_and_seeds_out() -> None:
    matrix = np.array([[1.0, np.nan], [np.nan, np.nan], [2.0, 4.0]])
    assert inf.per_seed(matrix).tolist() == [1.0, 3.0]


def test_the_minimum_detectable_effect_grows_with_the_spread_and_needs_a_reachable_test() -> None:
    base = inf.Spread(0.5, 0.1, 5)
    assert inf.mde_ratio(inf.Spread(0.5, 0.1, 3), inf.Spread(0.5, 0.1, 3)) is None  # p >= 0.1 at 3 a side
    at_alpha = inf.smallest_p_value(3, 7)  # 2/120: a p-value equal to alpha decides nothing
    assert inf.mde_ratio(inf.Spread(0.6, 0.1, 3), inf.Spread(0.5, 0.1, 7), alpha=at_alpha) is None
    assert inf.mde_ratio(inf.Spread(0.6, 0.1, 3), inf.Spread(0.5, 0.1, 7), alpha=at_alpha * 1.01) is not None
    tight, loose = inf.mde_ratio(inf.Spread(0.6, 0.05, 5), base), inf.mde_ratio(inf.Spread(0.6, 0.2, 5), base)
    assert 1.0 < tight < loose
    v_x, v_y = 0.05**2 / 5, 0.1**2 / 5
    df = (v_x + v_y) ** 2 / ((v_x**2 + v_y**2) / 4)  # Welch's, 5.88
    expected = (stats.t.ppf(0.975, df) + stats.t.ppf(0.8, df)) * math.sqrt(v_x + v_y) / 0.5
    assert tight == pytest.approx(1 + expected, abs=1e-4) and tight == pytest.approx(1.336, abs=1e-3)


def test_the_powered_seed_count_decides_a_ratio_of_1_20_from_the_30_seed_summary() -> None:
    # the README's 30-seed study: conventional 0.541 [0.502, 0.572], fuzzy 0.649 [0.621, 0.676]
    conventional = spread_from_interval(0.541, 0.502, 0.572, 30)
    fuzzy = spread_from_interval(0.649, 0.621, 0.676, 30)
    assert conventional.sd == pytest.approx(0.0978, abs=1e-4) and fuzzy.sd == pytest.approx(0.0769, abs=1e-4)
    n = seeds_for_power(fuzzy, conventional, 1.20)
    assert n == POWERED_SEEDS
    assert simulated_power(fuzzy, conventional, 1.20, n) >= 0.8  # the study's own test, simulated
    assert simulated_power(fuzzy, conventional, 1.20, n - 2) < 0.8
    assert seeds_for_power(fuzzy, conventional, 1.15) > n
