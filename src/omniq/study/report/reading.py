"""The "Reading" of report.md: generated lines on what agrees with the paper and what does not."""

from __future__ import annotations

from omniq.study.analysis.results import MIN_SEEDS, Analysis, Comparison, interval_side
from omniq.study.analysis.scores import SUBSAMPLE_SIZE
from omniq.study.report.execution import source_of_gain
from omniq.study.report.formatting import format_interval, format_seeded_interval
from omniq.study.report.smoothness import smoothness_reading

SPEED_VERDICTS = {
    "below": "faster than conventional Q-learning, as in the paper",
    "above": "slower than conventional Q-learning, unlike the paper",
    "undecided": "not distinguishable from conventional Q-learning at this number of seeds",
}
BLENDS = {
    "literal": "a_F of eq. (2) used literally, so a blend of unit actions is slower than one full "
    "action and opposite actions cancel",
    "max-component": "a_F rescaled until its largest component is full speed, so blended diagonals "
    "run up to 1.41 times faster than any single action",
}


SCT_VERDICTS = {
    "above": "scores higher than conventional Q-learning, as the paper claims",
    "below": "scores lower than conventional Q-learning, unlike the paper's claim",
    "undecided": "is not distinguishable from conventional Q-learning at this number of seeds",
}


def _sct_lines(analysis: Analysis, f: Comparison) -> list[str]:
    """The failure-inclusive verdict, on the paper's sets and on the generated ones."""
    if f.sct_ratio is None:
        return []
    if f.seeds < MIN_SEEDS:
        return [
            f"- SCT of fuzzy over conventional: {format_seeded_interval(f.sct_ratio, f.seeds)}: too few seeds for a verdict."
        ]
    fuzzy, conventional = analysis.variants["fuzzy"].scores, analysis.variants["conventional"].scores
    verdict = interval_side(f.sct_ratio, 1.0)
    mde = None if f.sct_inference is None else f.sct_inference.mde_ratio
    ruled_out = (
        f"; with 80 % power it could have decided a ratio of {mde:.2f} or more (its minimum detectable effect)"
        if verdict == "undecided" and mde is not None
        else ""
    )
    p_value = "" if f.sct_p_value is None else f", permutation p = {f.sct_p_value:.4f}"
    lines = [
        f"- Failures counted (mean SCT, success weighted by completion time): the paper's method "
        f"{SCT_VERDICTS[verdict]}: fuzzy {format_interval(fuzzy.sct, 3)}, conventional "
        f"{format_interval(conventional.sct, 3)}, ratio {format_interval(f.sct_ratio, 3)}{p_value} on the "
        f"paper's four sets{ruled_out}."
    ]
    if f.generated is not None:
        lines.append(
            f"- On the generated test sets (policies and sets resampled): ratio {format_interval(f.generated.sct_ratio, 3)}: "
            f"fuzzy {SCT_VERDICTS[interval_side(f.generated.sct_ratio, 1.0)]}."
        )
    return lines


def _elapsed_line(f: Comparison) -> str:
    """The secondary verdict, on elapsed time normalised by the oracle's."""
    if f.seeds < MIN_SEEDS:
        return (
            f"- On elapsed time, ratio fuzzy/conventional of the normalised IQM {format_seeded_interval(f.ratio_normalised_iqm, f.seeds)}: "
            "too few seeds for a verdict."
        )
    return (
        f"- On elapsed time (a miss costs its full limit), the paper's method is "
        f"{SPEED_VERDICTS[interval_side(f.ratio_normalised_iqm, 1.0)]}: ratio fuzzy/conventional of the normalised IQM "
        f"(time over the oracle's, per set) {format_interval(f.ratio_normalised_iqm, 3)}; P(fuzzy faster) = {format_interval(f.p_better)} "
        "(whole-policy bootstrap)."
    )


