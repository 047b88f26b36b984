"""The smoothness lines of report.md: per measure the claim it tests, both methods and the verdict."""

from __future__ import annotations

from omniq.study.analysis.results import MIN_SEEDS, Analysis, interval_side
from omniq.study.analysis.smoothness import ALPHA, MEASURES, Measure
from omniq.study.analysis.statistics import Interval
from omniq.study.report.formatting import format_seeded_interval

VERDICTS = {
    "below": "lower for fuzzy: supports the claim",
    "above": "higher for fuzzy: against the claim",
    "undecided": "no difference at this number of seeds",
}


def verdict(difference: Interval | None, seeds: int) -> str:
    """What a difference fuzzy - conventional says about the claim (lower is smoother)."""
    if seeds < MIN_SEEDS:
        return f"fewer than {MIN_SEEDS} policies per method, so no verdict"
    if difference is None:
        return "undefined for every run"
    return VERDICTS[interval_side(difference, 0.0)]


def _decided(analysis: Analysis, method: str, key: str) -> str:
    comparison = analysis.versus_conventional.get(method)
    holm = (comparison.smoothness_holm or {}) if comparison else {}
    p = holm.get(key)
    family = comparison.smoothness_family if comparison else None
    if p is None or (family is not None and not family.decidable):  # undecidable p-values: not printed
        return ""
    return f" (Holm-corrected p = {p:.3f}: {'decided' if p <= ALPHA else 'not decided'})"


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
        f"- {m.claim}, {m.label} ({m.unit}; {'threshold-free' if m.threshold_free else 'threshold-based'}): "
        f"{method} {format_seeded_interval(ours.smoothness[m.key], ours.seeds)}, {baseline} {format_seeded_interval(theirs.smoothness[m.key], theirs.seeds)}; "
        f"difference {format_seeded_interval(difference[m.key], seeds, signed=True)}: {verdict(difference[m.key], seeds)}"
        f"{_decided(analysis, method, m.key) if seeds >= MIN_SEEDS else ''}."
        for m in MEASURES
    ]


def smoothness_table(
    analysis: Analysis, measures: tuple[Measure, ...] = MEASURES, missed: bool = False
) -> list[str]:
    """Markdown rows: one per method, one column per measure (mean with interval)."""
    header = "| method | " + " | ".join(f"{m.label} ({m.unit})" for m in measures) + " |"
    kinds = (
        "| |"
        + " | ".join("threshold-free" if m.threshold_free else "threshold-based" for m in measures)
        + " |"
    )
    lines = [header, "|---|" + "---|" * len(measures), kinds]
    for name, v in analysis.variants.items():
        values = v.smoothness_missed_legs if missed else v.smoothness
        if values:
            lines.append(
                f"| {name} | "
                + " | ".join(
                    format_seeded_interval(values.get(m.key), 0 if name == "oracle" else v.seeds, 3)
                    for m in measures
                )
                + " |"
            )
    return lines
