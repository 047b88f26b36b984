"""sweep.md, sweep.json and the figures from a small hand-made sweep result (omniq.study.report.sweep)."""

from __future__ import annotations

import json

from omniq.study.analysis.results import Scores
from omniq.study.analysis.statistics import Interval
from omniq.study.analysis.sweep import CellScores, CellSummary, MethodCell, Ratio, SweepResult
from omniq.study.base.records import RunSummary
from omniq.study.report.sweep import write_sweep


def _method(iqm: float, ratio: tuple[float, float, float] | None = None, decision: str = "") -> MethodCell:
    one = Interval(1.0, 1.0, 1.0)
    scores = Scores(
        normalised_iqm=Interval(iqm, iqm - 0.1, iqm + 0.1), complete_runs=one, targets_reached=one
    )
    versus = (Ratio(Interval(*ratio), decision), Interval(0.5, 0.4, 0.6)) if ratio else (None, None)
    entry = CellScores(scores, {}, *versus)
    return MethodCell(2, {"continued": entry, "curriculum": entry})


SPEC = {
    "name": "friction",
    "methods": ["conventional", "fuzzy"],
    "seeds": 2,
    "test_sets": ["Test1"],
    "fixed": {},
    "grids": [{"floor_friction": [0.5]}],
    "nominal": True,
}
CELLS = [
    CellSummary(
        "nominal",
        {},
        {"floor_friction": 1.0},
        [],
        {"conventional": _method(1.5), "fuzzy": _method(1.2, (0.8, 0.7, 0.9), "faster")},
    ),
    CellSummary(
        "floor_friction=0.5",
        {"floor_friction": 0.5},
        {"floor_friction": 0.5},
        ["fuzzy seed 1: unstable"],
        {"conventional": _method(1.6), "fuzzy": _method(1.5, (0.94, 0.8, 1.1), "undecided")},
    ),
]
RESULTS = SweepResult(SPEC, RunSummary("local", 1, jobs=6, computed=6, wall_time_s=60.0), CELLS)


def test_sweep_md_shows_every_cell_with_its_decision(tmp_path) -> None:
    figures = write_sweep(RESULTS, tmp_path)
    text = (tmp_path / "sweep.md").read_text()
    assert text.startswith("# Sweep `friction`")
    assert "Methods conventional, fuzzy; 2 seeds per cell; test sets Test1; 2 cells." in text
    assert (
        "| nominal | 1.50 [1.40, 1.60] | 1.20 [1.10, 1.30] | 0.800 [0.700, 0.900] **faster** | 1.00 [1.00, 1.00]"
        in text
    )
    assert (
        "| floor_friction=0.5 (FAILED: fuzzy seed 1: unstable) | 1.60 [1.50, 1.70] | 1.50 [1.40, 1.60] | 0.940 [0.800, 1.100] |"
        in text
    )
    assert text.count("## floor_friction: ") == 2  # after the continuation, and the paper's protocol
    assert [f.name for f in figures] == ["sweep_1_floor_friction.png"] and figures[0].stat().st_size > 5_000
    stored = json.loads((tmp_path / "sweep.json").read_text())
    assert stored["cells"] == [c.to_dict() for c in CELLS] and stored["figures"] == [
        "sweep_1_floor_friction.png"
    ]
    fuzzy = stored["cells"][0]["methods"]["fuzzy"]["continued"]
    assert fuzzy["ratio_to_conventional"] == {"point": 0.8, "low": 0.7, "high": 0.9, "decision": "faster"}
    assert fuzzy["normalised_iqm"] == {"point": 1.2, "low": 1.2 - 0.1, "high": 1.2 + 0.1}
    assert stored["engine"]["computed"] == 6 and stored["spec"] == SPEC
