"""The factorial resolution study's figure (issue 36): the primary measures against the state count, one
column of panels per action set, a line per method with its 95 % t interval over seeds, tile coding as a
reference mark; drawn from results.json's `planned` alone (`omniq reproduce --plan`, `omniq report`)."""

from __future__ import annotations

import re
from pathlib import Path

from matplotlib.figure import Figure

from omniq.study.analysis.factorial import METHODS, PlannedAnalysis, cells
from omniq.study.report.formatting import save_figure

FACTORIAL_FIGURE = "factorial_measures.png"
PANELS = (  # the measures drawn, a row each: (key, name, unit)
    ("final_test_sct", "final test SCT", "(0-1, higher: better)"),
    ("command_variation_per_m", "command variation", "(unit actions per m, lower: smoother)"),
    ("steps_to_success_0.9", "control steps to success 0.9", "(validation; censored at the budget)"),
)
DODGE = (0.96, 1.04)  # x offsets of crisp and fuzzy at a state count (log axis), so their bars do not overlap
REFERENCE = re.compile(r"^tiles-(\d+)a$")  # tile coding, drawn as a band in its action set's column


def factorial_figure(planned: PlannedAnalysis, out: Path) -> Path | None:
    """`FACTORIAL_FIGURE` in `out`; None where the study has no factorial cell or none of the measures."""
    by_cell = cells(list(planned.scores))
    rows = [p for p in PANELS if any(p[0] in planned.scores[name] for name in by_cell.values())]
    if not by_cell or not rows:
        return None
    actions = sorted({a for _, _, a in by_cell})
    states = sorted({s for _, s, _ in by_cell})
    fig = Figure(figsize=(max(7.0, 4.2 * len(actions) + 0.6), 3.0 * len(rows) + 0.6), layout="constrained")
    axes = fig.subplots(len(rows), len(actions), squeeze=False, sharey="row", sharex=True)
    for r, (measure, title, unit) in enumerate(rows):
        for c, count in enumerate(actions):
            ax = axes[r][c]
            for i, method in enumerate(METHODS):
                found = [
                    (s, planned.scores[n][measure])
                    for (m, s, a), n in sorted(by_cell.items())
                    if m == method and a == count and measure in planned.scores[n]
                ]
                if found:
                    x = [s * DODGE[i] for s, _ in found]  # the two methods side by side
                    y = [v.point for _, v in found]
                    bars = [[v.point - v.low for _, v in found], [v.high - v.point for _, v in found]]
                    ax.errorbar(x, y, yerr=bars, color=f"C{i}", marker="o", capsize=3, label=method)
            _reference(ax, planned, measure, count)
            ax.set_xscale("log", base=2)
            ax.set_xticks(states, [str(s) for s in states])
            ax.set_xlim(states[0] / 1.5, states[-1] * 1.5)  # one state count still a visible range
            ax.grid(True, lw=0.5, alpha=0.5)
            if r == 0:
                ax.set_title(f"{count} actions", fontsize=11)
            if c == 0:
                ax.set_ylabel(f"{title}\n{unit}", fontsize=9)
            if r == len(rows) - 1:
                ax.set_xlabel("states (count)")
    handles = {label: h for ax in axes.flat for h, label in zip(*ax.get_legend_handles_labels())}
    fig.legend(handles.values(), handles.keys(), loc="outside lower center", ncols=len(handles), fontsize=9)
    fig.suptitle(
        f"Factorial resolution study (plan {planned.plan_sha256[:12]}): mean over seeds, 95 % t intervals",
        fontsize=10,
    )
    return save_figure(fig, out / FACTORIAL_FIGURE)


def _reference(ax, planned: PlannedAnalysis, measure: str, count: int) -> None:
    """Tile coding at `count` actions on `measure`, as a dashed line over its shaded interval."""
    for name, by in planned.scores.items():
        match = REFERENCE.match(name)
        if match and int(match[1]) == count and measure in by:
            v = by[measure]
            ax.axhspan(v.low, v.high, color="0.5", alpha=0.15, lw=0)
            ax.axhline(v.point, color="0.35", ls="--", lw=1.2, label=f"{name} (reference)")
