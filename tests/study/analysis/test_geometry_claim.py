"""The geometric "smoother paths" claim (omniq.study.analysis.geometry): per-seed means over the sets
less the oracle's, decided by TOST within a share of conventional's excess."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omniq.study.analysis.geometry import over_floor, paths_claim
from omniq.study.base.records import JobRecord


def _with_curvature(record: JobRecord, values: list[float]) -> JobRecord:
    sets = [replace(s, paths=replace(s.paths, curvature_per_m=v)) for s, v in zip(record.sets, values)]
    return replace(record, sets=sets)


def test_the_oracle_is_the_floor_and_tost_decides(synthetic_study) -> None:
    oracle = _with_curvature(synthetic_study.oracle, [1.0, 1.0])
    template = synthetic_study.by_variant()["conventional"][0]
    rng = np.random.default_rng(0)
    conventional = [_with_curvature(template, [3.0 + e, 3.0 - e]) for e in rng.normal(0, 0.05, 15)]
    same = [_with_curvature(template, [3.0 + e, 3.0 + e]) for e in rng.normal(0, 0.02, 15)]
    smoother = [_with_curvature(template, [2.0, 2.0 + e]) for e in rng.normal(0, 0.02, 15)]
    np.testing.assert_allclose(
        over_floor(conventional, oracle, "curvature_per_m"), 2.0
    )  # 3 less the oracle's 1
    equal = paths_claim(same, conventional, oracle, "curvature_per_m")
    assert equal.margin == pytest.approx(0.3, rel=0.01) and equal.verdict == "equivalent"  # 0.15 x 2
    assert paths_claim(smoother, conventional, oracle, "curvature_per_m").verdict == "smaller"
    with pytest.raises(ValueError):
        over_floor(conventional, oracle, "rms_jerk")


def test_a_sweep_cell_decides_the_claim_per_measure_holm_corrected(synthetic_study, monkeypatch) -> None:
    from omniq.study.analysis import calibration
    from omniq.study.analysis.sweep import cell_summary, holm_verdicts

    # the claim's verdicts are under test, not how well the cell's percentile bootstraps are calibrated
    monkeypatch.setattr(calibration, "PERCENTILE_REPLICATES", 100)

    oracle = _with_curvature(synthetic_study.oracle, [1.0, 1.0])
    template = synthetic_study.by_variant()["conventional"][0]
    rng = np.random.default_rng(1)
    conventional = [_with_curvature(template, [3.0 + e, 3.0 - e]) for e in rng.normal(0, 0.05, 15)]
    smoother = [_with_curvature(template, [2.0, 2.0 + e]) for e in rng.normal(0, 0.02, 15)]
    cell = cell_summary(
        "ramp=lag",
        {"ramp": "lag"},
        {"ramp": "lag"},
        {"conventional": conventional, "fuzzy": smoother},
        oracle,
        [],
    )
    claims = cell.to_dict()["paths"]
    assert claims["curvature_per_m"]["verdict_holm"] == "smaller"  # 1 over the floor against 2
    assert claims["curvature_per_m"]["claim"] == "holds"
    assert claims["curvature_per_m"]["p_difference_holm"] < 0.05 <= claims["curvature_per_m"]["p_holm"]
    # without fuzzy runs (or without logs: no measured seeds) a cell has no claim
    alone = cell_summary("nominal", {}, {}, {"conventional": conventional}, oracle, [])
    assert alone.to_dict()["paths"] == {}
    # Holm: a TOST p just under alpha alone is not under it in a family of two equal ones
    same = [_with_curvature(template, [3.0 + e, 3.0 + e]) for e in rng.normal(0, 0.02, 15)]
    claim = cell_summary("x", {}, {}, {"conventional": conventional, "fuzzy": same}, oracle, []).paths
    first = next(iter(claim.values()))
    assert holm_verdicts([first])[0]["verdict_holm"] == "equivalent"
    pair = holm_verdicts([first, first])
    assert pair[0]["p_holm"] == pytest.approx(min(1.0, 2 * first.p_value))


def test_the_smallest_decidable_difference_is_the_power_bound() -> None:
    from scipy import stats

    from omniq.study.analysis.equivalence import tost

    a, b = [1.0, 1.2, 0.8, 1.1, 0.9], [2.0, 2.3, 1.7, 2.1, 1.9]
    claim = tost(a, b, 0.1)
    va, vb = np.var(a, ddof=1) / 5, np.var(b, ddof=1) / 5
    se, df = (va + vb) ** 0.5, (va + vb) ** 2 / (va**2 / 4 + vb**2 / 4)
    assert claim.se == pytest.approx(se) and claim.df == pytest.approx(df)
    assert claim.mde == pytest.approx((stats.t.ppf(0.975, claim.df) + stats.t.ppf(0.8, claim.df)) * se)
    assert claim.to_dict()["mde"] == claim.mde and claim.mde > 2.8 * se  # t quantiles exceed z's
