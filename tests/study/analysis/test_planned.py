"""A plan's contrasts (omniq.study.analysis.planned): the exact permutation p reaches 2 / C(2n, n),
the confirmatory family is Holm-corrected apart from the exploratory contrasts, which say so."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from omniq.study.analysis.planned import compare, contrasts_markdown, log_auc, planned_contrasts, seed_score
from omniq.task.checkpoints import CurvePoint


def test_the_smallest_exact_p_at_five_a_side_is_two_in_252() -> None:
    difference, low, high, p = compare([1, 2, 3, 4, 5], [6, 7, 8, 9, 10])
    assert p == pytest.approx(2 / math.comb(10, 5)) and difference == -5.0 and low < -5 < high < 0
    assert 6 * p < 0.05 < 7 * p  # the plan's family of 6 can reach significance at n = 5
    assert compare([1, 2, 3], [1, 2, 3])[3] == pytest.approx(1.0)


def test_the_auc_is_a_mean_score_on_log_steps() -> None:
    assert log_auc([500, 5000, 50000], [0.4, 0.4, 0.4]) == pytest.approx(0.4)
    assert log_auc([100, 1000, 10000], [0.0, 1.0, 1.0]) == pytest.approx(0.75)


def test_confirmatory_and_exploratory_contrasts(synthetic_study) -> None:
    runs = synthetic_study.by_variant()
    curve = [CurvePoint(500, 250.0, 1, 0.2, 0.5), CurvePoint(1000, 500.0, 2, 0.5, 0.95)]
    with_curve = replace(runs["fuzzy"][0], training=replace(runs["fuzzy"][0].training, curve=curve))
    assert seed_score(with_curve, "steps_to_success_0.9") == 1000.0
    assert seed_score(with_curve, "auc") == pytest.approx(0.35)  # (0.2 + 0.5) / 2 over one log step
    family = [
        ("C1", "fuzzy", "conventional", "final_test_sct"),
        ("C2", "fuzzy", "conventional", "command_variation_per_m"),
    ]
    exploratory = [("E1", "conventional", "fuzzy", "final_test_sct"), ("E2", "nope", "fuzzy", "auc")]
    found = planned_contrasts(synthetic_study, family, exploratory)  # E2 has no seeds: left out
    assert [c.confirmatory for c in found] == [True, True, False]
    c1 = found[0]
    fuzzy = np.mean([seed_score(r, "final_test_sct") for r in runs["fuzzy"]])
    conventional = np.mean([seed_score(r, "final_test_sct") for r in runs["conventional"]])
    assert c1.difference == pytest.approx(fuzzy - conventional)
    assert c1.p_holm >= c1.p_value and found[2].p_holm is None
    text = contrasts_markdown(found, "ab" * 32)
    assert "Confirmatory" in text and "Exploratory" in text and text.count("exploratory |") == 1
    with pytest.raises(ValueError):
        seed_score(runs["fuzzy"][0], "rms_jerk")


def test_a_seed_that_never_reaches_success_scores_the_budget_and_counts_as_not_reached(
    synthetic_study,
) -> None:
    from omniq.study.analysis.planned import REACHED

    run = synthetic_study.by_variant()["fuzzy"][0]
    late = [CurvePoint(500, 250.0, 1, 0.2, 0.5), CurvePoint(100_000, 5e4, 2, 0.5, 0.9)]  # at the last one
    never = [CurvePoint(500, 250.0, 1, 0.2, 0.5), CurvePoint(100_000, 5e4, 2, 0.5, 0.89)]
    scored = {}
    for name, curve in (("late", late), ("never", never)):
        seed = replace(run, training=replace(run.training, curve=curve))
        scored[name] = (seed_score(seed, "steps_to_success_0.9"), seed_score(seed, REACHED))
    assert scored == {"late": (100_000.0, 1.0), "never": (100_000.0, 0.0)}  # same steps, told apart


def test_dips_count_checkpoints_far_below_the_running_best() -> None:
    from omniq.study.analysis.planned import dips

    assert dips([0.1, 0.5, 0.2, 0.6, 0.45, 0.35]) == 2  # 0.2 (best 0.5) and 0.35 (best 0.6); 0.45 is not
    assert dips([0.9]) == 0 and dips([0.2, 0.4, 0.6]) == 0


def test_the_late_score_and_dips_of_a_seed(synthetic_study) -> None:
    run = synthetic_study.by_variant()["fuzzy"][0]
    scores = [0.1, 0.6, 0.2, 0.5, 0.7, 0.3, 0.8, 0.9]  # 8 checkpoints: the late quarter is the last 2
    curve = [CurvePoint(500 * 2**k, 0.0, k, s, 0.5) for k, s in enumerate(scores)]
    run = replace(run, training=replace(run.training, curve=curve))
    assert seed_score(run, "late_score") == pytest.approx(0.85)
    assert seed_score(run, "dips") == 2.0  # 0.2 after 0.6, 0.3 after 0.7


def test_a_confirmatory_contrast_carries_its_measured_size_and_coverage(synthetic_study) -> None:
    found = planned_contrasts(synthetic_study, [("C1", "fuzzy", "conventional", "final_test_sct")])
    c1 = found[0].to_dict()
    assert 0 <= c1["size_at_n"] <= 1 and 0 <= c1["coverage_at_n"] <= 1 and c1["kind"] == "confirmatory"
    assert c1["interval"] == {"point": c1["difference"], "low": c1["low"], "high": c1["high"]}
    assert c1["verdict"] == "not decided"  # 2 seeds a side: no p below 1/3
    from omniq.study.analysis.planned import Contrast

    assert Contrast.from_dict(c1) == found[0]
    assert replace(found[0], p_holm=0.01, difference=-1.0).verdict == "decided lower"


def test_the_smallest_decidable_difference_has_the_power_it_claims() -> None:
    """Five seeds a side, unit spread: a true difference of the MDE is decided in 80 % of studies, by the
    Welch t test and (within a few points) by the exact permutation test the plan decides with, alone
    and at the family's strictest Holm step; the textbook (t + t) x se would fall short there."""
    from itertools import combinations

    from scipy import stats

    from omniq.study.analysis.inference import Spread, attainable_alpha, simulated_detectable_difference

    unit = Spread(0.0, 1.0, 5)
    splits = np.array([[i in c for i in range(10)] for c in combinations(range(10), 5)])
    rng = np.random.default_rng(0)
    for alpha in (0.05, 0.05 / 4, 0.05 / 6):
        mde = simulated_detectable_difference(unit, unit, alpha)
        textbook = (stats.t.ppf(1 - alpha / 2, 8) + stats.t.ppf(0.8, 8)) * math.sqrt(2 / 5)
        assert mde > textbook
        a, b = rng.normal(mde, 1.0, (4000, 5)), rng.normal(0.0, 1.0, (4000, 5))  # fresh studies
        level = attainable_alpha(5, 5, alpha)  # what the exact test effectively tests at
        welch = np.mean(stats.ttest_ind(a, b, axis=1, equal_var=False).pvalue < level)
        assert 0.77 <= welch <= 0.83
        pooled = np.concatenate([a, b], axis=1)[:2000]
        means = (pooled @ splits.T - pooled @ (~splits).T) / 5  # every split's difference of means
        exact = np.mean(np.abs(means) >= np.abs(means[:, :1]) - 1e-12, axis=1)  # split 0 is the data's
        assert 0.74 <= np.mean(exact < alpha) <= 0.86
    assert simulated_detectable_difference(unit, unit, 0.05 / 6) > simulated_detectable_difference(unit, unit)
    assert simulated_detectable_difference(Spread(0.0, 1.0, 3), Spread(0.0, 1.0, 3), 0.05) is None  # p >= 0.1
    assert simulated_detectable_difference(Spread(0.0, 0.0, 5), Spread(1.0, 0.0, 5)) is None  # no spread


