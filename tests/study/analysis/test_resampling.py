"""The two-way bootstrap (policies and sets) and Holm's correction, on arrays whose
answers are known by hand."""

import numpy as np
import pytest

from omniq.study.analysis.resampling import (
    difference_of_means,
    holm,
    one_way_sets_interval,
    ratio_of_means,
    two_way_draws,
    two_way_interval,
)


def test_holm_by_hand() -> None:
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 -> 0.02, 0.03, 0.06, max(0.06, 0.04)
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5]) == [0.5]
    assert holm([0.6, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1


def test_sets_are_resampled_and_shared_by_both_methods() -> None:
    # identical policies (no spread over rows), very different sets: only the sets make an interval
    sets = np.array([[0.2, 0.4, 0.6, 0.8]] * 5)
    alone = one_way_sets_interval(sets, rng=0)
    assert alone.point == pytest.approx(0.5) and alone.low < 0.4 and alone.high > 0.6
    # a method better by 0.1 on every set: the shared draw of sets leaves no doubt about the difference
    better = two_way_interval(sets + 0.1, sets, difference_of_means, rng=0)
    assert (better.point, better.low, better.high) == pytest.approx((0.1, 0.1, 0.1))
    ratio = two_way_interval(sets * 2, sets, ratio_of_means, rng=0)
    assert (ratio.low, ratio.high) == pytest.approx((2.0, 2.0))


def test_the_same_seed_gives_the_same_draws_and_shapes_are_checked() -> None:
    rng = np.random.default_rng(3)
    x, y = rng.uniform(size=(6, 16)), rng.uniform(size=(5, 16))
    np.testing.assert_array_equal(
        two_way_draws(x, y, difference_of_means, rng=9), two_way_draws(x, y, difference_of_means, rng=9)
    )
    with pytest.raises(ValueError, match="same sets"):
        two_way_draws(x, y[:, :4], difference_of_means, rng=0)
    with pytest.raises(ValueError, match="finite"):
        two_way_draws(x * np.nan, y, difference_of_means, rng=0)
