"""Numbers of the study: per-variant elapsed times, statistics, ratios, smoothness, training cost.

Input is the `StudyRecord` `omniq.study.jobs.run_study` returns; output is a JSON-ready dictionary that
`omniq.study.report` prints and `results.json` stores. Elapsed times are per (seed, test set): the
stratified bootstrap resamples seeds within each test set, after Agarwal et al. (2021).
"""

from __future__ import annotations

import numpy as np

from omniq.study import statistics as st
from omniq.study.records import JobRecord, StudyRecord
from omniq.study.smoothness import mean_smoothness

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
SUBSAMPLE_SIZE = 5  # the paper's number of policies per method


def paper_scores(method: str) -> np.ndarray:
    """The paper's elapsed times as (5 policies, 4 test sets)."""
    return np.array(PAPER[method]).T


def score_matrix(runs: list[JobRecord], field: str = "elapsed_s") -> np.ndarray:
    """(seeds, test sets) matrix of one per-set field of a variant's runs."""
    return np.array([[getattr(s, field) for s in run.sets] for run in runs], dtype=float)


def _interval(interval: st.Interval) -> dict[str, float]:
    return {k: round(v, 4) for k, v in interval.as_dict().items()}


def _variant_summary(runs: list[JobRecord]) -> dict:
    elapsed = score_matrix(runs)
    reached = score_matrix(runs, "reached")
    targets = score_matrix(runs, "targets")
    complete = reached == targets
    smooth = mean_smoothness([s.smoothness for run in runs for s in run.sets])
    summary = {
        "seeds": len(runs),
        "elapsed_s": elapsed.round(3).tolist(),
        "mean_per_set": elapsed.mean(axis=0).round(3).tolist(),
        "std_per_set": elapsed.std(axis=0).round(3).tolist(),
        "min_per_set": elapsed.min(axis=0).round(3).tolist(),
        "max_per_set": elapsed.max(axis=0).round(3).tolist(),
        "missed_targets": int((score_matrix(runs, "targets") - score_matrix(runs, "reached")).sum()),
        "mean": round(float(elapsed.mean()), 3),
        "iqm": _interval(st.bootstrap_ci(elapsed)),
        "complete_runs": _interval(st.success_rate(complete)),
        "targets_reached": _interval(
            st.success_rate(
                np.concatenate([np.arange(int(t)) < r for r, t in zip(reached.ravel(), targets.ravel())])
            )
        ),
        "smoothness": {k: round(v, 4) for k, v in smooth.items()},
    }
    trained = [r.training for r in runs if r.training is not None]
    if trained:
        episodes = np.array([t.episodes for t in trained])
        curriculum = np.array([t.curriculum_episodes for t in trained])
        summary["training"] = {
            "episodes_mean": round(float(episodes.mean()), 1),
            "curriculum_episodes_mean": round(float(curriculum.mean()), 1),
            "curriculum_episodes_range": [int(curriculum.min()), int(curriculum.max())],
            "converged": int(sum(t.converged for t in trained)),
            "wall_s_mean": round(float(np.mean([t.training_wall_s for t in trained])), 2),
        }
    return summary


def _comparison(x: np.ndarray, y: np.ndarray) -> dict:
    """x against y (lower elapsed time is better): ratios and probability of improvement."""
    result = {
        "ratio_of_means": round(float(x.mean() / y.mean()), 4),
        "ratio_iqm": _interval(st.ratio_ci(x, y)),
        "p_better": _interval(st.probability_of_improvement_ci(x, y)),
    }
    if min(len(x), len(y)) > SUBSAMPLE_SIZE:
        ratios = st.subsample_ratios(x, y, SUBSAMPLE_SIZE, statistic=np.mean)
        result["five_seed_ratio_of_means"] = {
            "p5": round(float(np.percentile(ratios, 5)), 4),
            "median": round(float(np.median(ratios)), 4),
            "p95": round(float(np.percentile(ratios, 95)), 4),
            "share_not_faster": round(float(np.mean(ratios >= 1.0)), 4),
        }
    return result


def analyse(study: StudyRecord) -> dict:
    """Every number the report shows, JSON-ready (the "analysis" section of results.json)."""
    by_variant = study.by_variant()
    variants = {name: _variant_summary(runs) for name, runs in by_variant.items()}
    variants["oracle"] = _variant_summary([study.oracle])
    comparisons = {}
    if BASELINE in by_variant:
        base = score_matrix(by_variant[BASELINE])
        for name, runs in by_variant.items():
            if name != BASELINE:
                comparisons[name] = _comparison(score_matrix(runs), base)
    set_names = study.set_names
    paper = {
        method: {
            "mean_per_set": paper_scores(method).mean(axis=0).round(2).tolist(),
            "mean": round(float(paper_scores(method).mean()), 2),
        }
        for method in PAPER
    }
    paper_ratio = paper["fuzzy"]["mean"] / paper["conventional"]["mean"]
    return {
        "test_sets": set_names,
        "variants": variants,
        "versus_conventional": comparisons,
        "paper": {
            **paper,
            "ratio_of_means": round(paper_ratio, 4),
            "p_better": round(
                st.probability_of_improvement(paper_scores("fuzzy"), paper_scores("conventional")), 4
            ),
        },
    }
