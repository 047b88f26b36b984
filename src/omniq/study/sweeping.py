"""Running a sweep and writing what it found: sweep.json, sweep.md and one figure per swept pair.

Every cell is analysed like a study (`omniq.study.analysis.analyse`, normalised by the oracle on
the cell's own robot, intervals from the whole-policy bootstrap); what sweep.json keeps per cell
and method is the normalised score with its interval, the success rates, the smoothness measures,
and against conventional Q-learning the ratio of normalised IQMs with its interval and whether
that interval decides (excludes 1). A cell whose jobs failed (unstable physics) says so and shows
no numbers for what failed; the next run computes those jobs again.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable
from pathlib import Path

from matplotlib.figure import Figure

from omniq.files import strict_json, write_text
from omniq.study.analysis.statistics import Interval
from omniq.study.analysis.summary import BASELINE, analyse, curriculum_runs
from omniq.study.base.records import JobRecord, StudyRecord
from omniq.study.design.sweep import Cell, SweepSpec, sweep_identity
from omniq.study.report.formatting import ci, save_figure, side
from omniq.study.run.engine import BARE_SECONDS, run_specs
from omniq.study.run.store import JobStore

SWEEP_FORMAT_VERSION = 1
KEPT_SMOOTHNESS = ("command_changes_per_step", "midleg_corners_per_m", "back_and_forth")


def decision(interval: Interval) -> str:
    """ "faster" or "slower" where a ratio's interval excludes 1, else "undecided"."""
    return {"below": "faster", "above": "slower"}.get(side(interval, 1.0), "undecided")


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
    runs = [records[s.key] for specs in jobs.values() for s in specs if s.key in records]
    order = list(jobs)
    for protocol, chosen in (("continued", runs), ("curriculum", curriculum_runs(runs))):
        analysis = analyse(StudyRecord({"cell": cell.label}, 0.0, chosen, oracle, order))
        for name, v in analysis.variants.items():
            entry = summary["methods"].setdefault(name, {"seeds": v.seeds})
            kept = {k: v.smoothness[k] for k in KEPT_SMOOTHNESS if k in v.smoothness}
            entry[protocol] = {
                **v.scores.to_dict(),
                "smoothness": {k: None if i is None else i.as_dict() for k, i in kept.items()},
            }
            comparison = analysis.versus_conventional.get(name)
            if comparison:
                ratio = comparison.ratio_normalised_iqm
                entry[protocol]["ratio_to_conventional"] = {**ratio.as_dict(), "decision": decision(ratio)}
                entry[protocol]["p_better"] = comparison.p_better.as_dict()
    return summary


def run_sweep(
    spec: SweepSpec,
    store: JobStore,
    *,
    workers: int,
    engine: str = "local",
    address: str | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    bare_seconds: float = BARE_SECONDS,
) -> dict:
    """Every cell's jobs through the engine (reusing the store), then every cell's summary."""
    cells = spec.cells()
    specs = spec.all_specs()
    records, summary = run_specs(
        specs,
        store,
        workers=workers,
        engine=engine,
        address=address,
        progress=progress,
        bare_seconds=bare_seconds,
    )
    failed = _failures(specs, records, store)
    return {
        "format_version": SWEEP_FORMAT_VERSION,
        "spec": json.loads(sweep_identity(spec)),
        "engine": {**summary.as_dict(), "store": str(store.root)},
        "cells": [_cell_summary(spec, cell, records, failed) for cell in cells],
    }


def _failures(specs, records: dict[str, JobRecord], store: JobStore) -> dict[str, str]:
    return {s.key: store.failure(s) or "not computed" for s in specs if s.key not in records}


# -- sweep.md and figures --------------------------------------------------------------------------
def _grid_cells(grid: dict, cells: list[dict]) -> list[dict]:
    """The summaries of one grid's cells (and the nominal one), in the grid's order."""
    names = set(grid)
    return [c for c in cells if not c["changes"] or set(c["changes"]) <= names]


def _table(spec: SweepSpec, rows: list[dict], protocol: str) -> list[str]:
    compared = [m for m in spec.methods if m != BASELINE]
    header = ["cell", *(f"{m} score" for m in spec.methods), *(f"{m}/{BASELINE}" for m in compared)]
    header += [f"{m} complete runs" for m in spec.methods]
    lines = ["| " + " | ".join(header) + " |", "|---" * len(header) + "|"]
    for cell in rows:
        methods = cell["methods"]
        if cell["failed"] and not methods:
            lines.append(f"| {cell['label']} | FAILED: {'; '.join(cell['failed'])} |")
            continue
        values = [ci(methods.get(m, {}).get(protocol, {}).get("normalised_iqm")) for m in spec.methods]
        for m in compared:
            ratio = methods.get(m, {}).get(protocol, {}).get("ratio_to_conventional")
            values.append(
                f"{ci(ratio, 3)} {'**' + ratio['decision'] + '**' if ratio and ratio['decision'] != 'undecided' else ''}".strip()
            )
        values += [ci(methods.get(m, {}).get(protocol, {}).get("complete_runs")) for m in spec.methods]
        label = cell["label"] + (f" (FAILED: {'; '.join(cell['failed'])})" if cell["failed"] else "")
        lines.append("| " + " | ".join([label, *values]) + " |")
    return lines


