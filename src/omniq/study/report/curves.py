"""The learning curves by experience: figure learning_curves_sct.png and report.md's section with the
experience-to-threshold table (`omniq.study.analysis.curves`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from omniq.study.analysis.curves import LATE_SHARE, SCORE_SHARE, SUCCESS_LEVEL, Crossing
from omniq.study.analysis.results import MIN_SEEDS, Analysis
from omniq.study.report.formatting import format_seeded_interval, save_figure

FIGURE = "learning_curves_sct.png"


def curve_figures(analysis: Analysis, out: Path) -> list[Path]:
    """The score and success rate of the validation sets against control steps: per variant the IQM
    over seeds and its 95 % whole-policy band (none without curves)."""
    curves = analysis.curves
    if curves is None or not curves.variants:
        return []
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    axes = fig.subplots(1, 2, sharex=True)
    span = 1.0
    for i, (name, v) in enumerate(curves.variants.items()):
        x = np.array(v.control_steps, dtype=float)
        span = max(span, x[-1] / x[0])
        for ax, points in zip(axes, (v.score, v.success)):
            ax.plot(
                x, [p.point for p in points], color=f"C{i}", marker=".", label=f"{name} ({v.seeds} seeds)"
            )
            ax.fill_between(x, [p.low for p in points], [p.high for p in points], color=f"C{i}", alpha=0.15)
    for ax, label in zip(
        axes, ("validation score (mean SCT, 0-1)", "validation success rate (share of targets)")
    ):
        if span >= 20:
            log_steps_axis(ax)
        ax.set_xlabel("experience (control steps of training)")
        ax.set_ylabel(label)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(True, lw=0.5, alpha=0.5)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="outside lower center", ncols=min(4, len(labels)), fontsize=8, frameon=False
    )
    budget = "" if curves.budget_steps is None else f", budget {curves.budget_steps:,} steps"
    fig.suptitle(f"Learning curves by experience: IQM over seeds, 95 % whole-policy bootstrap band{budget}")
    return [save_figure(fig, out / FIGURE)]


def log_steps_axis(ax) -> None:
    """A log axis of control steps, labelled at 1, 2 and 5 of each decade ("500", "2k"), no minor labels."""
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k" if x >= 1000 else f"{x:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def crossing_cell(crossing: Crossing, seeds: int) -> str:
    """Control steps to a threshold: the checkpoint interval (a, b] it was crossed in; ">= N" where
    censored at the last checkpoint N."""
    steps, last = crossing.steps, crossing.censored_at
    point = f">= {last:,}" if crossing.point_censored else f"({crossing.after:,}, {steps.point:,.0f}]"
    if seeds < MIN_SEEDS:
        return f"{point} (n < {MIN_SEEDS})"
    high = f">= {last:,}" if crossing.high_censored else f"{steps.high:,.0f}"
    return f"{point} [{steps.low:,.0f}, {high}]"


def curves_section(analysis: Analysis) -> list[str]:
    """report.md's learning curves by experience (nothing where no job had checkpoints)."""
    curves = analysis.curves
    if curves is None:
        return []
    every = (
        " at its checkpoints"
        if curves.checkpoint_every is None
        else f" every {curves.checkpoint_every:,} control steps"
    )
    budget = (
        "each training ran to its episode counts (no budget), so each seed's curve ends with it"
        if curves.budget_steps is None
        else f"every training had a budget of {curves.budget_steps:,} control steps"
    )
    lines = [
        "## Learning curves by experience",
        "",
        f"Each policy's greedy policy measured{every} on validation sets {curves.validation_sets[0]}-"
        f"{curves.validation_sets[1]} (score: mean SCT; success: the "
        f"share of targets reached); {budget}. Per variant the IQM over seeds at each checkpoint with a "
        "95 % whole-policy bootstrap interval; experience to {:.0f} % of the variant's own final IQM "
        "score and to an IQM success rate of {:.1f}, known only to the checkpoints that bracket it "
        '("(a, b]": crossed after a, by b), where a resample that never gets there is censored '
        'at the last checkpoint (">="); AUC: the mean score over the checkpoints (the area under the '
        "curve over the experience it spans); late score: each seed's mean over the last {:.0f} % of the "
        "checkpoints (steadier than the last checkpoint alone while training keeps learning). Figure: "
        "`{}`.".format(100 * SCORE_SHARE, SUCCESS_LEVEL, 100 * LATE_SHARE, FIGURE),
        "",
        f"| method | seeds | last checkpoint (steps) | final score | final success | steps to "
        f"{100 * SCORE_SHARE:.0f} % of final score | steps to success {SUCCESS_LEVEL:.1f} | AUC (score) | "
        "late score |",
        "|---|---:|---:|---|---|---|---|---|---|",
    ]
    notes = []
    for name, v in curves.variants.items():
        lines.append(
            f"| {name} | {v.seeds} | {v.control_steps[-1]:,} | {format_seeded_interval(v.score[-1], v.seeds, 3)} | "
            f"{format_seeded_interval(v.success[-1], v.seeds, 3)} | {crossing_cell(v.to_score_90, v.seeds)} | "
            f"{crossing_cell(v.to_success_90, v.seeds)} | {format_seeded_interval(v.auc, v.seeds, 3)} | "
            f"{format_seeded_interval(v.late, v.seeds, 3)} |"
        )
        if v.truncated:
            notes.append(
                f"- {name}: the seeds' curves have {', '.join(map(str, v.seed_points))} checkpoints; all "
                f"are cut to the shortest ({len(v.control_steps)})."
            )
    notes += [f"- {name}: left out ({why})." for name, why in curves.skipped.items()]
    return [*lines, *([""] + notes if notes else []), ""]