def test_the_exact_test_s_attainable_level_is_its_largest_p_below_alpha() -> None:
    from omniq.study.analysis.inference import attainable_alpha, permutation_p_value

    assert attainable_alpha(5, 5, 0.05) == pytest.approx(12 / 252)  # p steps by 2/252 at 5 a side
    assert attainable_alpha(5, 5, 0.05 / 4) == pytest.approx(2 / 252)  # 4/252 = 0.0159 is not below
    assert attainable_alpha(5, 5, 0.05 / 6) == pytest.approx(2 / 252)
    assert attainable_alpha(3, 7, 0.05 / 3) == 0.0  # 2/120 is 0.05/3: not below it
    assert attainable_alpha(3, 7, 0.05) == pytest.approx(4 / 120)
    x, y = np.array([5.0, 6.0, 7.0]), np.array([0.0, 1.0, 2.0, 1.5, 0.5, 2.5, 0.2])
    assert permutation_p_value(x, y) == pytest.approx(2 / 120)  # the steps are the test's own
    assert attainable_alpha(3, 3, 0.05) == 0.0 and attainable_alpha(10, 10, 0.05) == 0.05


def test_each_contrast_carries_the_smallest_difference_it_could_decide(synthetic_study) -> None:
    from conftest import job, oracle  # tests/study/conftest.py, on sys.path as pytest loads it
    from omniq.study.analysis.inference import Spread, simulated_detectable_difference
    from omniq.study.base.records import StudyRecord

    family = [
        ("C1", "fuzzy", "conventional", "final_test_sct"),
        ("C2", "fuzzy", "conventional", "command_variation_per_m"),
    ]
    exploratory = [("E1", "fuzzy", "conventional", "final_test_sct")]
    c1, _, e1 = planned_contrasts(synthetic_study, family, exploratory)
    assert c1.mde is None and e1.mde is None  # 2 seeds a side: the exact test's smallest p is 1/3
    runs = [replace(job(v, s % 2), seed=s) for v in ("fuzzy", "conventional") for s in range(5)]
    five = StudyRecord({}, 1.0, runs, oracle(), ["fuzzy", "conventional"])
    c1, _, e1 = planned_contrasts(five, family, exploratory)
    scores = [
        np.array([seed_score(r, "final_test_sct") for r in runs if r.variant == v])
        for v in ("fuzzy", "conventional")
    ]
    spreads = [Spread.of(values) for values in scores]
    assert c1.mde == pytest.approx(simulated_detectable_difference(*spreads, 0.05 / 2))
    assert e1.mde == pytest.approx(simulated_detectable_difference(*spreads))
    assert 0 < e1.mde < c1.mde and c1.to_dict()["mde"] == c1.mde
