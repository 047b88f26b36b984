"""The factorial study's figure (omniq.study.report.factorial): drawn from results.json's `planned`
alone, a column per action set, a row per primary measure, tile coding as a reference."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

from matplotlib.image import imread

from omniq.study.analysis.factorial import CellScore, PlannedAnalysis
from omniq.study.report.factorial import FACTORIAL_FIGURE, factorial_figure

MEASURES = ("final_test_sct", "command_variation_per_m", "steps_to_success_0.9", "auc")


def planned_example() -> PlannedAnalysis:
    """Cells at 16/64/256 states and 6/18 actions, fuzzy smoother and faster than crisp; tiles at 6."""
    scores = {}
    for method, states, actions in itertools.product(("crisp", "fuzzy"), (16, 64, 256), (6, 18)):
        fuzzy, k = method == "fuzzy", {16: 0, 64: 1, 256: 2}[states]
        values = {
            "final_test_sct": 0.55 + 0.05 * fuzzy - 0.02 * k,
            "command_variation_per_m": (1.8 if fuzzy else 2.4) + 0.4 * k - 0.3 * (actions == 18),
            "steps_to_success_0.9": (8_000 if fuzzy else 12_000) * 2**k,
            "auc": 0.4 + 0.1 * fuzzy - 0.05 * k,
        }
        scores[f"{method}-{states}-{actions}a"] = {
            m: CellScore(5, v, v - 0.1 * abs(v), v + 0.1 * abs(v)) for m, v in values.items()
        }
    scores["tiles-6a"] = {
        m: CellScore(5, v.point * 1.1, v.low, v.high * 1.2) for m, v in scores["crisp-64-6a"].items()
    }
    return PlannedAnalysis("0123456789ab" * 5 + "cdef", MEASURES, [], scores)


def test_the_figure_is_drawn_from_results_json_alone(tmp_path: Path) -> None:
    data = json.loads(json.dumps(planned_example().to_dict()))  # as results.json holds it
    path = factorial_figure(PlannedAnalysis.from_dict(data), tmp_path)
    assert path == tmp_path / FACTORIAL_FIGURE
    height, width, _ = imread(path).shape
    assert width > height * 0.8 and width > 800  # two columns (6 and 18 actions), three rows


def test_no_cells_no_figure(tmp_path: Path) -> None:
    planned = PlannedAnalysis("ab" * 32, MEASURES, [], {"tiles-6a": planned_example().scores["tiles-6a"]})
    assert factorial_figure(planned, tmp_path) is None and not any(tmp_path.iterdir())