STATES_FIGURE = "learning_cost_by_states.png"
SMOOTHNESS_KEY = "command_variation_per_m"  # the threshold-free measure of "abrupt transitions of action"


def _by_states(analysis: Analysis) -> dict[str, list[tuple[int, str]]]:
    """The variants with curves grouped by learner ("crisp-64" and "crisp-256" are one: the name
    before its state count), each group's (states, variant) in order of states; {} unless the curves
    span at least two state counts (the resolution study)."""
    curves = analysis.curves
    if curves is None:
        return {}
    groups: dict[str, list[tuple[int, str]]] = {}
    for name in curves.variants:
        states = analysis.variants[name].n_states
        if states is not None:
            head, _, tail = name.rpartition("-")
            groups.setdefault(head if tail.isdigit() else name, []).append((states, name))
    counts = {states for group in groups.values() for states, _ in group}
    return {k: sorted(g) for k, g in groups.items()} if len(counts) > 1 else {}


def states_section(analysis: Analysis) -> list[str]:
    """report.md's learning cost against the number of states (the resolution study): per variant its
    final validation score, test-set SCT, command variation per metre and experience to the thresholds,
    all from the same budget; nothing unless the curves span several state counts."""
    groups = _by_states(analysis)
    if not groups:
        return []
    curves = analysis.curves
    lines = [
        "## Learning cost against the number of states",
        "",
        "The paper's motivation: crisp Q-learning needs fine states to avoid abrupt actions, and learning "
        "slows as states are added. Every variant here trained on the same budget of experience; the final "
        "score and the thresholds are those of the learning curves above, the SCT that of the test sets, "
        "the smoothness the threshold-free command variation per metre of the reached legs (lower is "
        f"smoother). Figure: `{STATES_FIGURE}`.",
        "",
        "| method | states | seeds | final score | SCT on the test sets | command variation per metre | "
        f"steps to {100 * SCORE_SHARE:.0f} % of final score | steps to success {SUCCESS_LEVEL:.1f} | AUC | "
        "late score |",
        "|---|---:|---:|---|---|---|---|---|---|---|",
    ]
    for group in groups.values():
        for states, name in group:
            v, curve = analysis.variants[name], curves.variants[name]
            lines.append(
                f"| {name} | {states} | {curve.seeds} | {format_seeded_interval(curve.score[-1], curve.seeds, 3)} | "
                f"{format_seeded_interval(v.scores.sct, v.seeds, 3)} | {format_seeded_interval(v.smoothness.get(SMOOTHNESS_KEY), v.seeds, 2)} | "
                f"{crossing_cell(curve.to_score_90, curve.seeds)} | "
                f"{crossing_cell(curve.to_success_90, curve.seeds)} | {format_seeded_interval(curve.auc, curve.seeds, 3)} | "
                f"{format_seeded_interval(curve.late, curve.seeds, 3)} |"
            )
    return [*lines, ""]


def states_figures(analysis: Analysis, out: Path) -> list[Path]:
    """Final validation score, command variation per metre and experience to success 0.9 against the
    number of states (log axis), a line per learner with 95 % whole-policy intervals; none unless the
    curves span several state counts."""
    groups = _by_states(analysis)
    if not groups:
        return []
    curves = analysis.curves
    fig = Figure(figsize=(13, 4), layout="constrained")
    axes = fig.subplots(1, 3)
    for i, (learner, group) in enumerate(groups.items()):
        states = [s for s, _ in group]
        panels = (
            [curves.variants[n].score[-1] for _, n in group],
            [analysis.variants[n].smoothness.get(SMOOTHNESS_KEY) for _, n in group],
            [curves.variants[n].to_success_90.steps for _, n in group],
        )
        for ax, values in zip(axes, panels):
            kept = [(s, v) for s, v in zip(states, values) if v]
            if kept:
                x = np.array([s for s, _ in kept], dtype=float)
                point = np.array([v.point for _, v in kept])
                bars = np.array([[v.point - v.low for _, v in kept], [v.high - v.point for _, v in kept]])
                ax.errorbar(x, point, yerr=bars, color=f"C{i}", marker="o", capsize=3, label=learner)
    titles = (
        "final validation score (mean SCT)",
        "command variation per metre (lower: smoother)",
        f"control steps to success {SUCCESS_LEVEL:.1f} (censored at the budget)",
    )
    units = ("SCT (0-1)", "unit actions per m", "control steps")
    counts = sorted({s for group in groups.values() for s, _ in group})
    for ax, title, unit in zip(axes, titles, units):
        ax.set_ylabel(unit)
        ax.set_xscale("log", base=2)
        ax.set_xticks(counts, [str(c) for c in counts])
        ax.set_xlabel("states (count)")
        if not ax.lines:
            ax.text(0.5, 0.5, "no logged paths (--no-log)", ha="center", transform=ax.transAxes)
        ax.set_title(title, fontsize=10)
        ax.grid(True, lw=0.5, alpha=0.5)
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(
            handles, labels, loc="outside lower center", ncols=min(4, len(labels)), fontsize=8, frameon=False
        )
    budget = "" if curves.budget_steps is None else f" at a budget of {curves.budget_steps:,} control steps"
    fig.suptitle(f"Learning cost against the number of states{budget}: IQM over seeds, 95 % intervals")
    return [save_figure(fig, out / STATES_FIGURE)]