def _headline(analysis: Analysis, f: Comparison) -> list[str]:
    """The paper's method against conventional: the verdict, the paper's line, enough seeds?"""
    lines = [
        *_sct_lines(analysis, f),
        _elapsed_line(f),
        f"- Against the paper's Tables VII-VIII (ratio of means of raw seconds): ours "
        f"{f.ratio_of_means:.3f}, the paper's {analysis.paper.ratio_of_means:.3f}.",
    ]
    five = f.five_seed_ratio_of_means
    if five is not None:
        lines.append(
            f"- With {SUBSAMPLE_SIZE} policies per method, as in the paper, the ratio of means ranges from "
            f"{five.p5:.3f} to {five.p95:.3f} (5th-95th percentile of random 5-seed groups); "
            f"{five.share_not_faster:.0%} of such groups would not have found fuzzy faster."
        )
    else:
        lines.append(
            f"- Are {analysis.variants['fuzzy'].seeds} seeds enough? The interval above is the answer at this "
            f"size; how much {SUBSAMPLE_SIZE}-seed studies scatter needs more seeds (30 per method "
            "adds the spread of random 5-seed groups here)."
        )
    return lines


def _blends(analysis: Analysis) -> list[str]:
    """Each other blend of fuzzy and FQL beside the fixed-speed one."""
    vs, lines = analysis.versus_conventional, []
    for method in ("fuzzy", "fql"):
        for blend, how in BLENDS.items():
            name = f"{method}-{blend}"
            if name in vs and method in vs:
                seeds = analysis.variants[name].seeds
                lines.append(
                    f"- {name} ({how}): SCT ratio to conventional {format_seeded_interval(vs[name].sct_ratio, seeds)}, normalised "
                    f"time ratio {format_seeded_interval(vs[name].ratio_normalised_iqm, seeds)} ({seeds} seeds), against "
                    f"{format_seeded_interval(vs[method].sct_ratio, vs[method].seeds)} and {format_seeded_interval(vs[method].ratio_normalised_iqm, vs[method].seeds)} "
                    "with the fixed-speed blend (a_F rescaled to the length of one action)."
                )
    if "fql" in vs:
        lines.append(
            f"- Classic FQL (every active state updated): ratio {format_interval(vs['fql'].ratio_normalised_iqm, 3)}, "
            f"P(faster than conventional) = {format_interval(vs['fql'].p_better)}."
        )
    return lines


def _success_and_bound(analysis: Analysis) -> tuple[list[str], list[str]]:
    """The share of complete runs per method; the oracle against the best bounded learner."""
    learned = {n: v for n, v in analysis.variants.items() if n != "oracle"}
    rates = {n: v.scores.complete_runs.point for n, v in learned.items()}
    success = []
    if rates:
        worst = min(rates, key=rates.get)
        success.append(
            "- Runs that reached all targets: "
            + ", ".join(f"{n} {r:.0%}" for n, r in rates.items())
            + f". Missed targets count with the full time limit, so {worst} pays most for them."
        )
    oracle = analysis.variants["oracle"].mean
    bounded = {n: v.mean for n, v in learned.items() if not n.endswith("-max-component")}
    bound = []
    if bounded:
        best = min(bounded, key=bounded.get)
        relation = "below" if oracle < bounded[best] else "NOT below"
        bound.append(
            f"- The oracle (straight-line pursuit at full speed, turning at the same time) needs "
            f"{oracle:.1f} s per test set on average, {relation} the best learned mean ({best}, "
            f"{bounded[best]:.1f} s) of the variants that never translate faster than one action."
        )
    return success, bound


def reading(analysis: Analysis) -> list[str]:
    """A short, generated reading of what agrees with the paper and what does not."""
    fuzzy = analysis.versus_conventional.get("fuzzy")
    success, bound = _success_and_bound(analysis)
    return [
        *(_headline(analysis, fuzzy) if fuzzy else []),
        *source_of_gain(analysis),
        *_blends(analysis),
        *success,
        *smoothness_reading(analysis),
        *bound,
        "- Absolute seconds differ from the paper's (another robot, another arena, other speeds); the "
        "ratio, the smoothness and the spread over seeds are what compare.",
    ]


def verdict_lines(analysis: Analysis) -> list[str]:
    """The paper's claim in a few words, for the top of report.html: the failure-inclusive (SCT)
    verdict of fuzzy against conventional, else the elapsed-time one, else why there is none."""
    fuzzy = analysis.versus_conventional.get("fuzzy")
    if fuzzy is None:
        return ["- No verdict on the paper's claim: the study has no fuzzy and conventional pair to compare."]
    return [*(_sct_lines(analysis, fuzzy) or [_elapsed_line(fuzzy)]), *source_of_gain(analysis)]
