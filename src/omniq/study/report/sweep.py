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
from omniq.study.report.formatting import format_interval, save_figure


def _grid_cells(grid: dict, cells: list[dict]) -> list[dict]:
    """The summaries of one grid's cells (and the nominal one), in the grid's order."""
    names = set(grid)
    return [c for c in cells if not c["changes"] or set(c["changes"]) <= names]


def _table(spec: dict, rows: list[dict], protocol: str) -> list[str]:
    compared = [m for m in spec["methods"] if m != BASELINE]
    header = ["cell", *(f"{m} score" for m in spec["methods"]), *(f"{m}/{BASELINE}" for m in compared)]
    header += [f"{m} complete runs" for m in spec["methods"]]
    lines = ["| " + " | ".join(header) + " |", "|---" * len(header) + "|"]
    for cell in rows:
        methods = cell["methods"]
        if cell["failed"] and not methods:
            lines.append(f"| {cell['label']} | FAILED: {'; '.join(cell['failed'])} |")
            continue
        values = [
            format_interval(methods.get(m, {}).get(protocol, {}).get("normalised_iqm"))
            for m in spec["methods"]
        ]
        for m in compared:
            ratio = methods.get(m, {}).get(protocol, {}).get("ratio_to_conventional")
            values.append(
                f"{format_interval(ratio, 3)} {'**' + ratio['decision'] + '**' if ratio and ratio['decision'] != 'undecided' else ''}".strip()
            )
        values += [
            format_interval(methods.get(m, {}).get(protocol, {}).get("complete_runs"))
            for m in spec["methods"]
        ]
        label = cell["label"] + (f" (FAILED: {'; '.join(cell['failed'])})" if cell["failed"] else "")
        lines.append("| " + " | ".join([label, *values]) + " |")
    return lines


def _figure(spec: dict, rows: list[dict], x_name: str, series: str | None, out: Path) -> Path:
    """The ratio to conventional of every other method per cell, with its interval, against
    `x_name` (one line per value of `series`); filled markers where the interval excludes 1."""
    fig = Figure(figsize=(7, 4))
    ax = fig.add_subplot()
    compared = [m for m in spec["methods"] if m != BASELINE]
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


def write_sweep(results: dict, out: Path) -> list[Path]:
    """sweep.json, sweep.md and the figures of a sweep's results (`run_sweep`'s) into `out`;
    returns the figures."""
    spec, cells = results["spec"], results["cells"]
    engine = results["engine"]
    lines = [
        f"# Sweep `{spec['name']}`",
        "",
        f"Methods {', '.join(spec['methods'])}; {spec['seeds']} seeds per cell; test sets {', '.join(spec['test_sets'])}; "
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
