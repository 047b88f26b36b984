"""Beyond the paper's four sets and its 20 s limit: the generated test sets and the longer limit.

**Generated sets.** Every final policy also runs the shipped generated test sets
(`omniq.task.target_sets`, drawn once from a stated distribution; nobody tuned to them). Their
intervals resample the sets as well as the policies (`omniq.study.analysis.resampling`): a verdict
should hold for other sets from the same distribution, and on a hard set every method is slow. One
method's interval resamples its policies and the sets; a comparison resamples each method's policies
independently and one draw of sets shared by both (`omniq.study.analysis.percentile.two_way`), its size
and coverage measured at the comparison's seeds with the sets drawn too (`sct_ratio_calibration`,
`sct_difference_calibration`).

**The longer limit.** A target missed at the task's limit (the paper's 20 s) may be a slow success
or a real failure. The runs with a miss are run again at a longer per-target limit (60 s by
default); the greedy policy and the physics are deterministic, so a run without a miss would be the
same at both, and a run with one is the same up to its first miss. After that the longer run
diverges (the next target appears later, from elsewhere), so `LongLimit` counts the misses, how many
of those targets the longer run reaches, and how many targets it misses that the first run reached.
"""

from __future__ import annotations

import numpy as np

from omniq.study.analysis import percentile as pct
from omniq.study.analysis.calibration import measured_percentile
from omniq.study.analysis.resampling import one_way_sets_interval
from omniq.study.analysis.results import GeneratedScores, LongLimit, SetsComparison
from omniq.study.analysis.scores import BOOTSTRAP_REPS, BOOTSTRAP_SEED, rounded
from omniq.study.base.records import JobRecord, SetRecord


def _generated(runs: list[JobRecord], value: str) -> np.ndarray:
    return np.array([[getattr(s, value) for s in run.generated_sets] for run in runs], dtype=float)


def _has_generated(runs: list[JobRecord]) -> bool:
    return bool(runs) and all(
        run.generated_sets and all(s.has_leg_scores for s in run.generated_sets) for run in runs
    )


def generated_scores(runs: list[JobRecord]) -> GeneratedScores | None:
    """SCT, SPL and success on the generated sets with intervals over policies and sets (None
    where the runs have none)."""
    if not _has_generated(runs):
        return None

    def interval(value: str):
        return rounded(one_way_sets_interval(_generated(runs, value), BOOTSTRAP_SEED, BOOTSTRAP_REPS))

    return GeneratedScores(
        sets=len(runs[0].generated_sets),
        seeds=len(runs),
        sct=interval("sct"),
        spl=interval("spl"),
        success=interval("success"),
    )


def generated_comparison(runs: list[JobRecord], baseline: list[JobRecord]) -> SetsComparison | None:
    """Mean SCT of `runs` against `baseline`'s on the generated sets, as a ratio and a difference, each
    with its two-way interval (None where either has no generated sets)."""
    if not (_has_generated(runs) and _has_generated(baseline)):
        return None
    x, y = _generated(runs, "sct"), _generated(baseline, "sct")
    return SetsComparison(
        sct_ratio=pct.interval(pct.two_way, x, y, BOOTSTRAP_REPS, BOOTSTRAP_SEED),
        sct_difference=pct.interval(pct.two_way_difference, x, y, BOOTSTRAP_REPS, BOOTSTRAP_SEED),
        sct_ratio_calibration=measured_percentile("two_way", x, y),
        sct_difference_calibration=measured_percentile("two_way_difference", x, y),
    )


def long_limit(runs: list[JobRecord], limit_s: float | None, curriculum: bool = False) -> LongLimit | None:
    """The misses at the task's limit and how many of them the longer limit recovered (None without
    a longer limit); `curriculum`: of the policies as they stood at the end of the curriculum."""
    if limit_s is None:
        return None
    first, again = ("curriculum_sets", "curriculum_long_sets") if curriculum else ("sets", "long_sets")
    count = misses = recovered = new = 0
    for run in runs:
        longer: dict[str, SetRecord] = {s.name: s for s in getattr(run, again)}
        for record in getattr(run, first):
            if not record.missed:
                continue
            count += 1
            misses += len(record.missed)
            if record.name in longer:
                at_limit, at_longer = set(record.missed), set(longer[record.name].missed)
                recovered += len(at_limit - at_longer)
                new += len(at_longer - at_limit)
    return LongLimit(limit_s=float(limit_s), runs=count, misses=misses, recovered=recovered, new_misses=new)
