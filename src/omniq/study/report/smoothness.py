"""The smoothness lines of report.md: per measure the claim it tests, both methods and the verdict."""

from __future__ import annotations

from omniq.study.analysis.smoothness import MEASURES
from omniq.study.report.formatting import ci, side

VERDICTS = {
    "below": "lower for fuzzy: supports the claim",
    "above": "higher for fuzzy: against the claim",
    "undecided": "no difference at this number of seeds",
}


def verdict(difference: dict[str, float] | None, seeds: int) -> str:
    """What a difference fuzzy - conventional says about the claim (lower is smoother)."""
    if seeds < 2:
        return "a single policy per method, so no interval"
    if difference is None:
        return "undefined for every run"
    return VERDICTS[side(difference, 0.0)]


def smoothness_reading(analysis: dict, method: str = "fuzzy", baseline: str = "conventional") -> list[str]:
    """Generated lines: per measure, the claim it tests, both methods' values and what follows."""
    variants = analysis["variants"]
    difference = analysis["versus_conventional"].get(method, {}).get("smoothness_difference")
    if not difference:
        return []
    seeds = min(variants[method]["seeds"], variants[baseline]["seeds"])
    lines = []
    for m in MEASURES:
        a, b, d = (
            variants[method]["smoothness"][m.key],
            variants[baseline]["smoothness"][m.key],
            difference[m.key],
        )
        lines.append(
            f"- {m.claim}, {m.label} ({m.unit}): {method} {ci(a, 3)}, {baseline} {ci(b, 3)}; "
            f"difference {ci(d, 3, signed=True)}: {verdict(d, seeds)}."
        )
    return lines


def smoothness_table(variants: dict) -> list[str]:
    """Markdown rows: one per method, one column per measure (mean with interval)."""
    header = "| method | " + " | ".join(f"{m.label} ({m.unit})" for m in MEASURES) + " |"
    lines = [header, "|---|" + "---|" * len(MEASURES)]
    for name, v in variants.items():
        if v.get("smoothness"):
            cells = [ci(v["smoothness"][m.key], 3) for m in MEASURES]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines
