"""The tables of `omniq compare`: studies side by side, and pairs of variants of one study."""

from __future__ import annotations

import math
from collections.abc import Sequence

from omniq.study.analysis.comparison import StudyVariant
from omniq.study.analysis.contrasts import MEASURES, Contrasts
from omniq.study.analysis.results import MIN_SEEDS
from omniq.study.report.formatting import format_seeded_interval

STUDY_COLUMNS = (
    "study",
    "variant",
    "seeds",
    "SCT",
    "success",
    "SPL",
    "SCT ratio to conventional",
    "command variation per m",
)


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def studies_table(rows: Sequence[StudyVariant]) -> list[str]:
    """A markdown table, one row per variant of each study ("n < 5" instead of intervals under 5 seeds)."""
    lines = [_row(STUDY_COLUMNS), "|" + "---|" * len(STUDY_COLUMNS)]
    for r in rows:
        ratio, variation = r.sct_ratio, r.command_variation_per_m
        cells = [
            r.study,
            r.variant,
            str(r.seeds) if r.seeds else "-",
            format_seeded_interval(r.sct, r.seeds),
            format_seeded_interval(r.success, r.seeds, 2),
            format_seeded_interval(r.spl, r.seeds),
            format_seeded_interval(ratio, r.seeds, 2) if ratio else "-",
            format_seeded_interval(variation, r.seeds, 2) if variation else "-",
        ]
        lines.append(_row(cells))
    return lines


def _number(value: float) -> str:
    if not math.isfinite(value):
        return "undefined"  # e.g. the command variation of a study without logs
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3f}"


def _header(found: Contrasts) -> str:
    family, smallest = found.family, found.smallest_p
    head = (
        f"Welch 95 % intervals over seeds; Holm over the {family} comparisons below ({len(found.measures)} "
        f"measures x {len(found.pairs)} pairs) of two-sided permutation p-values; each row's size "
        "(rejections of a true null) and interval coverage measured at its seeds on its own values"
    )
    if len(found.measures) < len(MEASURES):
        head = "The study has no learning curves (no checkpoints): its test-set measures alone. " + head
    if found.decidable:
        return head + "."
    return head + (
        f": it cannot reach 0.05 at these seeds (smallest attainable p {smallest:.4f} x {family} "
        f"= {smallest * family:.3f}), so no p-values are printed."
    )


def contrast_tables(found: Contrasts) -> list[str]:
    """One markdown table of A minus B per pair, under a line naming the Holm family."""
    lines = [_header(found)]
    for p in found.pairs:
        lines += ["", f"{p.a} against {p.b}, {p.seeds} seeds a side:", ""]
        head = f"| measure | {p.a} | {p.b} | {p.a} minus {p.b} | Holm p | size, coverage at n |"
        lines += [head, "|---|---:|---:|---|---:|---|"]
        for m in p.measures:
            d = m.interval
            if not p.reliable or d is None:
                cells = f"{_number(m.difference)} (n < {MIN_SEEDS})", "-", "-"
            else:
                p_text = f"{m.holm_p:.3f}" if found.decidable else "-"
                measured = "-" if m.size_at_n is None else f"{m.size_at_n:.3f}, {m.coverage_at_n:.3f}"
                cells = f"{_number(d.point)} [{_number(d.low)}, {_number(d.high)}]", p_text, measured
            lines.append(_row([m.measure, _number(m.mean_a), _number(m.mean_b), *cells]))
    return lines
