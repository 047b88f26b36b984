"""report.md: the paper's Tables V-VIII made on physics, beside the paper's numbers, with statistics."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omniq.files import write_text
from omniq.learning.agents import greedy_names
from omniq.learning.fuzzy import FuzzyPartition
from omniq.study.analysis.results import Analysis
from omniq.study.analysis.smoothness import ALPHA, MEASURES, MISSED_LEGS
from omniq.study.analysis.summary import PAPER
from omniq.study.base.records import JobRecord, RunSummary, StudyRecord
from omniq.study.report.curves import curves_section, states_section
from omniq.study.report.execution import execution_table
from omniq.study.report.formatting import format_seeded_interval
from omniq.study.report.reading import reading
from omniq.study.report.smoothness import smoothness_table
from omniq.study.report.verdicts import bootstrap_lines, headline_table, slowness_table
from omniq.task.policy_table import action_table

TABLE_POLICIES = 5  # columns of the policy tables, as in the paper


def _num(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _policy_table(runs: list[JobRecord]) -> list[str]:
    runs = [r for r in runs if r.training][:TABLE_POLICIES]
    columns = [greedy_names(r.training.greedy_actions) for r in runs]
    return action_table([f"seed {r.seed}" for r in runs], columns, FuzzyPartition())


def _elapsed_table(runs: list[JobRecord], sets: list[str], paper: list[list[float]] | None) -> list[str]:
    shown = runs[:TABLE_POLICIES]  # the average is over every seed
    header = "| | " + " | ".join(f"seed {r.seed}" for r in shown) + " | average |"
    if paper is not None:
        header += " paper average |"
    lines = [header, "|---|" + "---:|" * (len(shown) + 1 + (paper is not None))]
    for k, name in enumerate(sets):
        values = [r.sets[k].elapsed_s for r in runs]
        cells = [
            f"{r.sets[k].elapsed_s:.1f}"
            + (
                ""
                if r.sets[k].reached == r.sets[k].targets
                else f" ({r.sets[k].reached}/{r.sets[k].targets})"
            )
            for r in shown
        ]
        row = f"| {name} (s) | " + " | ".join(cells) + f" | {np.mean(values):.1f} |"
        if paper is not None:
            row += f" {np.mean(paper[k]):.1f} |" if k < len(paper) else " |"
        lines.append(row)
    return lines


def _header(study: StudyRecord, analysis: Analysis) -> list[str]:
    seeds = ", ".join(f"{n} {v.seeds}" for n, v in analysis.variants.items() if n != "oracle")
    workers = study.config.get("workers") if study.engine is None else study.engine.workers
    return [
        "# omniq: the paper's study on physics",
        "",
        f"Seeds per method: {seeds}; test sets {', '.join(analysis.test_sets)}; study wall time "
        f"{study.wall_time_s / 60:.1f} min on {workers} worker(s). Every number below is in "
        "`results.json`, with the MCAP log of every test run.",
        *engine_lines(study.engine),
        "",
    ]


def _methods_table(analysis: Analysis) -> list[str]:
    lines = [
        "## Elapsed time per method (secondary: a missed target costs its full limit; all seeds x test sets)",
        "",
        "Normalised = elapsed time over the oracle's on the same test set (1 = the oracle). IQM = "
        "interquartile mean over seeds x test sets. Every interval is a 95 % percentile bootstrap over "
        "whole policies (a resampled seed brings all its test sets). P(faster) = probability that a run "
        "of the method is faster than a conventional one on the same test set. Raw seconds: the mean "
        "here and the per-set tables below.",
        "",
        "| method | states | normalised IQM [95 % CI] | ratio to conventional (normalised IQM) "
        "| P(faster than conventional) | runs with all targets | targets reached | mean (s) "
        "| training episodes (curriculum) |",
        "|---|---:|---|---|---|---|---|---:|---|",
    ]
    for name, v in analysis.variants.items():
        comp, t = analysis.versus_conventional.get(name), v.training
        n = 0 if name == "oracle" else v.seeds
        lines.append(
            f"| {name} | {v.n_states or '-'} | {format_seeded_interval(v.scores.normalised_iqm, n)} | "
            f"{format_seeded_interval(comp.ratio_normalised_iqm, n) if comp else '-'} | {format_seeded_interval(comp.p_better, n, 2) if comp else '-'} | "
            f"{format_seeded_interval(v.scores.complete_runs, n, 2)} | {format_seeded_interval(v.scores.targets_reached, n, 2)} | {v.mean:.1f} | "
            + (f"{t.episodes_mean:.0f} ({t.curriculum_episodes_mean:.0f})" if t else "-")
            + " |"
        )
    paper = analysis.paper
    return [
        *lines,
        *bootstrap_lines(analysis),
        *protocol_lines(analysis),
        "",
        f"Paper (5 policies each): conventional {paper.conventional.mean:.1f} s, fuzzy "
        f"{paper.fuzzy.mean:.1f} s on average; ratio {paper.ratio_of_means:.3f}; "
        f"P(fuzzy faster) computed from its Tables VII-VIII: {paper.p_better:.2f}.",
        "",
    ]


def _per_set_table(analysis: Analysis) -> list[str]:
    sets = analysis.test_sets
    lines = [
        "## Elapsed time per test set: mean ± std (min-max) over seeds",
        "",
        "| method | " + " | ".join(sets) + " | missed targets |",
        "|---|" + "---|" * (len(sets) + 1),
    ]
    for name, v in analysis.variants.items():
        spread = zip(v.mean_per_set, v.std_per_set, v.min_per_set, v.max_per_set)
        cells = [f"{m:.1f} ± {sd:.1f} ({lo:.1f}-{hi:.1f})" for m, sd, lo, hi in spread]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {v.missed_targets} |")
    return [*lines, ""]


def _paper_tables(runs: dict[str, list[JobRecord]], sets: list[str]) -> list[str]:
    """Tables V-VIII (policies, elapsed times) and the elapsed time of every other variant."""
    lines: list[str] = []
    for method, title in (
        ("conventional", "Table V (conventional Q-learning)"),
        ("fuzzy", "Table VI (Q-learning with fuzzified states)"),
    ):
        if method in runs:
            lines += [f"## {title}: greedy action per state", "", *_policy_table(runs[method]), ""]
    for method, title in (
        ("conventional", "Table VII: elapsed time, conventional policy"),
        ("fuzzy", "Table VIII: elapsed time, fuzzified policy"),
    ):
        if method in runs:
            lines += [f"## {title}", "", "(reached/targets where a target was missed)", ""]
            lines += [*_elapsed_table(runs[method], sets, PAPER[method]), ""]
    for method in runs:
        if method not in PAPER:
            lines += [f"## Elapsed time, {method}", "", *_elapsed_table(runs[method], sets, None), ""]
    return lines


GRID_VARIANTS = ("conventional", "crisp-", "fuzzy")  # the crisp grids and the fuzzy partitions beside them


def _grids_table(analysis: Analysis) -> list[str]:
    """Per crisp grid and fuzzy partition of the fixed-speed blend (the paper's and the resolution
    study's): states, the curriculum's length, and the scores."""
    lines = [
        "## More crisp states (the paper's motivation)",
        "",
        "| method | states | curriculum episodes (mean, range) | converged | SCT [95 % CI] | elapsed IQM (s) [95 % CI] |",
        "|---|---:|---|---|---|---|",
    ]
    for name, v in analysis.variants.items():
        blended = name.startswith("fuzzy") and name not in ("fuzzy", "fuzzy-16", "fuzzy-64")
        if name.startswith(GRID_VARIANTS) and not blended and v.training is not None:
            t = v.training
            low, high = t.curriculum_episodes_range
            sct = "-" if v.scores.sct is None else format_seeded_interval(v.scores.sct, v.seeds, 3)
            lines.append(
                f"| {name} | {v.n_states} | {t.curriculum_episodes_mean:.0f} ({low}-{high}) | "
                f"{t.converged}/{v.seeds} | {sct} | {format_seeded_interval(v.iqm_s, v.seeds, 1)} |"
            )
    return [*lines, ""]


def _smoothness_section(analysis: Analysis) -> list[str]:
    lines = [
        "## Smoothness (mean over seeds x test sets, 95 % whole-policy bootstrap interval)",
        "",
        "Threshold-free rates over the reached legs (no method wins them by construction): the command's "
        "variation (summed norm of every change of the command, in unit actions) per metre and per second "
        'test "abrupt transitions of action"; heading change per metre and RMS jerk test "smoother '
        'paths". Threshold-based measures of the whole run, marked: command changes per control step '
        "(changes of norm 1 or more, which a fixed-speed blend makes only when it swings 60 degrees, so it "
        "favours a blend by construction), corners and mid-leg corners per metre (45 degrees within 0.6 m). "
        "Each method's differences from conventional (per seed: Welch t intervals, two-sided permutation "
        "p-values, `omniq.study.analysis.inference`) are one family, Holm-corrected (docs/measures.md: Smoothness along the path).",
        "",
        *smoothness_table(analysis),
        "",
        "The same rates over the missed legs, apart (a dithering failed leg is a failure, counted in SCT):",
        "",
        *smoothness_table(analysis, MISSED_LEGS, missed=True),
        "",
        *_holm_lines(analysis),
        "## Path shape (mean over seeds x test sets)",
        "",
        "Path ratio: path length over the straight lines from where each target appeared; heading change "
        "per metre of path; chassis yaw change; RMS jerk of the smoothed position (`omniq.logs.measures`).",
        "",
        "| method | path / straight line | heading change (rad/m) | yaw change (rad) | RMS jerk (m/s^3) |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, v in analysis.variants.items():
        if v.path_shape:
            s = v.path_shape
            lines.append(
                f"| {name} | {_num(s['path_ratio'])} | {_num(s['heading_change_rad_per_m'])} | "
                f"{_num(s['yaw_change_rad'], 1)} | {_num(s['rms_jerk'])} |"
            )
    return [*lines, ""]


def _holm_lines(analysis: Analysis) -> list[str]:
    """Per method against conventional: the measures whose difference stays decided after Holm."""
    lines = []
    for name, comp in analysis.versus_conventional.items():
        holm = comp.smoothness_holm
        if not holm:
            continue
        if comp.seeds < 5:
            lines.append(f"- {name}: n < 5, no verdict.")
            continue
        family = comp.smoothness_family
        if family is not None and not family.decidable:
            lines.append(
                f"- {name} against conventional: Holm over its {family.size} measures cannot reach {ALPHA} at "
                f"these seeds (smallest attainable p {family.smallest_p_value:.4f} x {family.size} = "
                f"{family.smallest_p_value * family.size:.3f}), so no p-values are printed."
            )
            continue
        decided = [
            f"{m.label} ({m.unit}) {'lower' if comp.smoothness_difference[m.key].point < 0 else 'higher'}"
            for m in MEASURES
            if holm.get(m.key) is not None and holm[m.key] <= ALPHA
        ]
        lines.append(
            f"- {name} against conventional, decided at Holm-corrected {ALPHA}: "
            + ("; ".join(decided) if decided else "none")
            + "."
        )
    return [*lines, ""] if lines else []


def report_sections(study: StudyRecord, analysis: Analysis) -> dict[str, list[str]]:
    """report.md's sections as Markdown lines, by name, in report.md's order (report.html shows the
    same sections in its own order, with its figures between them)."""
    return {
        "header": _header(study, analysis),
        "reading": ["## Reading", "", *reading(analysis), ""],
        "headline": headline_table(analysis),
        "execution": execution_table(analysis),
        "slowness": slowness_table(analysis),
        "methods": _methods_table(analysis),
        "per_set": _per_set_table(analysis),
        "paper_tables": _paper_tables(study.by_variant(), analysis.test_sets),
        "grids": _grids_table(analysis),
        "smoothness": _smoothness_section(analysis),
        "curves": curves_section(analysis),
        "states": states_section(analysis),
    }


def write_report(study: StudyRecord, analysis: Analysis, out: str | Path, figures: list[str]) -> Path:
    """Write report.md into `out`."""
    lines = [
        *(line for section in report_sections(study, analysis).values() for line in section),
        "## Figures",
        "",
        *(f"![{Path(f).stem}]({Path(f).name})" for f in figures),
        "",
    ]
    path = Path(out) / "report.md"
    write_text(path, "\n".join(lines))
    return path


def engine_lines(engine: RunSummary | None) -> list[str]:
    """How the study ran: jobs reused and computed, and its efficiency against the physics bound."""
    if engine is None:
        return []
    lines = [
        "",
        f"Engine: {engine.engine}, {engine.workers} worker(s); {engine.jobs} jobs, "
        f"{engine.reused} reused from the job store `{engine.store or '?'}`, "
        f"{engine.computed} computed, {len(engine.failed)} failed.",
    ]
    if engine.costs_kept:
        lines.append(
            "A re-analysis: every job came from the store; the costs below are those of the run that "
            "computed them (kept from the results.json this one replaced)."
        )
    elif not engine.computed and engine.physics_steps_all_jobs:
        lines.append(
            f"Every job came from the store: {engine.physics_steps_all_jobs / 1e6:.2f} M physics steps and "
            f"{engine.job_wall_s_all_jobs or 0:.0f} s of job wall time in all, computed earlier (the job records')."
        )
    if engine.efficiency is not None:
        bare = round(engine.bare_steps_per_s, 1)
        bound = engine.physics_steps / (bare * engine.workers)
        lines.append(
            f"Efficiency {round(engine.efficiency, 4):.2f}: {engine.physics_steps / 1e6:.2f} M physics steps "
            f"computed in {round(engine.wall_time_s, 2):.0f} s, against {bound:.0f} s for bare `mj_step` at the "
            f"{bare:.0f} steps/s per worker measured at the start (all workers at once)"
            + (
                f"; {round(engine.efficiency_end, 4):.2f} at the {round(engine.bare_steps_per_s_end, 1):.0f} "
                "steps/s measured at the end (the machine's speed drifts: the two bracket it)."
                if engine.efficiency_end is not None
                else "."
            )
        )
    for failure in engine.failed:
        lines.append(f"- FAILED: {failure.job}: {failure.reason} (computed again on the next run)")
    return lines


def protocol_lines(analysis: Analysis) -> list[str]:
    """The paper's protocol beside ours: the same policies at the end of the curriculum."""
    protocol = analysis.paper_protocol
    if not protocol.variants:
        return []
    lines = [
        "",
        "The paper's protocol (every policy as it stood at the end of the curriculum, before the "
        "continuation episodes), beside ours (after them):",
        "",
        "| method | normalised IQM, curriculum only | ratio to conventional, curriculum only "
        "| normalised IQM, continued | ratio to conventional, continued | runs with all targets, curriculum only |",
        "|---|---|---|---|---|---|",
    ]
    for name, scores in protocol.variants.items():
        ours = analysis.variants.get(name)
        first = protocol.versus_conventional.get(name)
        later = analysis.versus_conventional.get(name)
        n = scores.seeds
        lines.append(
            f"| {name} | {format_seeded_interval(scores.normalised_iqm, n)} | "
            f"{format_seeded_interval(first.ratio_normalised_iqm, n) if first else '-'} | "
            f"{format_seeded_interval(ours.scores.normalised_iqm, n) if ours else '-'} | "
            f"{format_seeded_interval(later.ratio_normalised_iqm, n) if later else '-'} | {format_seeded_interval(scores.complete_runs, n, 2)} |"
        )
    return lines
