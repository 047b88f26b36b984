"""Scores comparable across test sets, and intervals that resample whole policies.

**Normalised score**: a run's elapsed time on a test set divided by the oracle's elapsed time on
that set. The four test sets differ in length and geometry (the oracle needs 21, 26, 38 and 43 s),
so raw seconds pooled over sets mix the sets' difficulty with the method's quality; the
IQM of the pool then trims whole sets rather than bad runs. The oracle (straight-line pursuit at
full speed, turning while it drives, the same physics and ramp) is the study's own reference on
every set: 1.0 is the oracle's time, 1.5 half as long again, on every set alike. A ratio rather
than rliable's min-max (x - low) / (high - low) because there is no natural worst time (a policy
may miss every target) and because a ratio of two methods' normalised scores still reads as
"times as long". The probability of improvement compares runs within a set, so no per-set scale
changes it.

**Intervals**: a percentile bootstrap over whole policies (`omniq.study.analysis.statistics`; between
two methods `omniq.study.analysis.percentile`, its size and coverage measured at the comparison's seeds
and stored beside it as `<interval>_calibration`): a resampled seed brings all its test sets along, because a policy that
is slow on one set tends to be slow on the others. Every interval of one method (score, complete
runs, targets reached, and the smoothness measures of `omniq.study.analysis.smoothness`) uses the
same seed of the bootstrap and so the same resampled policies. Raw seconds stay in the per-set
tables, and the ratio of means of raw seconds is kept as the line that compares with the paper's
Tables VII and VIII.

**Failure-inclusive scores** (`omniq.task.legs`): per set the mean over its legs of SCT (success
weighted by completion time against t*) and SPL (by path length), a missed target counting 0, and
the share of targets reached. They need no oracle and no censoring: the headline ranks methods by
mean SCT over seeds x sets with the whole-policy interval (IQM and median beside it). Speed apart
from failure is the mean over *reached* legs of the time taken over t*, with the count of legs it
rests on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from omniq.study.analysis import inference as inf
from omniq.study.analysis import percentile as pct
from omniq.study.analysis import statistics as st
from omniq.study.analysis.calibration import measured_percentile, ratio_inference
from omniq.study.analysis.results import Comparison, FiveSeedSpread, Scores
from omniq.study.base.records import JobRecord, SetRecord

BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0  # one seed for every interval: a method's measures share their resampled policies
SUBSAMPLE_SIZE = 5  # the paper's number of policies per method


def rounded(interval: st.Interval, digits: int = 4) -> st.Interval:
    """An interval rounded for the record."""
    return st.Interval(*(round(v, digits) for v in (interval.point, interval.low, interval.high)))


def set_matrix(runs: list[JobRecord], value: Callable[[SetRecord], float]) -> np.ndarray:
    """(seeds, test sets) matrix of `value` of each run's set records."""
    return np.array([[value(s) for s in run.sets] for run in runs], dtype=float)


def score_matrix(runs: list[JobRecord], field: str = "elapsed_s") -> np.ndarray:
    """(seeds, test sets) matrix of one per-set field of a variant's runs."""
    return set_matrix(runs, lambda s: getattr(s, field))


def normalised_scores(runs: list[JobRecord], oracle: JobRecord) -> np.ndarray:
    """(seeds, test sets) elapsed time over the oracle's elapsed time on the same set."""
    return score_matrix(runs) / score_matrix([oracle])


def policy_interval(matrix: np.ndarray, statistic: st.Statistic = np.mean) -> st.Interval:
    """`statistic` of a (seeds, sets) matrix with the study's whole-policy bootstrap interval."""
    return rounded(st.bootstrap_ci(matrix, statistic, reps=BOOTSTRAP_REPS, rng=BOOTSTRAP_SEED))


def have_leg_scores(runs: list[JobRecord], which: str = "sets") -> bool:
    """Whether every set record of `runs` (their `which` sets) has its per-leg scores."""
    return bool(runs) and all(s.has_leg_scores for run in runs for s in getattr(run, which))


