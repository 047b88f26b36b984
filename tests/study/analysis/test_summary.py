"""`analyse` on the synthetic records of tests/study/conftest.py: per-variant numbers, comparisons,
the paper's protocol and the training cost, and the same analysis after a trip through JSON."""

from __future__ import annotations

import json

from omniq.files import strict_json
from omniq.study.analysis.results import TrainingCost
from omniq.study.analysis.summary import analyse
from omniq.study.base.records import StudyRecord


def test_per_variant_numbers(synthetic_analysis) -> None:
    analysis = synthetic_analysis
    assert analysis.test_sets == ["Test1", "Test2"]
    assert list(analysis.variants) == ["conventional", "fuzzy", "oracle"]
    conventional = analysis.variants["conventional"]
    assert conventional.seeds == 2 and conventional.mean == 26.25 and conventional.n_states == 16
    assert conventional.mean_per_set == [17.5, 35.0] and conventional.min_per_set == [15.0, 30.0]
    assert conventional.missed_targets == 1
    assert conventional.iqm_s.point == 25.0  # IQM of 15, 20, 30, 40
    assert analysis.variants["oracle"].scores.normalised_iqm.point == 1.0
    assert analysis.variants["oracle"].n_states is None and analysis.variants["oracle"].training is None
    assert conventional.training == TrainingCost(30.5, 20.5, (20, 21), 1, 1.0)


def test_comparisons_and_the_papers_protocol(synthetic_analysis) -> None:
    fuzzy = synthetic_analysis.versus_conventional["fuzzy"]
    assert fuzzy.ratio_of_means == round(20 / 26.25, 4)
    assert fuzzy.smoothness_difference["corners_per_m"].point == round(0.1875 - 0.75, 4)  # per seed
    protocol = synthetic_analysis.paper_protocol  # the curriculum-only policies: twice as slow here
    assert protocol.variants["conventional"].normalised_iqm.point == 3.5
    assert protocol.versus_conventional["fuzzy"].ratio_normalised_iqm.point == round(2.7 / 3.5, 4)
    assert protocol.versus_conventional["fuzzy"].smoothness_difference is None


def test_the_json_form_keeps_every_number_once(synthetic_analysis) -> None:
    data = json.loads(strict_json(synthetic_analysis.to_dict()))
    conventional = data["variants"]["conventional"]
    assert conventional["normalised_iqm"] == {"point": 1.75, "low": 1.5, "high": 2.0}  # scores at the top
    assert (
        conventional["training"]["curriculum_episodes_range"] == [20, 21] and "n_states" not in conventional
    )
    assert "smoothness_difference" in data["versus_conventional"]["fuzzy"]
    assert "smoothness_difference" not in data["paper_protocol"]["versus_conventional"]["fuzzy"]
    assert data["paper"]["conventional"]["mean"] == synthetic_analysis.paper.conventional.mean


def test_the_records_read_back_from_json_give_the_same_analysis(synthetic_study, synthetic_analysis) -> None:
    again = StudyRecord.from_dict(json.loads(strict_json(synthetic_study.to_dict())))
    assert again == synthetic_study
    assert analyse(again) == synthetic_analysis
