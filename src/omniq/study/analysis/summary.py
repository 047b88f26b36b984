"""Numbers of the study: per-variant elapsed times, statistics, ratios, smoothness, training cost.

Input is the `StudyRecord` `omniq.study.reproduce.run_study` returns; output is an `Analysis`
(`omniq.study.analysis.results`) that `omniq.study.report` prints and `results.json` stores. The headline compares methods on elapsed time
normalised by the oracle's on each test set, with intervals from a bootstrap over whole policies
(`omniq.study.analysis.scores`, after Agarwal et al. 2021); smoothness comes from `omniq.study.analysis.smoothness`.
Raw seconds stay per set, and their ratio of means is the line that compares with the paper.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from omniq.study.analysis import paired
from omniq.study.analysis import statistics as st
from omniq.study.analysis.calibration import paired_inference
from omniq.study.analysis.curves import learning_curves
from omniq.study.analysis.results import (
    Analysis,
    PairedComparison,
    Paper,
    PaperMethod,
    Protocol,
    TrainingCost,
    VariantSummary,
)
from omniq.study.analysis.scores import (
    comparison,
    have_leg_scores,
    method_scores,
    policy_interval,
    score_matrix,
    set_matrix,
)
from omniq.study.analysis.smoothness import (
    missed_legs_summary,
    path_shape,
    smoothness_difference,
    smoothness_family,
    smoothness_holm,
    smoothness_p_values,
    smoothness_summary,
)
from omniq.study.analysis.target_sets import generated_comparison, generated_scores, long_limit
from omniq.study.base.records import JobRecord, StudyRecord

# The paper's Tables VII and VIII: elapsed seconds per policy (5 each) and test set.
PAPER = {
    "conventional": [
        [87.7, 73.5, 85.1, 76.0, 87.7],
        [92.3, 92.4, 101.4, 90.3, 92.3],
        [90.6, 93.2, 92.3, 91.5, 95.6],
        [96.8, 96.7, 100.5, 91.6, 98.0],
    ],
    "fuzzy": [
        [70.5, 67.5, 62.9, 71.7, 62.9],
        [82.8, 77.8, 75.4, 83.2, 75.7],
        [82.9, 74.8, 82.1, 75.8, 81.4],
        [85.1, 73.7, 84.9, 75.5, 86.6],
    ],
}
BASELINE = "conventional"


def paper_scores(method: str) -> np.ndarray:
    """The paper's elapsed times as (5 policies, 4 test sets)."""
    return np.array(PAPER[method]).T


def _training_cost(runs: list[JobRecord]) -> TrainingCost | None:
    trained = [r.training for r in runs if r.training is not None]
    if not trained:
        return None
    episodes = np.array([t.episodes for t in trained])
    curriculum = np.array([t.curriculum_episodes for t in trained])
    return TrainingCost(
        episodes_mean=round(float(episodes.mean()), 1),
        curriculum_episodes_mean=round(float(curriculum.mean()), 1),
        curriculum_episodes_range=(int(curriculum.min()), int(curriculum.max())),
        converged=int(sum(t.converged for t in trained)),
        wall_s_mean=round(float(np.mean([t.training_wall_s for t in trained])), 2),
    )


def _variant_summary(runs: list[JobRecord], oracle: JobRecord, longer: float | None) -> VariantSummary:
    elapsed = score_matrix(runs)
    trained = [r.training for r in runs if r.training is not None]
    return VariantSummary(
        seeds=len(runs),
        elapsed_s=elapsed.round(3).tolist(),
        mean_per_set=elapsed.mean(axis=0).round(3).tolist(),
        std_per_set=elapsed.std(axis=0).round(3).tolist(),
        min_per_set=elapsed.min(axis=0).round(3).tolist(),
        max_per_set=elapsed.max(axis=0).round(3).tolist(),
        missed_targets=int((score_matrix(runs, "targets") - score_matrix(runs, "reached")).sum()),
        mean=round(float(elapsed.mean()), 3),
        iqm_s=policy_interval(elapsed, st.iqm),
        scores=method_scores(runs, oracle),
        smoothness=smoothness_summary(runs),
        smoothness_missed_legs=missed_legs_summary(runs),
        path_shape=path_shape(runs),
        generated=generated_scores(runs),
        long_limit=long_limit(runs, longer),
        training=_training_cost(runs),
        n_states=len(trained[0].greedy_actions) if trained else None,
    )