def _figure(spec: SweepSpec, rows: list[dict], x_name: str, series: str | None, out: Path) -> Path:
    """The ratio to conventional of every other method per cell, with its interval, against
    `x_name` (one line per value of `series`); filled markers where the interval excludes 1."""
    fig = Figure(figsize=(7, 4))
    ax = fig.add_subplot()
    compared = [m for m in spec.methods if m != BASELINE]
    xs = sorted({json.dumps(c["values"][x_name]) for c in rows}, key=_order)
    keys = sorted({json.dumps(c["values"][series]) for c in rows}, key=_order) if series else ["null"]
    lines = [(m, k) for m in compared for k in keys]
    width = 0.6 / max(1, len(lines))
    for n, (method, key) in enumerate(lines):
        color, shift = f"C{n}", (n - (len(lines) - 1) / 2) * width
        for cell in rows:
            if series and json.dumps(cell["values"][series]) != key:
                continue
            ratio = cell["methods"].get(method, {}).get("continued", {}).get("ratio_to_conventional")
            if ratio is None:
                continue
            x = xs.index(json.dumps(cell["values"][x_name])) + shift
            err = [[ratio["point"] - ratio["low"]], [ratio["high"] - ratio["point"]]]
            filled = color if ratio["decision"] != "undecided" else "white"
            ax.errorbar(x, ratio["point"], yerr=err, fmt="o", color=color, mfc=filled, capsize=3)
        ax.plot([], [], "o", color=color, label=method + (f", {series}={_show_json(key)}" if series else ""))
    ax.set_xticks(range(len(xs)), [_show_json(x) for x in xs])
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xlabel(x_name)
    ax.set_ylabel(f"normalised IQM / {BASELINE}'s")
    ax.set_title(f"{spec.name}: ratio to {BASELINE} (filled: interval excludes 1)", fontsize=9)
    if lines:
        ax.legend(fontsize=7)
    return save_figure(fig, out)


def _order(text: str) -> tuple:
    value = json.loads(text)
    return (0, value, "") if isinstance(value, (int, float)) else (1, 0, text)


def _show_json(text: str) -> str:
    """A parameter value as a label: floats in %g, lists of numbers comma-separated."""
    value = json.loads(text)
    if isinstance(value, list):
        return ",".join(f"{v:g}" if isinstance(v, (int, float)) else str(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def write_sweep(spec: SweepSpec, results: dict, out: Path) -> list[Path]:
    """sweep.json, sweep.md and the figures into `out`; returns the figures."""
    cells = results["cells"]
    engine = results["engine"]
    lines = [
        f"# Sweep `{spec.name}`",
        "",
        f"Methods {', '.join(spec.methods)}; {spec.seeds} seeds per cell; test sets {', '.join(spec.test_sets)}; "
        f"{len(cells)} cells. Score: elapsed time over the oracle's on the same set and robot, IQM over seeds x "
        "sets, 95 % whole-policy bootstrap intervals; a ratio to conventional below 1 is faster, **bold** where "
        "its interval excludes 1.",
        "",
        f"Engine: {engine['engine']}, {engine['workers']} worker(s); {engine['jobs']} jobs, {engine['reused']} "
        f"reused, {engine['computed']} computed, {len(engine['failed'])} failed; {engine['wall_time_s'] / 60:.1f} min"
        + (f", efficiency {engine['efficiency']:.2f}" if engine.get("efficiency") else "")
        + (
            f" ({engine['efficiency_end']:.2f} at the end's bare rate)"
            if engine.get("efficiency_end")
            else ""
        )
        + ".",
    ]
    figures = []
    for k, grid in enumerate(spec.grids or [{}]):
        rows = _grid_cells(grid, cells)
        title = " x ".join(grid) or "nominal"
        for protocol, what in (
            ("continued", "after the continuation episodes"),
            ("curriculum", "at the end of the curriculum (the paper's protocol)"),
        ):
            lines += ["", f"## {title}: {what}", "", *_table(spec, rows, protocol)]
        names = list(grid)
        pairs = list(itertools.combinations(names, 2)) or [(n, None) for n in names]
        for x_name, series in pairs:
            stem = "_".join(n.replace(".", "_") for n in (x_name, series) if n)
            path = out / f"sweep_{k + 1}_{stem}.png"
            figures.append(_figure(spec, rows, x_name, series, path))
            lines += ["", f"![{x_name}]({path.name})"]
    write_text(out / "sweep.md", "\n".join(lines) + "\n")
    write_text(out / "sweep.json", strict_json({**results, "figures": [f.name for f in figures]}))
    return figures
