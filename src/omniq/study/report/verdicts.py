"""The verdict tables of report.md: failure-inclusive scores (SCT, SPL, success per target) on the
paper's sets and on the generated ones, both protocols, and speed apart from failure."""

from __future__ import annotations

from omniq.study.analysis.inference import ALPHA
from omniq.study.analysis.results import MIN_SEEDS, Analysis, Comparison, Scores, interval_side
from omniq.study.report.formatting import format_calibrated, format_seeded_interval


def _ratio(comparison: Comparison | None, seeds: int) -> str:
    """The SCT ratio with its interval, and beside an undecided one the smallest ratio the study could
    have decided with 80 % power (its minimum detectable effect)."""
    if comparison is None or comparison.sct_ratio is None:
        return "-"
    text = format_seeded_interval(comparison.sct_ratio, seeds)
    if seeds < MIN_SEEDS or interval_side(comparison.sct_ratio, 1.0) != "undecided":
        return text
    inference = comparison.sct_inference
    mde = None if inference is None else inference.mde_ratio
    return f"{text}; undecided, " + ("no ratio decidable" if mde is None else f"MDE {mde:.2f}")


def procedure_lines(analysis: Analysis) -> list[str]:
    """Which procedure gave each comparison's SCT ratio and p-value, and the size and coverage measured
    at its seeds on its own per-seed scores, with its minimum detectable effect."""
    lines, procedures = [], []
    for name, comp in analysis.versus_conventional.items():
        inference = comp.sct_inference
        if inference is None:
            continue
        if inference.procedure is None:
            lines.append(f"- {name}: {inference.reason}.")
            continue
        if inference.procedure not in procedures:
            procedures.append(inference.procedure)
        p = "-" if comp.sct_p_value is None else f"{comp.sct_p_value:.4f}"
        coverage = "-" if inference.coverage_at_n is None else f"{inference.coverage_at_n:.3f}"
        mde = "none" if inference.mde_ratio is None else f"{inference.mde_ratio:.3f}"
        lines.append(
            f"- {name}: p = {p}{'' if inference.procedure == procedures[0] else f' ({inference.procedure})'}; size "
            f"{inference.size_at_n:.3f}, coverage {coverage}, MDE {mde}"
            + (f" ({inference.reason})" if inference.reason else "")
            + "."
        )
    if not lines:
        return []
    return [
        "Against conventional, the SCT ratio and difference (`omniq.study.analysis.inference`): "
        + ("; ".join(procedures) or "none computed")
        + f". Size (rejections of a true null at nominal {ALPHA}: conventional's and the variant's seeds "
        "pooled and relabelled) and coverage (of the ratio's 95 % interval) measured at the comparison's "
        "seeds on its own per-seed scores (`omniq.study.analysis.calibration`); MDE: the smallest ratio it "
        "decides with 80 % power.",
        "",
        *lines,
        "",
    ]


def bootstrap_lines(analysis: Analysis) -> list[str]:
    """The size and coverage measured at each comparison's seeds of its percentile bootstraps (the
    normalised IQM ratio and P(faster)), one line."""
    parts = [
        f"{name} {format_calibrated(comp.ratio_normalised_iqm_calibration)} (ratio), "
        f"{format_calibrated(comp.p_better_calibration)} (P)"
        for name, comp in analysis.versus_conventional.items()
        if comp.ratio_normalised_iqm_calibration is not None
        and comp.ratio_normalised_iqm_calibration.size_at_n is not None
    ]
    if not parts:
        return []
    return [
        "",
        "The ratio and P(faster) are percentile bootstraps over whole policies; their size and coverage, "
        "measured at each comparison's seeds on its own scores (`omniq.study.analysis.calibration`; "
        "nominal 0.05 and 0.95): " + "; ".join(parts) + ".",
    ]


def headline_table(analysis: Analysis) -> list[str]:
    """Per variant: mean SCT with IQM and median, success per target, SPL, against conventional;
    then the same on the generated sets."""
    lines = [
        "## Headline: success weighted by completion time (SCT), failures counted",
        "",
        "Per leg (a target from its appearance until reached or missed): SCT = S t* / max(t, t*) and "
        "SPL = S l / max(p, l), with S success within the per-target limit, t* a lower bound on the time "
        "to reach the goal from where the leg began (the drive's ramp and top speeds), l the distance into "
        "the goal radius and p the path driven (`omniq.task.legs`, docs/measures.md: Scores that count failures). A missed "
        "target scores 0, so nothing is trimmed away. Mean over seeds x the paper's four sets, 95 % "
        'whole-policy bootstrap interval; "n < 5" where a variant has fewer than 5 seeds. The ratio to '
        "conventional is of mean SCT (above 1: better), the difference too, per seed: Welch t intervals "
        "(the ratio's on the log scale), p-values from a permutation test, listed below the table; "
        "beside an undecided ratio the minimum detectable effect (MDE): the smallest ratio this study "
        "could have decided with 80 % power from its own variance.",
        "",
        "| method | seeds | SCT [95 % CI] | SCT IQM | SCT median | success per target | SPL "
        "| SCT ratio to conventional | SCT difference |",
        "|---|---:|---|---|---|---|---|---|---|",
    ]
    for name, v in analysis.variants.items():
        s, comp = v.scores, analysis.versus_conventional.get(name)
        if s.sct is None:
            continue
        n = 0 if name == "oracle" else s.seeds
        difference = (
            "-"
            if comp is None or comp.sct_difference is None
            else format_seeded_interval(comp.sct_difference, n, signed=True)
        )
        lines.append(
            f"| {name} | {n} | {format_seeded_interval(s.sct, n)} | {format_seeded_interval(s.sct_iqm, n)} | {format_seeded_interval(s.sct_median, n)} | "
            f"{format_seeded_interval(s.success, n)} | {format_seeded_interval(s.spl, n)} | {_ratio(comp, n)} | {difference} |"
        )
    return [*lines, "", *procedure_lines(analysis), *_generated_table(analysis), *_protocol_table(analysis)]


