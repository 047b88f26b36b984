"""Scores normalised by the oracle and their whole-policy intervals, on the synthetic records of
tests/study/conftest.py (numbers computed by hand there)."""

from __future__ import annotations

import numpy as np
import pytest

from omniq.study.analysis.scores import comparison, method_scores, normalised_scores
from omniq.study.analysis.statistics import Interval


def test_a_run_is_scored_by_the_oracles_time_on_the_same_set(synthetic_study) -> None:
    runs = synthetic_study.by_variant()
    np.testing.assert_allclose(
        normalised_scores(runs["conventional"], synthetic_study.oracle), [[1.5, 1.5], [2, 2]]
    )
    np.testing.assert_allclose(
        normalised_scores(runs["fuzzy"], synthetic_study.oracle), [[1.2, 1.3], [1.4, 1.4]]
    )


def test_method_scores_with_their_whole_policy_intervals(synthetic_study) -> None:
    scores = method_scores(synthetic_study.by_variant()["conventional"], synthetic_study.oracle)
    # resampling two whole policies gives seed 0 twice (IQM 1.5), seed 1 twice (2.0) or both (1.75)
    assert scores.normalised_iqm == Interval(1.75, 1.5, 2.0)
    assert scores.complete_runs.point == 0.75  # seed 1 missed a target on Test2
    assert scores.targets_reached.point == round((3 + 6 / 7) / 4, 4)


def test_comparison_against_conventional(synthetic_study) -> None:
    runs = synthetic_study.by_variant()
    result = comparison(runs["fuzzy"], runs["conventional"], synthetic_study.oracle)
    assert result.ratio_normalised_iqm.point == round(1.35 / 1.75, 4)
    assert result.p_better == Interval(1.0, 1.0, 1.0)  # every fuzzy run is faster
    assert result.ratio_of_means == round(20.0 / 26.25, 4)  # raw seconds, as the paper compares
    assert result.five_seed_ratio_of_means is None  # needs more than 5 seeds per method
    low, high = result.ratio_normalised_iqm.low, result.ratio_normalised_iqm.high
    # fuzzy's resampled IQM is 1.25 (seed 0 twice), 1.35 or 1.4; conventional's 1.5, 1.75 or 2.0. The
    # extreme ratios each have probability 1/4 x 1/4 > 2.5 %, so they are the interval's ends.
    assert low == pytest.approx(1.25 / 2.0) and high == pytest.approx(1.4 / 1.5, abs=1e-4)
