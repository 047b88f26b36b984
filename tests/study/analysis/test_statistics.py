"""Interquartile mean, whole-policy bootstrap intervals, probability of improvement (omniq.study.analysis.statistics)."""

from __future__ import annotations

import numpy as np
import pytest

from omniq.study.analysis.statistics import (
    bootstrap_ci,
    bootstrap_replicates,
    difference_ci,
    iqm,
    probability_of_improvement,
    probability_of_improvement_ci,
    ratio_ci,
    subsample_ratios,
    subsample_statistic,
)


def _scores(n_seeds: int, n_tasks: int = 4, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).normal(20.0, 3.0, size=(n_seeds, n_tasks))


# --- interquartile mean -------------------------------------------------------------------------


def test_iqm_of_one_to_eight_is_the_mean_of_three_to_six() -> None:
    assert iqm(np.arange(1, 9)) == pytest.approx(4.5)


def test_iqm_trims_floor_of_a_quarter_from_each_end() -> None:
    # n = 10: floor(2.5) = 2 dropped each side -> mean(3, 4, 5, 6, 7, 8) = 5.5 (the outlier 100 is gone).
    assert iqm(np.array([7, 1, 100, 2, 9, 3, 8, 4, 6, 5])) == pytest.approx(5.5)
    # n = 7: floor(1.75) = 1 dropped each side -> mean(1, 2, 3, 4, 5) = 3.
    assert iqm(np.array([10, 0, 3, 1, 5, 2, 4])) == pytest.approx(3.0)
    # n = 3: nothing dropped -> the plain mean.
    assert iqm(np.array([1.0, 2.0, 6.0])) == pytest.approx(3.0)


def test_iqm_flattens_a_seed_by_task_array() -> None:
    assert iqm(np.arange(1, 9).reshape(4, 2)) == pytest.approx(4.5)


def test_iqm_rejects_an_empty_array() -> None:
    with pytest.raises(ValueError):
        iqm(np.array([]))


# --- bootstrap over whole policies -------------------------------------------------------------------------


def test_bootstrap_ci_contains_the_point_estimate() -> None:
    scores = _scores(10)
    ci = bootstrap_ci(scores, reps=500)
    assert ci.point == pytest.approx(iqm(scores))
    assert ci.low < ci.point < ci.high


def test_bootstrap_ci_shrinks_with_more_seeds() -> None:
    few, many = bootstrap_ci(_scores(5), reps=500), bootstrap_ci(_scores(50), reps=500)
    assert many.high - many.low < 0.5 * (few.high - few.low)


def test_same_rng_seed_gives_the_same_interval() -> None:
    scores = _scores(8)
    assert bootstrap_ci(scores, reps=300, rng=3) == bootstrap_ci(scores, reps=300, rng=3)
    assert bootstrap_ci(scores, reps=300, rng=3) != bootstrap_ci(scores, reps=300, rng=4)
    generated = bootstrap_ci(scores, reps=300, rng=np.random.default_rng(3))
    assert generated == bootstrap_ci(scores, reps=300, rng=3)
    x, y = _scores(8), _scores(9, seed=2)
    assert ratio_ci(x, y, reps=300, rng=5) == ratio_ci(x, y, reps=300, rng=5)
    assert probability_of_improvement_ci(x, y, reps=300, rng=5) == probability_of_improvement_ci(
        x, y, reps=300, rng=5
    )
    again = subsample_ratios(x, y, 5, draws=50, rng=5)
    np.testing.assert_array_equal(subsample_ratios(x, y, 5, draws=50, rng=5), again)


@pytest.mark.parametrize(
    "bad",
    [np.zeros((0, 4)), np.zeros((3, 0)), np.arange(5.0), np.array([[1.0, np.nan]])],
    ids=["no seeds", "no tasks", "1-D", "nan"],
)
def test_bootstrap_rejects_bad_scores(bad: np.ndarray) -> None:
    with pytest.raises(ValueError):
        bootstrap_ci(bad, reps=10)


