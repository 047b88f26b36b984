"""report.md's and report.html's line on which part of the fuzzy method moves SCT."""

from types import SimpleNamespace

import pytest

from omniq.study.analysis.statistics import Interval
from omniq.study.report.execution import source_of_gain

ABOVE, LEVEL, BELOW = Interval(1.22, 1.12, 1.33), Interval(0.99, 0.90, 1.09), Interval(0.8, 0.7, 0.9)


def _analysis(blended: Interval, crisp: Interval, seeds: int = 30) -> SimpleNamespace:
    versus = {
        "conventional-exec-blend": SimpleNamespace(sct_ratio=blended, seeds=seeds),
        "fuzzy-exec-crisp": SimpleNamespace(sct_ratio=crisp, seeds=seeds),
    }
    return SimpleNamespace(versus_conventional=versus)


@pytest.mark.parametrize(
    ("blended", "crisp", "says"),
    [
        (ABOVE, LEVEL, "the gain comes with the blended execution, not the learning rule"),
        (LEVEL, ABOVE, "the gain comes with the learning rule, not the blended execution"),
        (ABOVE, ABOVE, "both parts gain on their own"),
        (ABOVE, BELOW, "the learning rule alone loses"),
        (LEVEL, LEVEL, "neither part alone is decided to gain"),
        (BELOW, LEVEL, "neither part alone is decided to gain"),
    ],
)
def test_the_line_reads_the_two_one_part_verdicts(blended: Interval, crisp: Interval, says: str) -> None:
    [line] = source_of_gain(_analysis(blended, crisp))
    assert line.endswith(says + ".")
    assert f"blend score {blended.point:.3f} [{blended.low:.3f}, {blended.high:.3f}] times" in line
    assert f"crisply {crisp.point:.3f} [{crisp.low:.3f}, {crisp.high:.3f}]:" in line


def test_no_line_without_both_variants_or_under_five_seeds() -> None:
    assert source_of_gain(_analysis(ABOVE, LEVEL, seeds=4)) == []
    analysis = _analysis(ABOVE, LEVEL)
    del analysis.versus_conventional["fuzzy-exec-crisp"]
    assert source_of_gain(analysis) == []
