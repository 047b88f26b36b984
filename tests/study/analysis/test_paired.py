"""One set of tables under two execution rules, paired by seed (`omniq.study.analysis.paired`): the
sign-flip test and the paired interval on per-seed data built with a known ratio, their size and
coverage measured at n (`calibration.calibrate_paired`), and the study's `execution` entries and
report lines from records whose per-seed SCT ratio is known."""

from __future__ import annotations

import json
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import job, oracle  # tests/study/conftest.py, on sys.path as pytest loads it
from omniq.files import strict_json
from omniq.study.analysis import paired
from omniq.study.analysis.calibration import calibrate_paired, paired_inference
from omniq.study.analysis.summary import execution_pairs
from omniq.study.base.records import JobRecord, StudyRecord
from omniq.study.report.execution import paired_lines


def _per_seed(seeds: int, rng: int = 0) -> np.ndarray:
    """(seeds, 4 sets) SCT of a method whose seeds differ a lot (the pairing takes that out)."""
    gen = np.random.default_rng(rng)
    return np.clip(gen.uniform(0.3, 0.7, (seeds, 1)) + gen.normal(0, 0.03, (seeds, 4)), 0.05, 1.0)


def test_a_known_ratio_is_recovered_and_the_exact_test_reaches_its_floor() -> None:
    base = _per_seed(8)
    d, left_out = paired.log_ratios(1.2 * base, base)  # every seed exactly 1.2 times
    assert left_out == 0 and d == pytest.approx(np.full(8, np.log(1.2)))
    assert paired.ratio_interval(d) == paired.Interval(1.2, 1.2, 1.2)
    assert paired.p_value(d) == round(2 / 2**8, 4) == round(paired.smallest_p_value(8), 4)
    noise = np.random.default_rng(1).normal(0.0, 0.05, (8, 1))
    d, _ = paired.log_ratios(1.2 * base * np.exp(noise), base)
    ratio = paired.ratio_interval(d)
    assert ratio.low < 1.2 < ratio.high and ratio.low > 1.1  # the seed-to-seed spread is paired away
    assert paired.p_value(d) == round(2 / 256, 4)
    swapped, _ = paired.log_ratios(base * np.exp(noise), base)  # no effect: only noise
    assert paired.ratio_interval(swapped).low < 1.0 < paired.ratio_interval(swapped).high
    assert paired.p_value(swapped) > 0.2


def test_pairs_without_a_positive_mean_are_left_out_and_the_exact_limit_is_12_pairs() -> None:
    base = _per_seed(4)
    x = base.copy()
    x[2] = 0.0  # a seed whose policy failed every target under one rule
    d, left_out = paired.log_ratios(x, base)
    assert d.size == 3 and left_out == 1
    assert paired.exact(12) and not paired.exact(13)
    assert "exact, 4096 sign patterns" in paired.test_name(12) and "Monte Carlo" in paired.test_name(13)
    assert paired.p_value(d[:1]) is None and paired.ratio_interval(d[:0]) is None
    with pytest.raises(ValueError, match="same seeds"):
        paired.log_ratios(base, base[:3])


def test_the_paired_procedure_holds_its_level_and_coverage_at_8_12_and_30_pairs() -> None:
    d = np.random.default_rng(2).normal(0.15, 0.1, 40)
    for n in (8, 12, 30):
        size, coverage = calibrate_paired(d, n, replicates=2000)
        assert size <= 0.06 and coverage >= 0.93, (n, size, coverage)
    with pytest.raises(ValueError, match="2 pairs"):
        calibrate_paired(d[:1], 5)


def test_the_inference_says_why_it_has_no_size_or_effect() -> None:
    d = np.random.default_rng(3).normal(0.1, 0.1, 12)
    twelve = paired_inference(d)
    assert "exact, 4096" in twelve.procedure and "paired t" in twelve.procedure and twelve.reason is None
    assert twelve.size_at_n <= 0.06 and twelve.coverage_at_n >= 0.9 and twelve.mde_ratio > 1.0
    five = paired_inference(d[:5])
    assert five.mde_ratio is None and "cannot go below p = 0.0625" in five.reason
    assert five.size_at_n == 0.0  # 5 pairs: the exact test never reaches 5 %
    two = paired_inference(d[:2])
    assert (two.procedure, two.size_at_n, two.mde_ratio) == (None, None, None) and "2 pair(s)" in two.reason


def _scaled(run: JobRecord, variant: str, factor: float) -> JobRecord:
    sets = [replace(s, per_target_sct=tuple(v * factor for v in s.per_target_sct)) for s in run.sets]
    return replace(run, variant=variant, sets=sets)


def test_the_study_pairs_each_evaluation_only_variant_with_its_tables_by_seed() -> None:
    """conventional-exec-blend scores exactly 1.25 times conventional seed by seed; the entry, its JSON
    and the report's paired table say so."""
    base = [replace(job("conventional", s % 2), seed=s) for s in range(6)]
    runs = base + [
        _scaled(r, "conventional-exec-blend", 1.25) for r in base[::-1]
    ]  # order is not the pairing
    variants = [
        {"name": "conventional", "learned_by": None},
        {"name": "conventional-exec-blend", "learned_by": "conventional"},
    ]
    study = StudyRecord(
        {"variants": variants}, 1.0, runs, oracle(), ["conventional", "conventional-exec-blend"]
    )
    pairs = execution_pairs(study)
    entry = pairs["conventional-exec-blend"]
    assert (entry.tables, entry.pairs, entry.left_out) == ("conventional", 6, 0)
    assert entry.sct_ratio == paired.Interval(1.25, 1.25, 1.25)
    assert entry.sct_p_value == round(2 / 64, 4) and "exact, 64 sign patterns" in entry.inference.procedure
    data = json.loads(strict_json(entry.to_dict()))
    keys = {"tables", "pairs", "left_out", "sct_ratio", "sct_p_value", "procedure", "size_at_n"}
    assert keys <= set(data) and {"coverage_at_n", "mde_ratio", "reason"} <= set(data)

    lines = paired_lines(SimpleNamespace(execution=pairs))  # the one field of an Analysis it reads
    assert any(
        line.startswith("| conventional | conventional-exec-blend over conventional | 6 | 1.250")
        for line in lines
    )
    assert execution_pairs(replace(study, config={})) == {}  # no learned_by: nothing paired