def test_bootstrap_rejects_bad_settings() -> None:
    with pytest.raises(ValueError):
        bootstrap_ci(_scores(5), reps=0)
    with pytest.raises(ValueError):
        bootstrap_ci(_scores(5), reps=10, confidence=1.0)


# --- probability of improvement -----------------------------------------------------------------


def test_identical_samples_are_a_coin_flip() -> None:
    x = _scores(7)
    assert probability_of_improvement(x, x) == pytest.approx(0.5)
    assert probability_of_improvement(x, x, lower_is_better=False) == pytest.approx(0.5)


def test_fully_separated_samples() -> None:
    fast, slow = _scores(5), _scores(6) + 100.0
    assert probability_of_improvement(fast, slow) == 1.0
    assert probability_of_improvement(fast, slow, lower_is_better=False) == 0.0
    assert probability_of_improvement(slow, fast) == 0.0


def test_probability_of_improvement_by_hand_with_ties() -> None:
    # Task 0, lower is better, x = 1, 2, 3 vs y = 2, 4: pairs (1,2) (1,4) (2,4) (3,4) better,
    # (2,2) a tie, (3,2) worse -> (4 + 0.5) / 6 = 0.75. Task 1 is all ties -> 0.5. Mean 0.625.
    # Higher is better: only (3,2) better, one tie -> (1 + 0.5) / 6 = 0.25; mean with 0.5 -> 0.375.
    x = np.array([[1.0, 5.0], [2.0, 5.0], [3.0, 5.0]])
    y = np.array([[2.0, 5.0], [4.0, 5.0]])
    assert probability_of_improvement(x, y) == pytest.approx(0.625)
    assert probability_of_improvement(x, y, lower_is_better=False) == pytest.approx(0.375)


def test_probability_of_improvement_ci() -> None:
    x, y = _scores(10), _scores(10, seed=2) + 2.0
    ci = probability_of_improvement_ci(x, y, reps=300)
    assert ci.point == pytest.approx(probability_of_improvement(x, y))
    assert 0.0 <= ci.low < ci.point < ci.high <= 1.0


def test_mismatched_task_counts_are_rejected() -> None:
    with pytest.raises(ValueError, match="task counts"):
        probability_of_improvement(_scores(5, 4), _scores(5, 3))
    with pytest.raises(ValueError, match="task counts"):
        ratio_ci(_scores(5, 4), _scores(5, 3), reps=10)


# --- ratios, subsampling, success rate ----------------------------------------------------------


def test_ratio_of_x_to_twice_x_is_a_half() -> None:
    x = _scores(10)
    ci = ratio_ci(x, 2 * x, reps=500)
    assert ci.point == pytest.approx(0.5)
    assert ci.low < 0.5 < ci.high
    assert ci.high - ci.low < 0.2


def test_subsample_ratios_show_the_spread_of_a_small_study() -> None:
    x, y = _scores(20), _scores(20, seed=2)
    five, fifteen = subsample_ratios(x, y, 5, draws=300), subsample_ratios(x, y, 15, draws=300)
    assert five.shape == (300,)
    assert np.std(fifteen) < np.std(five)
    np.testing.assert_allclose(subsample_ratios(x, y, 20, draws=5), iqm(x) / iqm(y))  # all seeds: no spread
    with pytest.raises(ValueError):
        subsample_ratios(x, y, 21)


def test_subsample_statistic_uses_groups_without_replacement() -> None:
    scores = np.arange(10.0)[:, None] * np.ones((1, 2))
    sums = subsample_statistic(scores, 10, lambda s: float(s[:, 0].sum()), draws=20)
    np.testing.assert_array_equal(sums, 45.0)  # each seed exactly once
    assert subsample_statistic(scores, 3, draws=50).shape == (50,)


# --- whole-policy bootstrap ---------------------------------------------------------------------