def _generated_table(analysis: Analysis) -> list[str]:
    rows = []
    for name, v in analysis.variants.items():
        g, comp = v.generated, analysis.versus_conventional.get(name)
        if g is None:
            continue
        versus = comp.generated if comp is not None else None
        n = 0 if name == "oracle" else g.seeds
        rows.append(
            f"| {name} | {g.seeds} | {format_seeded_interval(g.sct, n)} | {format_seeded_interval(g.success, n)} | {format_seeded_interval(g.spl, n)} | "
            + ("-" if versus is None else format_seeded_interval(versus.sct_ratio, n))
            + f" | {format_calibrated(None if versus is None else versus.sct_ratio_calibration)} |"
        )
    if not rows:
        return []
    sets = next(v.generated.sets for v in analysis.variants.values() if v.generated is not None)
    return [
        f"On {sets} generated test sets (`omniq targets`, seed 1; drawn once, nobody tuned to them), final "
        "policies, 20 s limit; intervals resample the sets as well as the policies (two-way bootstrap: a "
        "comparison draws each method's policies independently and one set of sets for both; its size and "
        "coverage measured at the comparison's seeds, sets drawn too, `omniq.study.analysis.calibration`):",
        "",
        "| method | seeds | SCT [95 % CI] | success per target | SPL | SCT ratio to conventional "
        "| size, coverage at n |",
        "|---|---:|---|---|---|---|---|",
        *rows,
        "",
    ]


def _protocol_table(analysis: Analysis) -> list[str]:
    protocol = analysis.paper_protocol
    rows = []
    for name, s in protocol.variants.items():
        if s.sct is None:
            continue
        rows.append(
            f"| {name} | {s.seeds} | {format_seeded_interval(s.sct, s.seeds)} | {format_seeded_interval(s.success, s.seeds)} | {format_seeded_interval(s.spl, s.seeds)} | "
            f"{_ratio(protocol.versus_conventional.get(name), s.seeds)} |"
        )
    if not rows:
        return []
    return [
        "The paper's protocol (the same policies at the end of the curriculum, before the continuation):",
        "",
        "| method | seeds | SCT [95 % CI] | success per target | SPL | SCT ratio to conventional |",
        "|---|---:|---|---|---|---|",
        *rows,
        "",
    ]


def _slowness_row(name: str, s: Scores, long) -> str:
    legs = "-" if s.legs is None else f"{s.reached_legs}/{s.legs}"
    longer = (
        "-"
        if long is None
        else f"{long.misses} in {long.runs} runs; {long.recovered} of them reached at {long.limit_s:.0f} s"
        + (f" ({long.new_misses} others missed there)" if long.new_misses else "")
    )
    return f"| {name} | {legs} | {format_seeded_interval(s.time_over_least, 0 if name == 'oracle' else s.seeds)} | {longer} |"


def slowness_table(analysis: Analysis) -> list[str]:
    """Speed over reached legs only, and what the longer limit makes of the misses, both protocols."""
    rows = [
        _slowness_row(name, v.scores, v.long_limit)
        for name, v in analysis.variants.items()
        if v.scores.legs is not None
    ]
    protocol = analysis.paper_protocol
    first = [
        _slowness_row(f"{name}, curriculum only", s, protocol.long_limit.get(name))
        for name, s in protocol.variants.items()
        if s.legs is not None
    ]
    if not rows:
        return []
    return [
        "## Slowness apart from failure",
        "",
        "Time over t* is the mean over *reached* legs only (1 = as fast as the drive allows; a claim about "
        "speed rests on these legs, whose count is given). The runs that missed a target at the 20 s limit "
        "were run again with a longer per-target limit (the policy and the physics are deterministic, so a "
        "run without a miss is the same at both, and one with a miss the same up to it): how many of the "
        "missed targets were slow successes; after the first miss the longer run diverges and may miss "
        "a target the first reached.",
        "",
        "| method | reached legs / legs | time over t*, reached legs | misses at 20 s; reached at the longer limit |",
        "|---|---|---|---|",
        *rows,
        *first,
        "",
    ]
