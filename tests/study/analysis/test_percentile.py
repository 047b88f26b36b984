"""The percentile bootstraps the analysis keeps (`omniq.study.analysis.percentile`) against their
statistics computed by hand on explicitly resampled matrices, and their size and coverage measured at
n (`omniq.study.analysis.calibration.percentile_calibration`): near nominal at 30 seeds, and too
liberal at 5, as the audit of issue 31 found the percentile bootstrap to be."""

from __future__ import annotations

import numpy as np
import pytest

from omniq.study.analysis import calibration
from omniq.study.analysis import percentile as pct
from omniq.study.analysis import statistics as st
from omniq.study.analysis.calibration import measured_percentile, percentile_calibration

GEN = np.random.default_rng(7)
X, Y = GEN.normal(1.2, 0.2, (6, 4)), GEN.normal(1.35, 0.25, (5, 4))
WX, WY = np.array([2, 0, 1, 0, 3, 0]), np.array([0, 1, 1, 3, 0])  # one draw's row counts
SETS = np.array([1, 0, 2, 1])  # and its column counts


def _rows(matrix: np.ndarray, counts: np.ndarray) -> np.ndarray:
    return np.repeat(matrix, counts, axis=0)


def test_the_counted_statistics_equal_the_statistics_of_the_resampled_matrices() -> None:
    assert pct._weighted_iqm(X, WX[None])[0] == pytest.approx(st.iqm(_rows(X, WX)))
    assert pct._weighted_iqm(X, np.ones((1, 6)))[0] == pytest.approx(st.iqm(X))
    improvement = pct._improvement(X, Y, WX[None].astype(float), WY[None].astype(float))[0]
    assert improvement == pytest.approx(st.probability_of_improvement(_rows(X, WX), _rows(Y, WY)))
    mean = pct._two_way_means(X, WX[None].astype(float), SETS[None].astype(float))[0]
    assert mean == pytest.approx(np.repeat(_rows(X, WX), SETS, axis=1).mean())


def test_the_points_are_the_statistics_and_the_intervals_agree_with_the_loop_bootstraps() -> None:
    ratio = pct.interval(pct.ratio_iqm, X, Y)
    assert ratio.point == round(st.iqm(X) / st.iqm(Y), 4)
    loop = st.ratio_ci(X, Y, st.iqm)  # the whole-policy bootstrap drawn row by row
    assert abs(ratio.low - loop.low) < 0.02 and abs(ratio.high - loop.high) < 0.02
    better = pct.interval(pct.p_better, X, Y)
    assert better.point == round(st.probability_of_improvement(X, Y), 4) and better.low < better.point
    two_way = pct.interval(pct.two_way, X, Y)
    assert two_way.point == round(X.mean() / Y.mean(), 4) and two_way.low < two_way.point < two_way.high
    assert pct.interval(pct.two_way_difference, X, Y).point == round(X.mean() - Y.mean(), 4)
    assert pct.interval(pct.ratio_iqm, X, Y, rng=3) == pct.interval(pct.ratio_iqm, X, Y, rng=3)
    with pytest.raises(ValueError, match="finite"):
        pct.interval(pct.ratio_iqm, X * np.nan, Y)


@pytest.mark.parametrize("name", ["ratio_iqm", "p_better", "two_way"])
def test_size_and_coverage_are_near_nominal_at_30_seeds_and_too_liberal_at_5(name: str) -> None:
    """Normal policies on 4 sets (with a set effect shared by both methods where the sets are
    resampled); 300 simulated studies of 300 draws (the analysis measures 1,000 of 500): size within
    about 0.03 of 0.05 at 30 seeds, above it at 5."""
    gen = np.random.default_rng(0)
    sets = gen.normal(0.0, 0.15, (1, 4)) if name == "two_way" else 0.0
    x, y = gen.normal(1.2, 0.2, (30, 4)) + sets, gen.normal(1.3, 0.2, (30, 4)) + sets
    size, coverage = percentile_calibration(name, x, y, 30, replicates=300, reps=300)
    assert size <= 0.085 and coverage >= 0.9, (size, coverage)
    small, _ = percentile_calibration(name, x, y, 5, replicates=300, reps=300)
    assert small > size, (small, size)


def test_an_interval_made_too_narrow_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """The measurement measures: the same bootstrap at 60 % confidence covers far less than 95 %."""
    gen = np.random.default_rng(1)
    x, y = gen.normal(1.2, 0.2, (20, 4)), gen.normal(1.3, 0.2, (20, 4))
    narrow = lambda a, b, reps, g: pct.ratio_iqm(a, b, reps, g, confidence=0.6)  # noqa: E731
    monkeypatch.setitem(calibration.PROCEDURES, "ratio_iqm", narrow)
    _, coverage = percentile_calibration("ratio_iqm", x, y, 20, replicates=300, reps=200)
    assert coverage < 0.75


def test_the_comparison_carries_its_procedure_or_why_it_has_no_size() -> None:
    measured = measured_percentile("p_better", X, Y)
    assert "probability of improvement" in measured.procedure and f"{pct.REPS} draws" in measured.procedure
    assert 0.0 <= measured.size_at_n <= 1.0 and 0.0 <= measured.coverage_at_n <= 1.0
    four = measured_percentile("ratio_iqm", X[:4], Y)
    assert four.size_at_n is None and four.coverage_at_n is None and "4 seed(s) a side" in four.reason
    nothing = measured_percentile("two_way", X, np.zeros((5, 4)))
    assert nothing.coverage_at_n is None and "undefined" in nothing.reason


def test_a_sweep_cell_and_a_study_comparison_carry_them_beside_their_intervals(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The cell's own scores (the one-method bootstraps, seconds of them) are stood in for: only
    what it carries against conventional is looked at."""
    from dataclasses import replace

    from conftest import job, oracle  # tests/study/conftest.py, on sys.path as pytest loads it
    from omniq.study.analysis import sweep
    from omniq.study.analysis.scores import comparison

    monkeypatch.setattr(calibration, "PERCENTILE_REPLICATES", 100)  # what is stored, not how well
    monkeypatch.setattr(
        sweep, "method_scores", lambda runs, oracle: sweep.Scores(*(st.Interval(1, 1, 1),) * 3)
    )
    monkeypatch.setattr(sweep, "smoothness_summary", lambda runs: {})

    def runs(variant: str) -> list:
        return [replace(job(variant, s % 2), seed=s) for s in range(5)]

    fuzzy, conventional = runs("fuzzy"), runs("conventional")
    cell = sweep._cell_scores(fuzzy, oracle(), conventional).to_dict()
    for key in ("ratio_to_conventional_calibration", "p_better_calibration"):
        assert cell[key]["size_at_n"] is not None and "percentile bootstrap" in cell[key]["procedure"]
    data = comparison(fuzzy, conventional, oracle()).to_dict()
    assert data["ratio_normalised_iqm_calibration"]["coverage_at_n"] is not None
    assert data["p_better_calibration"]["procedure"].endswith(f"({pct.REPS} draws)")
