"""The learning x execution table of report.md: which of the fuzzy method's two parts, its learning
rule or its blended execution, moves SCT, success and the command's variation.

The four cells are four variants of one study: conventional (conventional tables, crisp execution),
fuzzy (fuzzy tables, blended), and the two evaluation-only variants that run one method's trained
tables by the other's execution rule (`omniq.study.design.study.EXECUTION`): conventional-exec-blend
and fuzzy-exec-crisp. Each cell has its whole-policy interval; each ratio to conventional the
study's comparison (`omniq.study.analysis.inference`).
"""

from __future__ import annotations

from omniq.study.analysis.results import Analysis, interval_side
from omniq.study.report.formatting import format_seeded_interval

CELLS = {
    ("conventional", "crisp"): "conventional",
    ("conventional", "blend"): "conventional-exec-blend",
    ("fuzzy", "crisp"): "fuzzy-exec-crisp",
    ("fuzzy", "blend"): "fuzzy",
}
EXECUTIONS = ("crisp", "blend")
MEASURES = (("SCT", "sct"), ("success per target", "success"))
VARIATION = "command_variation_per_m"
READING = {
    "above": "higher SCT than conventional",
    "below": "lower SCT than conventional",
    "undecided": "undecided",
}


def _cell(analysis: Analysis, name: str, key: str) -> str:
    v = analysis.variants[name]
    value = v.smoothness.get(VARIATION) if key == VARIATION else getattr(v.scores, key)
    return format_seeded_interval(value, v.seeds)


def _contrast(analysis: Analysis, name: str, what: str) -> str:
    comp = analysis.versus_conventional.get(name)
    if comp is None or comp.sct_ratio is None:
        return f"{what} ({name}): no ratio."
    n = comp.seeds
    verdict = READING[interval_side(comp.sct_ratio, 1.0)] if n >= 5 else "n < 5, no verdict"
    mde = comp.sct_inference.mde_ratio if comp.sct_inference is not None else None
    beside = f"; MDE {mde:.2f}" if verdict == "undecided" and mde is not None else ""
    return f"{what} ({name}): SCT ratio to conventional {format_seeded_interval(comp.sct_ratio, n)}, {verdict}{beside}."


def execution_table(analysis: Analysis) -> list[str]:
    """The 2 x 2 table (rows the learning rule, columns the execution rule for each measure) and what
    its contrasts with conventional say; empty where the study lacks a cell."""
    if not all(name in analysis.variants for name in CELLS.values()):
        return []
    labels = [*MEASURES, ("command variation per metre", VARIATION)]
    header = "| learning rule | " + " | ".join(
        f"{label}, {e} execution" for label, _ in labels for e in EXECUTIONS
    )
    lines = [
        "## Learning apart from execution",
        "",
        "The conventional tables run with the fuzzy blend (each active state's greedy action weighted by "
        "membership) and the fuzzy tables run crisply (the dominant state's greedy action): the same trained "
        "policies, no new training. Rows: how the tables were learned; columns: how they are executed. "
        "95 % whole-policy intervals; command variation per metre over the reached legs (lower is smoother).",
        "",
        header + " |",
        "|---|" + "---|" * (len(labels) * len(EXECUTIONS)),
    ]
    for learning in ("conventional", "fuzzy"):
        cells = [_cell(analysis, CELLS[(learning, e)], key) for _, key in labels for e in EXECUTIONS]
        lines.append(f"| {learning} | " + " | ".join(cells) + " |")
    return [
        *lines,
        "",
        "- "
        + _contrast(
            analysis, CELLS[("conventional", "blend")], "Execution alone, the conventional tables blended"
        ),
        "- " + _contrast(analysis, CELLS[("fuzzy", "crisp")], "Learning alone, the fuzzy tables run crisply"),
        "- " + _contrast(analysis, CELLS[("fuzzy", "blend")], "Both, the paper's method"),
        "",
    ]
