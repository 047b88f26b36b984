"""The smoothness lines of report.md: per measure the claim it tests, both methods and the verdict."""

from __future__ import annotations

from omniq.study.analysis.results import Analysis
from omniq.study.analysis.smoothness import MEASURES
from omniq.study.analysis.statistics import Interval
from omniq.study.report.formatting import ci, side

VERDICTS = {
    "below": "lower for fuzzy: supports the claim",
    "above": "higher for fuzzy: against the claim",
    "undecided": "no difference at this number of seeds",
}


def verdict(difference: Interval | None, seeds: int) -> str:
    """What a difference fuzzy - conventional says about the claim (lower is smoother)."""
    if seeds < 2:
        return "a single policy per method, so no interval"
    if difference is None:
        return "undefined for every run"
    return VERDICTS[side(difference, 0.0)]


def smoothness_reading(
    analysis: Analysis, method: str = "fuzzy", baseline: str = "conventional"
) -> list[str]:
    """Generated lines: per measure, the claim it tests, both methods' values and what follows."""
    comparison = analysis.versus_conventional.get(method)
    difference = comparison.smoothness_difference if comparison else None
    if not difference:
        return []
    ours, theirs = analysis.variants[method], analysis.variants[baseline]
    seeds = min(ours.seeds, theirs.seeds)
    return [
        f"- {m.claim}, {m.label} ({m.unit}): {method} {ci(ours.smoothness[m.key], 3)}, "
        f"{baseline} {ci(theirs.smoothness[m.key], 3)}; difference {ci(difference[m.key], 3, signed=True)}: "
        f"{verdict(difference[m.key], seeds)}."
        for m in MEASURES
    ]


def smoothness_table(analysis: Analysis) -> list[str]:
    """Markdown rows: one per method, one column per measure (mean with interval)."""
    header = "| method | " + " | ".join(f"{m.label} ({m.unit})" for m in MEASURES) + " |"
    lines = [header, "|---|" + "---|" * len(MEASURES)]
    for name, v in analysis.variants.items():
        if v.smoothness:
            lines.append(f"| {name} | " + " | ".join(ci(v.smoothness[m.key], 3) for m in MEASURES) + " |")
    return lines
