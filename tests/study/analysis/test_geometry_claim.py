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
