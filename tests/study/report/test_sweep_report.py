"""sweep.md, sweep.json and the figures from a small hand-made sweep result (omniq.study.report.sweep)."""

from __future__ import annotations

import json

from omniq.study.report.sweep import write_sweep


def _method(iqm: float, ratio: tuple[float, float, float] | None = None, decision: str = "") -> dict:
    entry = {
        "normalised_iqm": {"point": iqm, "low": iqm - 0.1, "high": iqm + 0.1},
        "complete_runs": {"point": 1.0, "low": 1.0, "high": 1.0},
    }
    if ratio:
        entry["ratio_to_conventional"] = {
            "point": ratio[0],
            "low": ratio[1],
            "high": ratio[2],
            "decision": decision,
        }
    return {"seeds": 2, "continued": entry, "curriculum": entry}


RESULTS = {
    "format_version": 1,
    "spec": {
        "name": "friction",
        "methods": ["conventional", "fuzzy"],
        "seeds": 2,
        "test_sets": ["Test1"],
        "fixed": {},
        "grids": [{"floor_friction": [0.5]}],
        "nominal": True,
    },
    "engine": {
        "engine": "local",
        "workers": 1,
        "jobs": 6,
        "reused": 0,
        "computed": 6,
        "failed": [],
        "wall_time_s": 60.0,
    },
    "cells": [
        {
            "label": "nominal",
            "changes": {},
            "values": {"floor_friction": 1.0},
            "failed": [],
            "methods": {"conventional": _method(1.5), "fuzzy": _method(1.2, (0.8, 0.7, 0.9), "faster")},
        },
        {
            "label": "floor_friction=0.5",
            "changes": {"floor_friction": 0.5},
            "values": {"floor_friction": 0.5},
            "failed": ["fuzzy seed 1: unstable"],
            "methods": {"conventional": _method(1.6), "fuzzy": _method(1.5, (0.94, 0.8, 1.1), "undecided")},
        },
    ],
}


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
    assert stored["cells"] == RESULTS["cells"] and stored["figures"] == ["sweep_1_floor_friction.png"]
