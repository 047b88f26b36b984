"""`omniq sweep`: every cell's jobs through the engine, then what each cell found
(`omniq.study.analysis.sweep`, sweep.json's schema; `omniq.study.report.sweep` writes sweep.json,
sweep.md and the figures). A cell whose jobs failed (unstable physics) says so; the next run computes
those jobs again.
"""

from __future__ import annotations

import json
from pathlib import Path

from omniq.errors import OmniqError
from omniq.files import TEMPORARIES, OutputKind
from omniq.inputs import read_json
from omniq.study.analysis.sweep import CellSummary, SweepResult, cell_summary
from omniq.study.base.records import JobRecord, RunSummary
from omniq.study.design.sweep import Cell, SweepSpec, sweep_identity
from omniq.study.run.engine import EngineOptions, run_specs
from omniq.study.run.store import STORE_FOLDER, JobStore

SWEEP_OUTPUT = OutputKind(
    "a sweep output",
    ("sweep.json", "sweep.md", STORE_FOLDER, "sweep_*.png", *TEMPORARIES),
    ("sweep.json", STORE_FOLDER),
)
"""What `omniq sweep --out` writes (a sweep interrupted before sweep.json holds its store)."""


def _cell(spec: SweepSpec, cell: Cell, records: dict[str, JobRecord], failed: dict[str, str]) -> CellSummary:
    """One cell's summary: its jobs' records and failures looked up, then analysed."""
    jobs, oracle_spec = spec.cell_specs(cell)
    swept = {name for grid in spec.grids for name in grid}
    values = {name: cell.value(name, spec.fixed) for name in sorted(swept)}
    lines = [
        f"{name} seed {s.seed}: {failed[s.key]}"
        for name, specs in jobs.items()
        for s in specs
        if s.key in failed
    ]
    oracle = records.get(oracle_spec.key)
    if oracle is None:
        lines.append(f"oracle: {failed.get(oracle_spec.key, 'not computed')}")
    runs = {name: [records[s.key] for s in specs if s.key in records] for name, specs in jobs.items()}
    return cell_summary(cell.label, dict(cell.changes), values, runs, oracle, lines)


def computing_sweep(folder: Path, spec: SweepSpec) -> RunSummary | None:
    """The engine summary of `folder`'s sweep.json where it is of the same sweep as `spec` and says
    what computing its jobs cost (physics steps): the costs a re-analysis keeps. None where there is
    none, it is unreadable, or of another sweep."""
    path = folder / "sweep.json"
    if not path.is_file():
        return None
    try:
        data = read_json(path, "sweep results")
        earlier = RunSummary.from_dict(data["engine"])
        same = data["spec"] == json.loads(sweep_identity(spec))
    except (OmniqError, KeyError, TypeError, ValueError, AttributeError):
        return None
    return earlier if same and earlier.physics_steps else None


def run_sweep(
    spec: SweepSpec,
    store: JobStore,
    options: EngineOptions,
    earlier: RunSummary | None = None,
) -> SweepResult:
    """Every cell's jobs through the engine (reusing the store, as `options` say), then every cell's
    summary. A run that computed nothing keeps the costs of `earlier`, the run that computed the jobs
    (`computing_sweep`; `RunSummary.keep_costs`)."""
    cells = spec.cells()
    specs = spec.all_specs()
    records, summary = run_specs(specs, store, options)
    if earlier is not None and not summary.computed and not summary.failed:
        summary.keep_costs(earlier)  # a re-analysis: the costs stay the computing run's
    failed = _failures(specs, records, store)
    return SweepResult(
        json.loads(sweep_identity(spec)), summary, [_cell(spec, cell, records, failed) for cell in cells]
    )


def _failures(specs, records: dict[str, JobRecord], store: JobStore) -> dict[str, str]:
    return {s.key: store.failure(s) or "not computed" for s in specs if s.key not in records}
