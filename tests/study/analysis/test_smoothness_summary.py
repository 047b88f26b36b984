"""The smoothness summary on synthetic records (tests/study/conftest.py): means per (seed, set) with
undefined values left out, whole-policy intervals, the difference to conventional, the path shape."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from scipy import stats

from omniq.study.analysis.smoothness import path_shape, smoothness_difference, smoothness_summary
from omniq.study.analysis.statistics import Interval


def test_an_undefined_value_leaves_the_mean_of_the_others(synthetic_study) -> None:
    conventional = smoothness_summary(synthetic_study.by_variant()["conventional"])
    # per metre: 1/2, 2/4 (seed 0), undefined (seed 1 never moved on Test1), 1/1: mean 2/3, not 2/4
    assert conventional["corners_per_m"].point == round(2 / 3, 4)
    assert conventional["midleg_corners_per_m"].point == round((0.0 + 0.25 + 1.0) / 3, 4)
    assert conventional["command_changes_per_step"] == Interval(0.2, 0.2, 0.2)
    # the leg rates over the reached legs: 2 units of command variation per run over 2, 4, (0), 1 m
    assert conventional["command_variation_per_m"].point == round((1.0 + 0.5 + 2.0) / 3, 4)
    # ... and over 15, 30, 20 and 40 x 6/7 s of reached legs (seed 1 missed a leg of Test2)
    assert conventional["command_variation_per_s"].point == round(
        (2 / 15 + 2 / 30 + 2 / 20 + 2 / (40 * 6 / 7)) / 4, 4
    )
    assert conventional["heading_change_rad_per_m"].point == 0.5 and conventional["rms_jerk"].point == 3.0
    # the per-run counts have left the study's summary (they stay in omniq smoothness)
    assert not {"back_and_forth", "reversals", "turn_in_place_s"} & set(conventional)


def test_missed_legs_are_summarised_apart(synthetic_study) -> None:
    from omniq.study.analysis.smoothness import missed_legs_summary

    conventional = missed_legs_summary(synthetic_study.by_variant()["conventional"])
    # one missed leg in all (seed 1, Test2): 40 / 7 s, no path, so only the per-second rate is defined
    assert conventional["command_variation_per_s"].point == 0.0
    assert conventional["command_variation_per_m"] is None and conventional["rms_jerk"] is None
    fuzzy = missed_legs_summary(synthetic_study.by_variant()["fuzzy"])
    assert all(v is None for v in fuzzy.values())  # fuzzy missed nothing


def test_the_difference_is_taken_between_the_means_of_defined_values(synthetic_study) -> None:
    runs = synthetic_study.by_variant()
    fuzzy = smoothness_summary(runs["fuzzy"])
    assert fuzzy["corners_per_m"].point == round((0 + 0.25 + 0.5 + 0) / 4, 4)
    difference = smoothness_difference(runs["fuzzy"], runs["conventional"])
    # per seed: fuzzy (0 + 0.25) / 2, (0.5 + 0) / 2; conventional (1/2 + 2/4) / 2, 1/1 (Test1 undefined)
    assert difference["corners_per_m"].point == round(0.1875 - 0.75, 4)
    assert difference["command_changes_per_step"] == Interval(0.0, 0.0, 0.0)
    interval = difference["corners_per_m"]
    v_x, v_y = 0.0078125 / 2, 0.125 / 2  # the per-seed variances over 2 seeds each
    df = (v_x + v_y) ** 2 / (v_x**2 + v_y**2)  # Welch-Satterthwaite, 1 degree of freedom a side
    half = stats.t.ppf(0.975, df) * math.sqrt(v_x + v_y)
    assert interval.high - interval.point == pytest.approx(half, abs=2e-4)


def test_a_measure_undefined_for_every_run_is_none(synthetic_study) -> None:
    still = [
        replace(run, sets=[replace(s, paths=replace(s.paths, path_length_m=0.0)) for s in run.sets])
        for run in synthetic_study.by_variant()["fuzzy"]
    ]
    summary = smoothness_summary(still)
    assert summary["corners_per_m"] is None and summary["midleg_corners_per_m"] is None
    assert summary["command_changes_per_step"].point == 0.2  # defined without moving
    assert smoothness_difference(still, synthetic_study.by_variant()["conventional"])["corners_per_m"] is None


def test_holm_corrects_the_family_of_one_comparison(synthetic_study) -> None:
    from omniq.study.analysis import inference as inf
    from omniq.study.analysis.smoothness import (
        MEASURES,
        _matrix,
        smoothness_family,
        smoothness_holm,
        smoothness_p_values,
    )

    runs = synthetic_study.by_variant()
    p_values = smoothness_p_values(runs["fuzzy"], runs["conventional"])
    holm = smoothness_holm(p_values)
    assert set(holm) == set(p_values) == {m.key for m in MEASURES}
    corners = next(m for m in MEASURES if m.key == "corners_per_m")
    x, y = _matrix(runs["fuzzy"], corners), _matrix(runs["conventional"], corners)
    raw = inf.p_value(x, y)  # the permutation test on the per-seed means
    assert p_values["corners_per_m"] == raw
    defined = [p for p in holm.values() if p is not None]
    family = smoothness_family(runs["fuzzy"], runs["conventional"], p_values)
    n_x, n_y = len(runs["fuzzy"]), len(runs["conventional"])
    assert family.size == len(defined) and family.smallest_p_value == pytest.approx(
        2 / math.comb(n_x + n_y, n_x), abs=1e-6
    )
    assert family.decidable == (family.size * family.smallest_p_value <= 0.05)
    assert holm["corners_per_m"] >= raw and all(0.0 <= p <= 1.0 for p in defined)
    assert holm["corners_per_m"] <= min(1.0, len(defined) * raw) + 1e-4


def test_runs_without_paths_have_no_summary(synthetic_study) -> None:
    runs = synthetic_study.by_variant()["fuzzy"]
    unlogged = [replace(runs[0], sets=[replace(s, paths=None) for s in runs[0].sets]), runs[1]]
    assert smoothness_summary(unlogged) == {} and path_shape(unlogged) == {}
    assert smoothness_difference(runs, unlogged) == {}


def test_path_shape_is_the_mean_of_the_defined_values(synthetic_study) -> None:
    shape = path_shape(synthetic_study.by_variant()["conventional"])
    assert shape == pytest.approx(
        {"path_ratio": 1.2, "heading_change_rad_per_m": 0.5, "yaw_change_rad": 2.0, "rms_jerk": 3.0}
    )
