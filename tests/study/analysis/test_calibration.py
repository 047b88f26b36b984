"""The calibration routine (`omniq.study.analysis.calibration`) on shipped per-seed SCT
(tests/study/analysis/data/per_seed_sct.json, whose "about" says where each study's values come
from): the study's permutation test holds its 5 % level and its ratio and difference intervals cover
at least 93 % at 5, 10 and 30 seeds a side."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from omniq.study.analysis import inference as inf
from omniq.study.analysis.calibration import calibrate, ratio_inference

DATA = json.loads((Path(__file__).parent / "data" / "per_seed_sct.json").read_text())["studies"]


CASES = [(study, "empirical") for study in sorted(DATA)]  # the "normal" model: the same, measured apart


@pytest.mark.parametrize("study, model", CASES)
def test_size_and_coverage_hold_at_5_10_and_30_seeds(study: str, model: str) -> None:
    fuzzy, conventional = (np.array(DATA[study][k]) for k in ("fuzzy", "conventional"))
    for n in (5, 10, 30):
        measured = calibrate(fuzzy, conventional, n, model=model)  # 4,000 replicates: size to +- 0.007
        assert measured.size <= 0.06, (study, model, n, measured)
        assert measured.coverage >= 0.93 and measured.difference_coverage >= 0.93, (study, model, n, measured)


def test_a_test_that_rejects_too_often_is_caught() -> None:
    """The calibration measures: a rule that rejects wherever the point ratio is off by 5 % is far
    above 5 % on the same data, and an interval cut to half its width covers far less."""
    fuzzy, conventional = (np.array(DATA["synthetic-30"][k]) for k in ("fuzzy", "conventional"))
    gen = np.random.default_rng(0)
    pooled = np.concatenate([fuzzy, conventional])
    x, y = gen.choice(pooled, (1000, 5)), gen.choice(pooled, (1000, 5))
    naive = np.abs(x.mean(axis=1) / y.mean(axis=1) - 1) > 0.05
    assert naive.mean() > 0.2
    point, low, high = inf.ratio_bounds(gen.choice(fuzzy, (1000, 5)), gen.choice(conventional, (1000, 5)))
    true = fuzzy.mean() / conventional.mean()
    half = (low + (high - low) / 4 <= true) & (true <= high - (high - low) / 4)
    assert half.mean() < 0.85


def test_the_comparison_carries_its_procedure_size_coverage_and_effect_or_why_not() -> None:
    fuzzy, conventional = (np.array(DATA["synthetic-30"][k]) for k in ("fuzzy", "conventional"))
    five = ratio_inference(fuzzy[:5, None], conventional[:5, None])
    assert "exact, 252 relabellings" in five.procedure and "log ratio" in five.procedure
    assert five.size_at_n <= 0.06 and five.coverage_at_n >= 0.93 and five.mde_ratio > 1.0
    assert five.reason is None
    three = ratio_inference(fuzzy[:3, None], conventional[:3, None])
    assert three.mde_ratio is None and "cannot go below p = 0.1" in three.reason
    assert three.size_at_n == 0.0  # an exact test at 3 a side never rejects at 5 %
    two = ratio_inference(fuzzy[:2, None], conventional[:2, None])
    assert (two.procedure, two.size_at_n, two.coverage_at_n, two.mde_ratio) == (None,) * 4
    assert "2 seed(s) a side" in two.reason


def test_a_baseline_that_scored_nothing_leaves_the_ratio_undefined_but_the_test_measured() -> None:
    fuzzy = np.array([0.3988, 0.0, 0.6964, 0.0, 0.3596])  # a quick study's 5 seeds (20 episodes)
    inference = ratio_inference(fuzzy[:, None], np.zeros((5, 1)))
    assert inference.coverage_at_n is None and inference.mde_ratio is None
    assert "mean is 0" in inference.reason and inference.size_at_n <= 0.06
