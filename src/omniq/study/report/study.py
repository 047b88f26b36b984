"""report.md: the paper's Tables V-VIII made on physics, beside the paper's numbers, with statistics."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omniq.files import write_text
from omniq.learning.agents import greedy_names
from omniq.learning.fuzzy import FuzzyPartition
from omniq.study.analysis.scores import SUBSAMPLE_SIZE
from omniq.study.analysis.summary import PAPER
from omniq.study.base.records import JobRecord, StudyRecord
from omniq.study.report.formatting import ci
from omniq.study.report.smoothness import smoothness_reading, smoothness_table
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


def _reading(analysis: dict) -> list[str]:
    """A short, generated reading of what agrees with the paper and what does not."""
    lines = []
    variants, vs = analysis["variants"], analysis["versus_conventional"]
    paper_ratio = analysis["paper"]["ratio_of_means"]
    if "fuzzy" in vs:
        f = vs["fuzzy"]
        lo, hi = f["ratio_normalised_iqm"]["low"], f["ratio_normalised_iqm"]["high"]
        if hi < 1.0:
            verdict = "faster than conventional Q-learning, as in the paper"
        elif lo > 1.0:
            verdict = "slower than conventional Q-learning, unlike the paper"
        else:
            verdict = "not distinguishable from conventional Q-learning at this number of seeds"
        lines.append(
            f"- The paper's method (fuzzy, fixed speed) is {verdict}: ratio fuzzy/conventional of the "
            f"normalised IQM (time over the oracle's, per set) {ci(f['ratio_normalised_iqm'], 3)}; "
            f"P(fuzzy faster) = {ci(f['p_better'])} (whole-policy bootstrap)."
        )
        lines.append(
            f"- Against the paper's Tables VII-VIII (ratio of means of raw seconds): ours "
            f"{f['ratio_of_means']:.3f}, the paper's {paper_ratio:.3f}."
        )
        if "five_seed_ratio_of_means" in f:
            five = f["five_seed_ratio_of_means"]
            lines.append(
                f"- With {SUBSAMPLE_SIZE} policies per method, as in the paper, the ratio of means ranges from "
                f"{five['p5']:.3f} to {five['p95']:.3f} (5th-95th percentile of random 5-seed groups); "
                f"{five['share_not_faster']:.0%} of such groups would not have found fuzzy faster."
            )
        else:
            lines.append(
                f"- Are {variants['fuzzy']['seeds']} seeds enough? The interval above is the answer at this size; "
                f"how much {SUBSAMPLE_SIZE}-seed studies scatter needs more seeds (30 per method "
                "adds the spread of random 5-seed groups here)."
            )
    blends = {
        "literal": "a_F of eq. (2) used literally, so a blend of unit actions is slower than one full "
        "action and opposite actions cancel",
        "max-component": "a_F rescaled until its largest component is full speed, so blended diagonals "
        "run up to 1.41 times faster than any single action",
    }
    for method in ("fuzzy", "fql"):
        for blend, how in blends.items():
            name = f"{method}-{blend}"
            if name in vs and method in vs:
                lines.append(
                    f"- {name} ({how}): ratio to conventional {ci(vs[name]['ratio_normalised_iqm'], 3)} "
                    f"({variants[name]['seeds']} seeds), against {ci(vs[method]['ratio_normalised_iqm'], 3)} "
                    "with the fixed-speed blend (a_F rescaled to the length of one action)."
                )
    if "fql" in vs:
        lines.append(
            f"- Classic FQL (every active state updated): ratio {ci(vs['fql']['ratio_normalised_iqm'], 3)}, "
            f"P(faster than conventional) = {ci(vs['fql']['p_better'])}."
        )
    rates = {name: v["complete_runs"]["point"] for name, v in variants.items() if name != "oracle"}
    if rates:
        worst = min(rates, key=rates.get)
        lines.append(
            "- Runs that reached all targets: "
            + ", ".join(f"{n} {r:.0%}" for n, r in rates.items())
            + f". Missed targets count with the full time limit, so {worst} pays most for them."
        )
    lines += smoothness_reading(analysis)
    oracle = variants["oracle"]["mean"]
    bounded = {
        n: v["mean"] for n, v in variants.items() if n != "oracle" and not n.endswith("-max-component")
    }
    if bounded:
        best = min(bounded, key=bounded.get)
        relation = "below" if oracle < bounded[best] else "NOT below"
        lines.append(
            f"- The oracle (straight-line pursuit at full speed, turning at the same time) needs "
            f"{oracle:.1f} s per test set on average, {relation} the best learned mean ({best}, "
            f"{bounded[best]:.1f} s) of the variants that never translate faster than one action."
        )
    lines.append(
        "- Absolute seconds differ from the paper's (another robot, another arena, other speeds); the "
        "ratio, the smoothness and the spread over seeds are what compare."
    )
    return lines


def write_report(study: StudyRecord, analysis: dict, out: str | Path, figures: list[str]) -> Path:
    """Write report.md into `out`."""
    out = Path(out)
    runs = study.by_variant()
    sets = analysis["test_sets"]
    variants = analysis["variants"]
    vs = analysis["versus_conventional"]
    cfg = study.config
    lines = [
        "# omniq: the paper's study on physics",
        "",
        f"{cfg['seeds']} seeds per main method, {min(cfg['blend_seeds'], cfg['seeds'])} per other blend, "
        f"{min(cfg['grid_seeds'], cfg['seeds'])} per finer grid; test sets {', '.join(sets)}; study wall time "
        f"{study.wall_time_s / 60:.1f} min on {cfg['workers']} worker(s). Every number below is in "
        "`results.json`, with the MCAP log of every test run.",
        *engine_lines(study.engine),
        "",
        "## Reading",
        "",
        *_reading(analysis),
        "",
        "## Elapsed time per method (all seeds x test sets)",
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
    states = {v["name"]: v["n_distance"] * v["n_angle"] for v in cfg["variants"]}
    for name, v in variants.items():
        comp = vs.get(name)
        training = v.get("training")
        lines.append(
            f"| {name} | {states.get(name, '-')} | {ci(v['normalised_iqm'], 3)} | "
            f"{ci(comp['ratio_normalised_iqm'], 3) if comp else '-'} | "
            f"{ci(comp['p_better']) if comp else '-'} | "
            f"{ci(v['complete_runs'])} | {ci(v['targets_reached'])} | {v['mean']:.1f} | "
            + (
                f"{training['episodes_mean']:.0f} ({training['curriculum_episodes_mean']:.0f})"
                if training
                else "-"
            )
            + " |"
        )
    lines += protocol_lines(analysis)
    paper = analysis["paper"]
    lines += [
        "",
        f"Paper (5 policies each): conventional {paper['conventional']['mean']:.1f} s, fuzzy "
        f"{paper['fuzzy']['mean']:.1f} s on average; ratio {paper['ratio_of_means']:.3f}; "
        f"P(fuzzy faster) computed from its Tables VII-VIII: {paper['p_better']:.2f}.",
        "",
    ]
    lines += [
        "## Elapsed time per test set: mean ± std (min-max) over seeds",
        "",
        "| method | " + " | ".join(sets) + " | missed targets |",
        "|---|" + "---|" * (len(sets) + 1),
    ]
    for name, v in variants.items():
        cells = [
            f"{m:.1f} ± {sd:.1f} ({lo:.1f}-{hi:.1f})"
            for m, sd, lo, hi in zip(v["mean_per_set"], v["std_per_set"], v["min_per_set"], v["max_per_set"])
        ]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {v['missed_targets']} |")
    lines.append("")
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
            lines += [
                f"## {title}",
                "",
                "(reached/targets where a target was missed)",
                "",
                *_elapsed_table(runs[method], sets, PAPER[method]),
                "",
            ]
    for method in runs:
        if method not in PAPER:
            lines += [f"## Elapsed time, {method}", "", *_elapsed_table(runs[method], sets, None), ""]
    lines += [
        "## More crisp states (the paper's motivation)",
        "",
        "| method | states | curriculum episodes (mean, range) | converged | elapsed IQM (s) [95 % CI] |",
        "|---|---:|---|---|---|",
    ]
    for name in [n for n in variants if n.startswith("conventional") or n == "fuzzy"]:
        t = variants[name]["training"]
        lines.append(
            f"| {name} | {states[name]} | {t['curriculum_episodes_mean']:.0f} "
            f"({t['curriculum_episodes_range'][0]}-{t['curriculum_episodes_range'][1]}) | "
            f"{t['converged']}/{variants[name]['seeds']} | {ci(variants[name]['iqm_s'], 1)} |"
        )
    lines += [
        "",
        "## Smoothness along the path (mean over seeds x test sets, 95 % whole-policy bootstrap interval)",
        "",
        "Command changes and back-and-forth cycles of the dominant state test the paper's "
        '"abrupt transitions of action"; corners (forced: within 2 s of moving after a new target '
        'appeared; mid-leg: the others), reversals and turning in place test "smoother paths" '
        "(`omniq.logs.measures`, README: Smoothness along the path).",
        "",
        *smoothness_table(variants),
        "",
        "## Path shape (mean over seeds x test sets)",
        "",
        "Path ratio: path length over the straight lines from where each target appeared; heading change "
        "per metre of path; chassis yaw change; RMS jerk of the smoothed position (`omniq.logs.measures`).",
        "",
        "| method | path / straight line | heading change (rad/m) | yaw change (rad) | RMS jerk (m/s^3) |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, v in variants.items():
        if v["path_shape"]:
            s = v["path_shape"]
            lines.append(
                f"| {name} | {_num(s['path_ratio'])} | {_num(s['heading_change_rad_per_m'])} | "
                f"{_num(s['yaw_change_rad'], 1)} | {_num(s['rms_jerk'])} |"
            )
    lines += ["", "## Figures", ""] + [f"![{Path(f).stem}]({Path(f).name})" for f in figures] + [""]
    path = out / "report.md"
    write_text(path, "\n".join(lines))
    return path


def engine_lines(engine: dict) -> list[str]:
    """How the study ran: jobs reused and computed, and its efficiency against the physics bound."""
    if not engine:
        return []
    lines = [
        "",
        f"Engine: {engine['engine']}, {engine['workers']} worker(s); {engine['jobs']} jobs, "
        f"{engine['reused']} reused from the job store `{engine.get('store', '?')}`, "
        f"{engine['computed']} computed, {len(engine['failed'])} failed.",
    ]
    if engine.get("efficiency") is not None:
        bound = engine["physics_steps"] / (engine["bare_steps_per_s"] * engine["workers"])
        lines.append(
            f"Efficiency {engine['efficiency']:.2f}: {engine['physics_steps'] / 1e6:.2f} M physics steps "
            f"computed in {engine['wall_time_s']:.0f} s, against {bound:.0f} s for bare `mj_step` at the "
            f"{engine['bare_steps_per_s']:.0f} steps/s per worker measured at the start (all workers at once)"
            + (
                f"; {engine['efficiency_end']:.2f} at the {engine['bare_steps_per_s_end']:.0f} steps/s measured "
                "at the end (the machine's speed drifts: the two bracket it)."
                if engine.get("efficiency_end") is not None
                else "."
            )
        )
    for failure in engine["failed"]:
        lines.append(f"- FAILED: {failure['job']}: {failure['reason']} (computed again on the next run)")
    return lines


def protocol_lines(analysis: dict) -> list[str]:
    """The paper's protocol beside ours: the same policies at the end of the curriculum."""
    protocol = analysis.get("paper_protocol", {})
    if not protocol.get("variants"):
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
    for name, scores in protocol["variants"].items():
        ours = analysis["variants"].get(name, {})
        first = protocol["versus_conventional"].get(name)
        later = analysis["versus_conventional"].get(name)
        lines.append(
            f"| {name} | {ci(scores['normalised_iqm'], 3)} | "
            f"{ci(first['ratio_normalised_iqm'], 3) if first else '-'} | "
            f"{ci(ours['normalised_iqm'], 3) if ours else '-'} | "
            f"{ci(later['ratio_normalised_iqm'], 3) if later else '-'} | {ci(scores['complete_runs'])} |"
        )
    return lines
