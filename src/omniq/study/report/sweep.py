"""sweep.md, sweep.json and one figure per swept pair, from what `omniq.study.sweeping.run_sweep` found.

Everything is read from the results (their "spec" is the sweep's identity, as sweep.json records it),
so the report needs nothing of the design.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

from matplotlib.figure import Figure

from omniq.files import strict_json, write_text
from omniq.study.analysis.summary import BASELINE
from omniq.study.analysis.sweep import CellScores, CellSummary, Ratio, SweepResult, holm_verdicts
from omniq.study.report.formatting import format_interval, save_figure


def _grid_cells(grid: dict, cells: list[CellSummary]) -> list[CellSummary]:
    """The summaries of one grid's cells (and the nominal one), in the grid's order."""
    names = set(grid)
    return [c for c in cells if not c.changes or set(c.changes) <= names]


def _scores(cell: CellSummary, method: str, protocol: str) -> CellScores | None:
    entry = cell.methods.get(method)
    return None if entry is None else entry.protocols.get(protocol)


def _ratio(ratio: Ratio | None) -> str:
    if ratio is None:
        return "-"
    return (
        f"{format_interval(ratio.interval, 3)} {'**' + ratio.verdict + '**' if ratio.decided else ''}".strip()
    )


def _table(spec: dict, rows: list[CellSummary], protocol: str) -> list[str]:
    compared = [m for m in spec["methods"] if m != BASELINE]
    header = ["cell", *(f"{m} score" for m in spec["methods"]), *(f"{m}/{BASELINE}" for m in compared)]
    header += [f"{m} complete runs" for m in spec["methods"]]
    lines = ["| " + " | ".join(header) + " |", "|---" * len(header) + "|"]
    for cell in rows:
        if cell.failed and not cell.methods:
            lines.append(f"| {cell.label} | FAILED: {'; '.join(cell.failed)} |")
            continue
        scores = {m: _scores(cell, m, protocol) for m in spec["methods"]}
        values = [format_interval(s and s.scores.normalised_iqm) for s in scores.values()]
        values += [_ratio(scores[m] and scores[m].ratio_to_conventional) for m in compared]
        values += [format_interval(s and s.scores.complete_runs) for s in scores.values()]
        label = cell.label + (f" (FAILED: {'; '.join(cell.failed)})" if cell.failed else "")
        lines.append("| " + " | ".join([label, *values]) + " |")
    return lines


def _paths_table(rows: list[CellSummary]) -> list[str]:
    """Per cell and geometric measure, the smoother-paths claim (fuzzy against conventional over the
    oracle's floor, TOST within the margin, Holm over the measures); empty where no cell has one."""
    cells = [c for c in rows if c.paths]
    if not cells:
        return []
    lines = [
        "| cell | measure | fuzzy - conventional over the oracle [90 % Welch] | margin (+-) | TOST p (Holm) "
        "| difference p (Holm) | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for cell in cells:
        corrected = holm_verdicts(list(cell.paths.values()))
        for (key, claim), c in zip(cell.paths.items(), corrected):
            lines.append(
                f"| {cell.label} | {key} | {claim.difference:+.3f} [{claim.low:+.3f}, {claim.high:+.3f}] | "
                f"{claim.margin:.3f} | {c['p_holm']:.3f} | {c['p_difference_holm']:.3f} | **{c['verdict_holm']}** |"
            )
    return lines


def _paths_section(title: str, rows: list[CellSummary]) -> list[str]:
    """sweep.md's "smoother paths" section of a grid (`_paths_table`), or nothing."""
    paths = _paths_table(rows)
    if not paths:
        return []
    return [
        "",
        f"## {title}: smoother paths",
        "",
        "Per seed, the mean over the test sets of a geometric measure of the whole run less the "
        "oracle's on the same sets; fuzzy against conventional by two one-sided Welch t tests within "
        "+-15 % of conventional's excess (TOST), Holm-corrected over the measures: **smaller** is "
        "smoother, **equivalent** no difference within the margin.",
        "",
        *paths,
    ]


def _figure(spec: dict, rows: list[CellSummary], x_name: str, series: str | None, out: Path) -> Path:
    """The ratio to conventional of every other method per cell, with its interval, against
    `x_name` (one line per value of `series`); filled markers where the interval excludes 1."""
    fig = Figure(figsize=(7, 4))
    ax = fig.add_subplot()
    compared = [m for m in spec["methods"] if m != BASELINE]
    xs = sorted({json.dumps(c.values[x_name]) for c in rows}, key=_order)
    keys = sorted({json.dumps(c.values[series]) for c in rows}, key=_order) if series else ["null"]
    lines = [(m, k) for m in compared for k in keys]
    width = 0.6 / max(1, len(lines))
    for n, (method, key) in enumerate(lines):
        color, shift = f"C{n}", (n - (len(lines) - 1) / 2) * width
        for cell in rows:
            if series and json.dumps(cell.values[series]) != key:
                continue
            scores = _scores(cell, method, "continued")
            if scores is None or scores.ratio_to_conventional is None:
                continue
            ratio = scores.ratio_to_conventional.interval
            x = xs.index(json.dumps(cell.values[x_name])) + shift
            err = [[ratio.point - ratio.low], [ratio.high - ratio.point]]
            filled = color if scores.ratio_to_conventional.decided else "white"
            ax.errorbar(x, ratio.point, yerr=err, fmt="o", color=color, mfc=filled, capsize=3)
        ax.plot([], [], "o", color=color, label=method + (f", {series}={_show_json(key)}" if series else ""))
    ax.set_xticks(range(len(xs)), [_show_json(x) for x in xs])
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xlabel(x_name)
    ax.set_ylabel(f"normalised IQM / {BASELINE}'s")
    ax.set_title(f"{spec['name']}: ratio to {BASELINE} (filled: interval excludes 1)", fontsize=9)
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


def write_sweep(results: SweepResult, out: Path) -> list[Path]:
    """sweep.json, sweep.md and the figures of a sweep's results (`run_sweep`'s) into `out`;
    returns the figures."""
    spec, cells, engine = results.spec, results.cells, results.engine
    lines = [
        f"# Sweep `{spec['name']}`",
        "",
        f"Methods {', '.join(spec['methods'])}; {spec['seeds']} seeds per cell; test sets {', '.join(spec['test_sets'])}; "
        f"{len(cells)} cells. Score: elapsed time over the oracle's on the same set and robot, IQM over seeds x "
        "sets, 95 % whole-policy bootstrap intervals; a ratio to conventional below 1 is faster, **bold** where "
        "its interval excludes 1.",
        "",
        f"Engine: {engine.engine}, {engine.workers} worker(s); {engine.jobs} jobs, {engine.reused} "
        f"reused, {engine.computed} computed, {len(engine.failed)} failed; "
        f"{round(engine.wall_time_s, 2) / 60:.1f} min"
        + (f", efficiency {round(engine.efficiency, 4):.2f}" if engine.efficiency else "")
        + (
            f" ({round(engine.efficiency_end, 4):.2f} at the end's bare rate)"
            if engine.efficiency_end
            else ""
        )
        + ".",
    ]
    figures = []
    for k, grid in enumerate(spec["grids"] or [{}]):
        rows = _grid_cells(grid, cells)
        title = " x ".join(grid) or "nominal"
        if any(name.startswith("eval.") for name in grid):
            lines += [
                "",
                f"The `eval.` cells of `{title}` re-evaluate the same policies, trained once per method and seed "
                "on the robot without the fault: its cells are conditions on one sample of policies, not "
                "independent replications, so agreement across them is not more evidence than one cell.",
            ]
        for protocol, what in (
            ("continued", "after the continuation episodes"),
            ("curriculum", "at the end of the curriculum (the paper's protocol)"),
        ):
            lines += ["", f"## {title}: {what}", "", *_table(spec, rows, protocol)]
        lines += _paths_section(title, rows)
        names = list(grid)
        pairs = list(itertools.combinations(names, 2)) or [(n, None) for n in names]
        for x_name, series in pairs:
            stem = "_".join(n.replace(".", "_") for n in (x_name, series) if n)
            path = out / f"sweep_{k + 1}_{stem}.png"
            figures.append(_figure(spec, rows, x_name, series, path))
            lines += ["", f"![{x_name}]({path.name})"]
    write_text(out / "sweep.md", "\n".join(lines) + "\n")
    write_text(out / "sweep.json", strict_json({**results.to_dict(), "figures": [f.name for f in figures]}))
    return figures