def test_whole_policy_bootstrap_keeps_a_policys_sets_together() -> None:
    scores = np.column_stack([np.arange(6.0), 1000.0 + np.arange(6.0)])

    def check(replicate: np.ndarray) -> float:
        np.testing.assert_array_equal(replicate[:, 1] - replicate[:, 0], 1000.0)  # rows stay whole
        return iqm(replicate)

    bootstrap_ci(scores, check, reps=200)


def test_a_policy_as_good_on_every_set_counts_once_not_four_times() -> None:
    # Each policy is equally good or bad on all 4 sets: resampling whole policies, the 4 copies of a
    # policy's number come along together, so the interval is that of the one-set matrix (a bootstrap
    # drawing seeds independently per set would average 4 draws and be half as wide).
    policy_quality = np.random.default_rng(7).normal(0.0, 1.0, size=40)
    four = bootstrap_ci(np.repeat(policy_quality[:, None], 4, axis=1), np.mean, reps=2000)
    one = bootstrap_ci(policy_quality[:, None], np.mean, reps=2000)
    assert four.point == pytest.approx(policy_quality.mean())
    assert (four.low, four.high) == pytest.approx((one.low, one.high))
    assert four.high - four.low > 2 * 1.96 * 0.8 / np.sqrt(40)  # sd/sqrt(n) wide, not sd/sqrt(4n)


def test_whole_policy_bootstraps_with_one_seed_draw_the_same_policies() -> None:
    """Two measures of one method, same rng and seed count: the same resampled rows."""
    a = _scores(9)
    b = 2.0 * a + 1.0  # an affine function of a: equal rows give exactly the transformed interval
    ia = bootstrap_ci(a, np.mean, reps=300, rng=4)
    ib = bootstrap_ci(b, np.mean, reps=300, rng=4)
    assert (ib.low, ib.high) == pytest.approx((2 * ia.low + 1, 2 * ia.high + 1))


def test_difference_ci() -> None:
    x = _scores(12)
    ci = difference_ci(x + 3.0, x, reps=300)
    assert ci.point == pytest.approx(3.0)
    assert ci.low < 3.0 < ci.high
    assert difference_ci(x + 3.0, x, reps=300, rng=2) == difference_ci(x + 3.0, x, reps=300, rng=2)


@pytest.mark.parametrize("statistic", [np.mean, np.median, iqm])
@pytest.mark.parametrize("shape", [(1, 1), (3, 4), (5, 1), (15, 4), (30, 16), (7, 40)])
def test_replicates_at_once_are_bit_for_bit_those_of_one_call_a_replicate(statistic, shape) -> None:
    """The mean, median and IQM are reduced over all replicates at once; the draws, the numbers and the
    generator's state after must be those of the call-per-replicate loop (every other statistic's)."""
    scores = np.random.default_rng(sum(shape)).normal(size=shape) * 10 ** np.arange(shape[1])
    loop_rng, fast_rng = np.random.default_rng(3), np.random.default_rng(3)
    one_by_one = np.array(
        [statistic(scores[loop_rng.integers(0, shape[0], size=shape[0])]) for _ in range(1000)], dtype=float
    )
    at_once = bootstrap_replicates((scores,), statistic, 1000, fast_rng)
    assert np.array_equal(at_once, one_by_one)
    assert loop_rng.bit_generator.state == fast_rng.bit_generator.state  # a shared rng draws on alike


def test_replicates_at_once_are_drawn_in_chunks_like_one_draw(monkeypatch) -> None:
    from omniq.study.analysis import statistics

    scores = np.random.default_rng(0).normal(size=(6, 3))
    whole = bootstrap_replicates((scores,), iqm, 500, 1)
    monkeypatch.setattr(statistics, "_ROWWISE_ENTRIES", 7 * scores.size)  # 72 chunks, the last short
    assert np.array_equal(bootstrap_replicates((scores,), iqm, 500, 1), whole)