def _paper() -> Paper:
    means = {
        m: PaperMethod(
            paper_scores(m).mean(axis=0).round(2).tolist(), round(float(paper_scores(m).mean()), 2)
        )
        for m in PAPER
    }
    return Paper(
        conventional=means["conventional"],
        fuzzy=means["fuzzy"],
        ratio_of_means=round(means["fuzzy"].mean / means["conventional"].mean, 4),
        p_better=round(st.probability_of_improvement(paper_scores("fuzzy"), paper_scores("conventional")), 4),
    )


def analyse(study: StudyRecord) -> Analysis:
    """Every number the report shows (results.json's "analysis" is its `to_dict`)."""
    by_variant = study.by_variant()
    oracle = study.oracle
    longer = _long_limit(study)
    variants = {name: _variant_summary(runs, oracle, longer) for name, runs in by_variant.items()}
    variants["oracle"] = _variant_summary([oracle], oracle, longer)
    comparisons = {}
    if BASELINE in by_variant:
        base = by_variant[BASELINE]
        for name, runs in by_variant.items():
            if name != BASELINE:
                raw = smoothness_p_values(runs, base)
                comparisons[name] = replace(
                    comparison(runs, base, oracle),
                    smoothness_difference=smoothness_difference(runs, base),
                    smoothness_p_value=raw,
                    smoothness_holm=smoothness_holm(raw) if raw else {},
                    smoothness_family=smoothness_family(runs, base, raw),
                    generated=generated_comparison(runs, base),
                )
    return Analysis(
        study.set_names,
        variants,
        comparisons,
        paper_protocol(study),
        _paper(),
        learning_curves(study),
        execution_pairs(study),
    )


def execution_pairs(study: StudyRecord) -> dict[str, PairedComparison]:
    """Each evaluation-only variant (its config's `learned_by`) against the variant whose tables it
    runs, paired by seed on the per-seed mean SCT (`omniq.study.analysis.paired`)."""
    by_variant = study.by_variant()
    found = {}
    for variant in study.config.get("variants", []):
        name, tables = variant.get("name"), variant.get("learned_by")
        if not tables or name not in by_variant or tables not in by_variant:
            continue
        own = {run.seed: run for run in by_variant[tables]}
        runs = [run for run in by_variant[name] if run.seed in own]
        base = [own[run.seed] for run in runs]
        if not (have_leg_scores(runs) and have_leg_scores(base)):
            continue
        d, left_out = paired.log_ratios(set_matrix(runs, lambda s: s.sct), set_matrix(base, lambda s: s.sct))
        found[name] = PairedComparison(
            tables=tables,
            pairs=int(d.size),
            left_out=left_out,
            sct_ratio=paired.ratio_interval(d),
            sct_p_value=paired.p_value(d),
            inference=paired_inference(d),
        )
    return found


def _long_limit(study: StudyRecord) -> float | None:
    """The longer per-target limit the study ran missed runs again at (None: it did not)."""
    return study.config.get("long_target_time_limit")


def curriculum_runs(runs: list[JobRecord]) -> list[JobRecord]:
    """The runs as evaluated at the end of the curriculum, before any continuation episode."""
    return [replace(r, sets=r.curriculum_sets) for r in runs if r.curriculum_sets]


def paper_protocol(study: StudyRecord) -> Protocol:
    """The headline numbers of the paper's own protocol: every policy as it stood at the end of the
    curriculum (no continuation episodes), with the same normalisation and intervals."""
    by_variant = {name: curriculum_runs(runs) for name, runs in study.by_variant().items()}
    by_variant = {name: runs for name, runs in by_variant.items() if runs}
    oracle = study.oracle
    base = by_variant.get(BASELINE)
    longer = _long_limit(study)
    return Protocol(
        variants={name: method_scores(runs, oracle) for name, runs in by_variant.items()},
        versus_conventional={
            name: comparison(runs, base, oracle)
            for name, runs in by_variant.items()
            if base and name != BASELINE
        },
        long_limit={
            name: limit
            for name, runs in study.by_variant().items()
            if (limit := long_limit(runs, longer, curriculum=True)) is not None
        },
    )
