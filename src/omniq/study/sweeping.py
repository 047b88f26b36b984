"""`omniq sweep`: every cell's jobs through the engine, then what each cell found (sweep.json's cells;
`omniq.study.report.sweep` writes sweep.json, sweep.md and the figures).

Every cell is analysed like a study (`omniq.study.analysis.analyse`, normalised by the oracle on
the cell's own robot, intervals from the whole-policy bootstrap); what sweep.json keeps per cell
and method is the normalised score with its interval, the success rates, the smoothness measures,
and against conventional Q-learning the ratio of normalised IQMs with its interval and whether
that interval decides (excludes 1). A cell whose jobs failed (unstable physics) says so and shows
no numbers for what failed; the next run computes those jobs again.
"""

from __future__ import annotations

import json
from collections.abc import Callable

from omniq.files import TEMPORARIES, OutputKind
from omniq.study.analysis.scores import comparison, method_scores
from omniq.study.analysis.smoothness import smoothness_summary
from omniq.study.analysis.statistics import Interval
from omniq.study.analysis.summary import BASELINE, curriculum_runs
from omniq.study.base.records import JobRecord
from omniq.study.design.sweep import Cell, SweepSpec, sweep_identity
from omniq.study.report.formatting import interval_side
from omniq.study.run.engine import BARE_SECONDS, run_specs
from omniq.study.run.store import STORE_FOLDER, JobStore

SWEEP_FORMAT_VERSION = 1
KEPT_SMOOTHNESS = ("command_variation_per_m", "command_changes_per_step", "midleg_corners_per_m")


SWEEP_OUTPUT = OutputKind(
    "a sweep output",
    ("sweep.json", "sweep.md", STORE_FOLDER, "sweep_*.png", *TEMPORARIES),
    ("sweep.json", STORE_FOLDER),
)
"""What `omniq sweep --out` writes (a sweep interrupted before sweep.json holds its store)."""


def ratio_verdict(interval: Interval) -> str:
    """ "faster" or "slower" where a ratio's interval excludes 1, else "undecided"."""
    return {"below": "faster", "above": "slower"}.get(interval_side(interval, 1.0), "undecided")


def _cell_summary(spec: SweepSpec, cell: Cell, records: dict[str, JobRecord], failed: dict[str, str]) -> dict:
    jobs, oracle_spec = spec.cell_specs(cell)
    swept = {name for grid in spec.grids for name in grid}
    summary: dict = {
        "label": cell.label,
        "changes": dict(cell.changes),
        "values": {name: cell.value(name, spec.fixed) for name in sorted(swept)},
        "failed": [],
        "methods": {},
    }
    for name, specs in jobs.items():
        summary["failed"] += [f"{name} seed {s.seed}: {failed[s.key]}" for s in specs if s.key in failed]
    oracle = records.get(oracle_spec.key)
    if oracle is None:
        summary["failed"].append(f"oracle: {failed.get(oracle_spec.key, 'not computed')}")
        return summary
    by_method = {name: [records[s.key] for s in specs if s.key in records] for name, specs in jobs.items()}
    for protocol, pick in (("continued", list), ("curriculum", curriculum_runs)):
        groups = {name: chosen for name, runs in by_method.items() if (chosen := pick(runs))}
        baseline = groups.get(BASELINE)
        for name, runs in {**groups, "oracle": [oracle]}.items():
            entry = summary["methods"].setdefault(name, {"seeds": len(runs)})
            entry[protocol] = _entry(runs, oracle, baseline if name in groups and name != BASELINE else None)
    return summary


def _entry(runs: list[JobRecord], oracle: JobRecord, baseline: list[JobRecord] | None) -> dict:
    """What sweep.json keeps of one method in one protocol: its scores, the kept smoothness
    measures, and against conventional (`baseline`) the ratio with its decision and P(faster)."""
    smoothness = smoothness_summary(runs)
    kept = {k: smoothness[k] for k in KEPT_SMOOTHNESS if k in smoothness}
    entry = {
        **method_scores(runs, oracle).to_dict(),
        "smoothness": {k: None if i is None else i.as_dict() for k, i in kept.items()},
    }
    if baseline:
        versus = comparison(runs, baseline, oracle)
        ratio = versus.ratio_normalised_iqm
        entry["ratio_to_conventional"] = {**ratio.as_dict(), "decision": ratio_verdict(ratio)}
        entry["p_better"] = versus.p_better.as_dict()
    return entry


def run_sweep(
    spec: SweepSpec,
    store: JobStore,
    *,
    workers: int,
    engine: str = "local",
    address: str | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    bare_seconds: float = BARE_SECONDS,
    worlds: int = 1,
) -> dict:
    """Every cell's jobs through the engine (reusing the store), then every cell's summary."""
    cells = spec.cells()
    specs = spec.all_specs()
    records, summary = run_specs(
        specs,
        store,
        workers=workers,
        worlds=worlds,
        engine=engine,
        address=address,
        progress=progress,
        bare_seconds=bare_seconds,
    )
    failed = _failures(specs, records, store)
    return {
        "format_version": SWEEP_FORMAT_VERSION,
        "spec": json.loads(sweep_identity(spec)),
        "engine": summary.as_dict(),
        "cells": [_cell_summary(spec, cell, records, failed) for cell in cells],
    }


def _failures(specs, records: dict[str, JobRecord], store: JobStore) -> dict[str, str]:
    return {s.key: store.failure(s) or "not computed" for s in specs if s.key not in records}
