"""The failure-inclusive scores on synthetic records (tests/study/conftest.py), by hand: SCT, SPL and
success per variant and protocol, the ratio to conventional, speed over reached legs, the generated
sets' two-way intervals, the longer limit's recoveries, and the flag for fewer than 5 seeds."""

from __future__ import annotations

from dataclasses import replace

import pytest

from conftest import set_record  # tests/study/conftest.py, on sys.path as pytest loads it
from omniq.study.analysis.scores import comparison, method_scores
from omniq.study.analysis.target_sets import generated_comparison, generated_scores, long_limit
from omniq.study.report.formatting import format_seeded_interval

# SCT per leg is t* / t = 1 / (elapsed / 7) on a reached leg and 0 on a missed one (conftest)
CONVENTIONAL_SCT = (7 / 15 + 7 / 30 + 7 / 20 + 6 / 7 * 7 / 40) / 4
FUZZY_SCT = (7 / 12 + 7 / 26 + 7 / 14 + 7 / 28) / 4


def test_sct_spl_and_success_count_the_missed_target(synthetic_study) -> None:
    runs = synthetic_study.by_variant()
    scores = method_scores(runs["conventional"], synthetic_study.oracle)
    assert scores.sct.point == pytest.approx(CONVENTIONAL_SCT, abs=1e-4)
    assert scores.success.point == pytest.approx((3 + 6 / 7) / 4, abs=1e-4)
    assert scores.spl.point == pytest.approx(0.9 * (3 + 6 / 7) / 4, abs=1e-4)
    assert scores.sct.low <= scores.sct.point <= scores.sct.high
    assert (scores.legs, scores.reached_legs) == (28, 27)
    # speed apart from failure: the reached legs' time over t*, (15 + 30 + 20 + 40) / 7 / 4 per run
    assert scores.time_over_least.point == pytest.approx(105 / 28, abs=1e-4)
    assert scores.seeds == 2 and not scores.reliable and scores.to_dict()["reliable"] is False


def test_the_ratio_to_conventional_is_of_mean_sct(synthetic_study) -> None:
    runs = synthetic_study.by_variant()
    versus = comparison(runs["fuzzy"], runs["conventional"], synthetic_study.oracle)
    assert versus.sct_ratio.point == pytest.approx(FUZZY_SCT / CONVENTIONAL_SCT, abs=1e-4)
    assert versus.sct_difference.point == pytest.approx(FUZZY_SCT - CONVENTIONAL_SCT, abs=1e-4)
    assert versus.to_dict()["reliable"] is False and "sct_ratio" in versus.to_dict()


def test_records_without_per_leg_scores_have_none(synthetic_study) -> None:
    old = [
        replace(run, sets=[replace(s, per_target_sct=(), per_target_spl=()) for s in run.sets])
        for run in synthetic_study.by_variant()["fuzzy"]
    ]
    scores = method_scores(old, synthetic_study.oracle)
    assert scores.sct is None and scores.success is None and scores.normalised_iqm is not None
    assert comparison(old, old, synthetic_study.oracle).sct_ratio is None


def test_fewer_than_five_seeds_print_n_below_5() -> None:
    from omniq.study.analysis.statistics import Interval

    assert format_seeded_interval(Interval(0.5, 0.4, 0.6), 2) == "0.500 (n < 5)"
    assert format_seeded_interval(Interval(0.5, 0.4, 0.6), 5) == "0.500 [0.400, 0.600]"
    assert format_seeded_interval(Interval(0.5, 0.5, 0.5), 1) == "0.500 (n < 5)"
    assert (
        format_seeded_interval(Interval(0.5, 0.5, 0.5), 0) == "0.500"
    )  # a deterministic reference: the oracle
    assert format_seeded_interval(Interval(float("inf"), 0.0, 1.0), 9) == "undefined"


def with_generated(runs, scale: float):
    """Each run given 4 generated sets, the k-th `scale` x k / 7 of the conftest's legs slower."""
    sets = [set_record(f"G{k}", scale * (7 + k)) for k in range(4)]
    return [replace(run, generated_sets=sets) for run in runs]


def test_generated_sets_resample_sets_and_policies(synthetic_study) -> None:
    runs = synthetic_study.by_variant()
    fast, slow = with_generated(runs["fuzzy"], 1.0), with_generated(runs["conventional"], 2.0)
    scores = generated_scores(fast)
    expected = sum(min(1.0, 7 / (7 + k)) for k in range(4)) / 4
    assert scores.sets == 4 and scores.sct.point == pytest.approx(expected, abs=1e-4)
    assert scores.sct.low < scores.sct.point < scores.sct.high  # the sets differ: an interval of width
    versus = generated_comparison(fast, slow)
    assert versus.sct_ratio.point == pytest.approx(2.0, abs=1e-4)  # twice as fast on every set
    assert generated_scores(runs["fuzzy"]) is None  # no generated sets run


def test_the_longer_limit_counts_the_misses_it_recovers(synthetic_study) -> None:
    runs = synthetic_study.by_variant()["conventional"]
    assert long_limit(runs, None) is None
    assert long_limit(runs, 60.0) == long_limit(runs, 60.0)  # no re-runs: nothing recovered
    nothing = long_limit(runs, 60.0)
    assert (nothing.runs, nothing.misses, nothing.recovered) == (1, 1, 0)
    again = set_record("Test2", 45.0)  # reached all 7 at 60 s
    recovered = [runs[0], replace(runs[1], long_sets=[again])]
    assert long_limit(recovered, 60.0).recovered == 1 and long_limit(recovered, 60.0).new_misses == 0
    diverged = replace(set_record("Test2", 45.0, reached=5), missed=(3, 4))  # target 7 reached, 3 and 4 not
    other = long_limit([runs[0], replace(runs[1], long_sets=[diverged])], 60.0)
    assert (other.misses, other.recovered, other.new_misses) == (1, 1, 2)
