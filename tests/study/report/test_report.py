"""report.md and the formatting it shares with sweep.md, on the synthetic records of
tests/study/conftest.py (numbers computed by hand there)."""

from __future__ import annotations

import pytest

from omniq.study.analysis.results import interval_side
from omniq.study.analysis.statistics import Interval
from omniq.study.report.formatting import format_interval
from omniq.study.report.smoothness import verdict
from omniq.study.report.study import write_report


def test_interval_text() -> None:
    interval = Interval(0.1, -0.2, 0.3)
    assert format_interval(interval) == "0.10 [-0.20, 0.30]"
    assert format_interval(interval, 3, signed=True) == "+0.100 [-0.200, +0.300]"
    assert format_interval(None) == "-" and format_interval(Interval(float("nan"), 0.0, 1.0)) == "undefined"


@pytest.mark.parametrize(
    "interval, expected",
    [((0.7, 0.8), "below"), ((1.1, 1.3), "above"), ((0.9, 1.1), "undecided"), ((0.8, 1.0), "undecided")],
)
def test_side_of_the_reference(interval, expected) -> None:
    low, high = interval
    assert interval_side(Interval((low + high) / 2, low, high), 1.0) == expected


def test_smoothness_verdicts() -> None:
    assert verdict(Interval(-1.0, -2.0, -0.5), 5) == "lower for fuzzy: supports the claim"
    assert verdict(Interval(1.0, 0.5, 2.0), 5) == "higher for fuzzy: against the claim"
    assert verdict(Interval(1.0, 0.5, 2.0), 4) == "fewer than 5 policies per method, so no verdict"
    assert verdict(None, 5) == "undefined for every run"


def test_report_shows_the_analysis(synthetic_study, synthetic_analysis, tmp_path) -> None:
    analysis = synthetic_analysis
    text = write_report(synthetic_study, analysis, tmp_path, ["learning_curves.png"]).read_text()
    assert text.startswith("# omniq: the paper's study on physics")
    assert "Seeds per method: conventional 2, fuzzy 2; test sets Test1, Test2" in text
    fuzzy = analysis.versus_conventional["fuzzy"]
    # 2 seeds: points and "n < 5", no intervals and no verdicts
    assert f"| fuzzy | 16 | {analysis.variants['fuzzy'].scores.normalised_iqm.point:.3f} (n < 5) | " in text
    assert (
        f"ratio fuzzy/conventional of the normalised IQM {fuzzy.ratio_normalised_iqm.point:.3f} (n < 5)"
        in text
    )
    assert f"- SCT of fuzzy over conventional: {fuzzy.sct_ratio.point:.3f} (n < 5): too few seeds" in text
    sct = analysis.variants["conventional"].scores.sct.point
    assert f"| conventional | 2 | {sct:.3f} (n < 5) |" in text  # the headline table
    assert f"ours {20 / 26.25:.3f}, the paper's 0.840" in text
    assert "Are 2 seeds enough?" in text
    assert "| 27/28 |" in text  # conventional's reached legs
    assert (
        f"| conventional | 16 | 20 (20-21) | 1/2 | {sct:.3f} (n < 5) | 25.0 (n < 5) |" in text
    )  # the grids table
    assert "| conventional | 17.5 ± 2.5 (15.0-20.0) | 35.0 ± 5.0 (30.0-40.0) | 1 |" in text
    assert (
        '"smoother paths", corners (per metre; threshold-based): fuzzy 0.188 (n < 5)' in text
    )  # defined values
    assert "command variation (per metre, reached legs)" in text and "threshold-free" in text
    assert "| conventional | 1.20 | 0.50 | 2.0 | 3.00 |" in text  # path shape
    assert "![learning_curves](learning_curves.png)" in text