def _time_over_least(record: SetRecord) -> float:
    """Mean over the reached legs of time taken over t* (nan without a reached leg of positive t*)."""
    ratios = [
        taken / least
        for index, (taken, least) in enumerate(zip(record.per_target_s, record.per_target_least_s), start=1)
        if index not in record.missed and least > 0
    ]
    return float(np.mean(ratios)) if ratios else float("nan")


def method_scores(runs: list[JobRecord], oracle: JobRecord) -> Scores:
    """Normalised IQM, share of complete runs and share of targets reached, each with its interval,
    and the failure-inclusive scores where the records have them."""
    reached = score_matrix(runs, "reached") / score_matrix(runs, "targets")
    scores = Scores(
        normalised_iqm=policy_interval(normalised_scores(runs, oracle), st.iqm),
        complete_runs=policy_interval((reached == 1.0).astype(float)),
        targets_reached=policy_interval(reached),
        seeds=len(runs),
    )
    if not have_leg_scores(runs):
        return scores
    sct = set_matrix(runs, lambda s: s.sct)
    speed = set_matrix(runs, _time_over_least)
    return replace(
        scores,
        sct=policy_interval(sct),
        spl=policy_interval(set_matrix(runs, lambda s: s.spl)),
        success=policy_interval(reached),
        sct_iqm=policy_interval(sct, st.iqm),
        sct_median=policy_interval(sct, np.median),
        legs=int(score_matrix(runs, "targets").sum()),
        reached_legs=int(score_matrix(runs, "reached").sum()),
        time_over_least=None
        if np.isnan(speed).all()
        else rounded(
            st.bootstrap_ci(
                speed,
                st.defined_mean,
                reps=BOOTSTRAP_REPS,
                rng=BOOTSTRAP_SEED,
                undefined=bool(np.isnan(speed).any()),
            )
        ),
    )


def comparison(runs: list[JobRecord], baseline: list[JobRecord], oracle: JobRecord) -> Comparison:
    """`runs` against `baseline` (lower time is better): the normalised headline and the paper's line."""
    x, y = normalised_scores(runs, oracle), normalised_scores(baseline, oracle)
    raw_x, raw_y = score_matrix(runs), score_matrix(baseline)
    spread = None
    if min(len(x), len(y)) > SUBSAMPLE_SIZE:
        ratios = st.subsample_ratios(raw_x, raw_y, SUBSAMPLE_SIZE, statistic=np.mean)
        spread = FiveSeedSpread(
            p5=round(float(np.percentile(ratios, 5)), 4),
            median=round(float(np.median(ratios)), 4),
            p95=round(float(np.percentile(ratios, 95)), 4),
            share_not_faster=round(float(np.mean(ratios >= 1.0)), 4),
        )
    sct = {}
    if have_leg_scores(runs) and have_leg_scores(baseline):
        sx, sy = set_matrix(runs, lambda s: s.sct), set_matrix(baseline, lambda s: s.sct)
        sct = {
            "sct_ratio": inf.ratio_interval(sx, sy),
            "sct_difference": inf.difference_interval(sx, sy),
            "sct_p_value": inf.p_value(sx, sy),
            "sct_inference": ratio_inference(sx, sy),
        }
    return Comparison(
        ratio_normalised_iqm=pct.interval(pct.ratio_iqm, x, y, BOOTSTRAP_REPS, BOOTSTRAP_SEED),
        p_better=pct.interval(pct.p_better, x, y, BOOTSTRAP_REPS, BOOTSTRAP_SEED),
        ratio_normalised_iqm_calibration=measured_percentile("ratio_iqm", x, y),
        p_better_calibration=measured_percentile("p_better", x, y),
        ratio_of_means=round(float(raw_x.mean() / raw_y.mean()), 4),
        five_seed_ratio_of_means=spread,
        seeds=min(len(runs), len(baseline)),
        **sct,
    )
