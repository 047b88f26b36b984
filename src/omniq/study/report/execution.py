"""The learning x execution table of report.md: which of the fuzzy method's two parts, its learning
rule or its blended execution, moves SCT, success and the command's variation.

The four cells are four variants of one study: conventional (conventional tables, crisp execution),
fuzzy (fuzzy tables, blended), and the two evaluation-only variants that run one method's trained
tables by the other's execution rule (`omniq.study.design.study.EXECUTION`): conventional-exec-blend
and fuzzy-exec-crisp. Each cell has its whole-policy interval; each ratio to conventional the
study's comparison (`omniq.study.analysis.inference`). The same tables under the two rules are paired
by seed (`omniq.study.analysis.paired`): the table's last lines give each evaluation-only variant
against its tables' own execution, with the sign-flip test and the paired interval.
"""

from __future__ import annotations

from omniq.study.analysis.results import MIN_SEEDS, Analysis, PairedComparison, interval_side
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


def _paired(name: str, pair: PairedComparison) -> str:
    """One paired row: the tables, the two rules, the ratio, p, size and coverage at n, MDE."""
    inference = pair.inference
    p = "-" if pair.sct_p_value is None else f"{pair.sct_p_value:.4f}"
    measured = (
        "-"
        if inference.size_at_n is None
        else f"{inference.size_at_n:.3f}, {'-' if inference.coverage_at_n is None else f'{inference.coverage_at_n:.3f}'}"
    )
    mde = "-" if inference.mde_ratio is None else f"{inference.mde_ratio:.2f}"
    ratio = format_seeded_interval(pair.sct_ratio, pair.pairs)
    return (
        f"| {pair.tables} | {name} over {pair.tables} | {pair.pairs} | {ratio} | {p} | {measured} | {mde} |"
    )


def paired_lines(analysis: Analysis) -> list[str]:
    """The evaluation-only variants against their tables' own execution, paired by seed."""
    if not analysis.execution:
        return []
    procedures = sorted({p.inference.procedure for p in analysis.execution.values() if p.inference.procedure})
    reasons = [f"{n}: {p.inference.reason}." for n, p in analysis.execution.items() if p.inference.reason]
    return [
        "Paired by seed, the same tables under two rules: the ratio of geometric means over seeds of "
        "per-seed SCT (the evaluation-only variant over its tables' own execution), "
        + ("; ".join(procedures) or "no procedure at these seeds")
        + "; size and coverage measured at the pairs on their own per-seed log ratios "
        "(`omniq.study.analysis.calibration`).",
        "",
        "| tables | rule against rule | pairs | SCT ratio, paired [95 % CI] | sign-flip p | size, coverage at n | MDE |",
        "|---|---|---:|---|---:|---|---:|",
        *(_paired(name, pair) for name, pair in analysis.execution.items()),
        "",
        *(f"- {reason}" for reason in reasons),
        *([""] if reasons else []),
    ]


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
        *paired_lines(analysis),
    ]


GAIN = {
    ("above", "above"): "both parts gain on their own",
    ("above", "undecided"): "the gain comes with the blended execution, not the learning rule",
    ("above", "below"): "the gain comes with the blended execution; the learning rule alone loses",
    ("undecided", "above"): "the gain comes with the learning rule, not the blended execution",
    ("below", "above"): "the gain comes with the learning rule; the blended execution alone loses",
}
"""What the two one-part variants' verdicts against conventional say about the method's gain, keyed by
(execution alone, learning alone); any other pair: neither part alone is decided to gain."""


def source_of_gain(analysis: Analysis) -> list[str]:
    """One reading line: which of the method's two parts moves SCT, from the evaluation-only variants'
    ratios to conventional; empty where a cell is missing or has fewer than MIN_SEEDS seeds."""
    blended = analysis.versus_conventional.get(CELLS[("conventional", "blend")])
    crisp = analysis.versus_conventional.get(CELLS[("fuzzy", "crisp")])
    pair = (blended, crisp)
    if any(c is None or c.sct_ratio is None or c.seeds < MIN_SEEDS for c in pair):
        return []
    sides = tuple(interval_side(c.sct_ratio, 1.0) for c in pair)
    gain = GAIN.get(sides, "neither part alone is decided to gain")
    return [
        f"- Learning apart from execution: the conventional tables executed with the blend score "
        f"{format_seeded_interval(blended.sct_ratio, blended.seeds)} times conventional's SCT, the fuzzy "
        f"tables executed crisply {format_seeded_interval(crisp.sct_ratio, crisp.seeds)}: {gain}."
    ]
