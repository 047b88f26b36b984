"""Smoothness per method with whole-policy intervals, and which of the paper's claims each measure tests.

Input: the path measures of each `SetRecord`: its logged path's totals over the reached legs and
over the missed legs (`omniq.logs.measures.LegShape`) and the whole run's `PathMeasures`. Each
measure is one number per (seed, test set); a method's value is the mean over them with the
whole-policy bootstrap interval of `omniq.study.analysis.scores`, and a method is compared with
conventional by the difference of the mean per-seed values, with Welch's t interval and a two-sided
permutation p-value (`omniq.study.analysis.inference`). The measures of one comparison are one
family: their p-values are Holm-corrected (`omniq.study.analysis.resampling.holm`), and a measure is
*decided* where the corrected p-value is at most 0.05. At few seeds a family may be undecidable
(`smoothness_family`): at 5 seeds a side the exact test's smallest p-value is 2/252, and Holm over 7
measures needs 7 times that to be at most 0.05.

The paper makes two claims about smoothness. "Abrupt transitions of action" (of crisp states) is
about the decisions; "smoother paths" about the driven path. Two kinds of measure test them:

- **Threshold-free rates over the reached legs** (`THRESHOLD_FREE`), which no method wins by
  construction: the command's variation (the summed norm of every change of the command, in unit
  actions) per metre and per second (decisions); the heading change per metre and the RMS jerk
  (paths). Rates, so that a long run weighs like a short one; over the reached legs, so that a
  failed leg's dithering does not weigh in them. The same rates over the missed legs are reported
  apart (`missed_legs_summary`), not compared.
- **Threshold-based measures of the whole run** (`THRESHOLD_BASED`), marked as such: command
  changes per control step (changes of norm 1 or more: every switch between two Table IV actions
  counts, a fixed-speed blend's unit command only if it swings 60 degrees or more, so this one
  favours a blend by construction), corners per metre and mid-leg corners per metre (45 degrees
  within 0.6 m of path). The per-run counts (reversals, back-and-forth cycles, turning in place)
  stay in `omniq smoothness` and leave the study's summary.

A measure that is undefined for a run (no reached leg, no path, no control steps) is left out of
the mean, not counted as 0; a measure undefined for every run of a method is None.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from omniq.study.analysis import inference as inf
from omniq.study.analysis import statistics as st
from omniq.study.analysis.resampling import holm
from omniq.study.analysis.results import Family, Measures
from omniq.study.analysis.scores import BOOTSTRAP_REPS, BOOTSTRAP_SEED, rounded, set_matrix
from omniq.study.base.records import JobRecord, SetRecord

DECISIONS = '"abrupt transitions of action"'
PATHS = '"smoother paths"'
ALPHA = 0.05  # of the Holm-corrected family


def _per_metre(name: str) -> Callable[[SetRecord], float | None]:
    def value(record: SetRecord) -> float | None:
        paths = record.paths
        count = getattr(paths, name)
        return None if count is None or paths.path_length_m <= 0 else count / paths.path_length_m

    return value


def _per_step(record: SetRecord) -> float | None:
    paths = record.paths
    if not paths.control_steps or paths.command_changes is None:
        return None
    return paths.command_changes / paths.control_steps


def _leg_rate(name: str, group: str = "reached_legs") -> Callable[[SetRecord], float | None]:
    def value(record: SetRecord) -> float | None:
        legs = getattr(record, group)
        return None if legs is None else legs.rates()[name]

    return value


@dataclass(frozen=True)
class Measure:
    """One smoothness measure: its key, how it reads, what it is per, the claim it tests, whether it
    is free of thresholds."""

    key: str
    label: str
    unit: str
    claim: str
    value: Callable[[SetRecord], float | None]
    threshold_free: bool = True


LEG_RATES = (
    ("command_variation_per_m", "command variation", "per metre", DECISIONS),
    ("command_variation_per_s", "command variation", "per second", DECISIONS),
    ("heading_change_rad_per_m", "heading change", "rad per metre", PATHS),
    ("rms_jerk", "RMS jerk", "m/s^3", PATHS),
)
THRESHOLD_FREE = tuple(
    Measure(key, label, f"{unit}, reached legs", claim, _leg_rate(key))
    for key, label, unit, claim in LEG_RATES
)
THRESHOLD_BASED = (
    Measure("command_changes_per_step", "command changes", "per control step", DECISIONS, _per_step, False),
    Measure("corners_per_m", "corners", "per metre", PATHS, _per_metre("corners"), False),
    Measure(
        "midleg_corners_per_m", "mid-leg corners", "per metre", PATHS, _per_metre("midleg_corners"), False
    ),
)
MEASURES = THRESHOLD_FREE + THRESHOLD_BASED
MISSED_LEGS = tuple(
    Measure(key, label, f"{unit}, missed legs", claim, _leg_rate(key, "missed_legs"))
    for key, label, unit, claim in LEG_RATES
)


def _matrix(runs: list[JobRecord], measure: Measure) -> np.ndarray:
    """(seeds, test sets) values of `measure`, nan where it is undefined."""

    def value(s: SetRecord) -> float:
        number = measure.value(s)
        return float("nan") if number is None else number

    return set_matrix(runs, value)


def _measured(runs: list[JobRecord]) -> bool:
    return bool(runs) and all(
        s.paths is not None and s.reached_legs is not None for run in runs for s in run.sets
    )


def _options(*matrices: np.ndarray) -> dict:
    undefined = any(np.isnan(m).any() for m in matrices)
    statistic = st.defined_mean if undefined else np.mean
    return {"statistic": statistic, "undefined": undefined, "reps": BOOTSTRAP_REPS, "rng": BOOTSTRAP_SEED}


def _mean_interval(estimate: Callable[..., st.Interval], *matrices: np.ndarray) -> st.Interval | None:
    """`estimate` of the mean with the whole-policy bootstrap: the plain mean where every value is
    defined, else the mean of the defined ones; None where no value is defined."""
    options = _options(*matrices)
    statistic = options.pop("statistic")
    interval = estimate(*matrices, statistic, **options)
    return None if np.isnan(interval.point) else rounded(interval)


def smoothness_summary(runs: list[JobRecord], measures: tuple[Measure, ...] = MEASURES) -> Measures:
    """Mean per (seed, test set) of every measure with its interval; empty for results without paths."""
    if not _measured(runs):
        return {}
    return {m.key: _mean_interval(st.bootstrap_ci, _matrix(runs, m)) for m in measures}


def missed_legs_summary(runs: list[JobRecord]) -> Measures:
    """The threshold-free rates over the missed legs, apart (undefined for runs without a missed leg)."""
    return smoothness_summary(runs, MISSED_LEGS)


def smoothness_difference(runs: list[JobRecord], baseline: list[JobRecord]) -> Measures:
    """Mean of `runs` minus mean of `baseline` for every measure, per seed (each seed's mean over its
    sets where the measure is defined), with Welch's t interval (`inference.difference_interval`;
    None where a measure is undefined for every run of either)."""
    if not (_measured(runs) and _measured(baseline)):
        return {}
    return {
        m.key: inf.difference_interval(_matrix(runs, m), _matrix(baseline, m), digits=4) for m in MEASURES
    }


def smoothness_p_values(runs: list[JobRecord], baseline: list[JobRecord]) -> dict[str, float | None]:
    """The permutation p-value (`inference.p_value`, per seed) of every measure's difference, before
    correction (None where a measure is undefined; it then leaves the family)."""
    if not (_measured(runs) and _measured(baseline)):
        return {}
    return {m.key: inf.p_value(_matrix(runs, m), _matrix(baseline, m)) for m in MEASURES}


def smoothness_holm(raw: dict[str, float | None]) -> dict[str, float | None]:
    """Holm-corrected `smoothness_p_values`, the defined measures being one family."""
    defined = [k for k, p in raw.items() if p is not None]
    adjusted = dict(zip(defined, holm([raw[k] for k in defined])))
    return {k: None if k not in adjusted else round(adjusted[k], 4) for k in raw}


def smoothness_family(
    runs: list[JobRecord], baseline: list[JobRecord], raw: dict[str, float | None]
) -> Family | None:
    """Whether Holm over the defined measures can decide anything at these seed counts: the smallest
    p-value the permutation test can give, times the family's size, at most ALPHA."""
    size = sum(p is not None for p in raw.values())
    if not size:
        return None
    smallest = inf.smallest_p_value(len(runs), len(baseline))
    return Family(size, round(smallest, 6), smallest * size <= ALPHA)


SHAPE = ("path_ratio", "heading_change_rad_per_m", "yaw_change_rad", "rms_jerk")


def path_shape(runs: list[JobRecord]) -> dict[str, float | None]:
    """Mean over every (seed, test set) of the whole-path measures (path ratio, heading change per
    metre, yaw change, RMS jerk), undefined values left out (None if none is defined); empty for
    results without paths."""
    if not (runs and all(s.paths is not None for run in runs for s in run.sets)):
        return {}
    shape: dict[str, float | None] = {}
    for name in SHAPE:
        defined = [v for run in runs for s in run.sets if (v := getattr(s.paths, name)) is not None]
        shape[name] = round(float(np.mean(defined)), 4) if defined else None
    return shape
