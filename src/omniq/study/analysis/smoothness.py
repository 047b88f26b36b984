"""Smoothness per method with whole-policy intervals, and which of the paper's claims each measure tests.

Input: the `paths` of each `SetRecord` (`omniq.logs.measures.PathMeasures` of its evaluation log).
Each measure is one number per (seed, test set); a method's value is the mean over them with the
whole-policy bootstrap interval of `omniq.study.analysis.scores`, and fuzzy is compared with conventional
by the difference of those means, with both samples resampled by whole policies.

The paper makes two claims about smoothness. "Abrupt transitions of action" (of crisp states) is
about the decisions: it is tested by the command changes per control step and by the
back-and-forth cycles of the dominant state. "Smoother paths" is about the driven path: tested by
corners per metre (split into forced corners, within 2 s of moving after a new target appeared,
which any method makes, and mid-leg corners, which the paper's claim is about), reversals and
time turning in place. A measure that is undefined for a run (per metre of a run that never
moved, per control step of a run without any) is left out of the mean, not counted as 0; a
measure undefined for every run of a method is None.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from omniq.logs.measures import PathMeasures
from omniq.study.analysis import statistics as st
from omniq.study.analysis.results import Measures
from omniq.study.analysis.scores import BOOTSTRAP_REPS, BOOTSTRAP_SEED, rounded, set_matrix
from omniq.study.base.records import JobRecord

DECISIONS = '"abrupt transitions of action"'
PATHS = '"smoother paths"'


def _per_metre(name: str) -> Callable[[PathMeasures], float | None]:
    def value(paths: PathMeasures) -> float | None:
        count = getattr(paths, name)
        return None if count is None or paths.path_length_m <= 0 else count / paths.path_length_m

    return value


def _per_step(paths: PathMeasures) -> float | None:
    if not paths.control_steps or paths.command_changes is None:
        return None
    return paths.command_changes / paths.control_steps


@dataclass(frozen=True)
class Measure:
    """One smoothness measure: its key, how it reads, what it is per, the claim it tests."""

    key: str
    label: str
    unit: str
    claim: str
    value: Callable[[PathMeasures], float | None]


MEASURES = (
    Measure("command_changes_per_step", "command changes", "per control step", DECISIONS, _per_step),
    Measure(
        "back_and_forth",
        "back-and-forth cycles",
        "per test run",
        DECISIONS,
        lambda p: p.back_and_forth,
    ),
    Measure("corners_per_m", "corners", "per metre", PATHS, _per_metre("corners")),
    Measure("forced_corners_per_m", "forced corners", "per metre", PATHS, _per_metre("forced_corners")),
    Measure("midleg_corners_per_m", "mid-leg corners", "per metre", PATHS, _per_metre("midleg_corners")),
    Measure("reversals", "reversals", "per test run", PATHS, lambda p: p.reversals),
    Measure("turn_in_place_s", "turning in place", "s per test run", PATHS, lambda p: p.turn_in_place_s),
)


def _matrix(runs: list[JobRecord], measure: Measure) -> np.ndarray:
    """(seeds, test sets) values of `measure`, nan where it is undefined."""

    def value(s) -> float:
        number = measure.value(s.paths)
        return float("nan") if number is None else number

    return set_matrix(runs, value)


def _measured(runs: list[JobRecord]) -> bool:
    return bool(runs) and all(s.paths is not None for run in runs for s in run.sets)


def _interval(estimate: Callable[..., st.Interval], *matrices: np.ndarray) -> st.Interval | None:
    """`estimate` of the mean with the whole-policy bootstrap: the plain mean where every value is
    defined, else the mean of the defined ones; None where no value is defined."""
    undefined = any(np.isnan(m).any() for m in matrices)
    statistic = st.defined_mean if undefined else np.mean
    options = {"reps": BOOTSTRAP_REPS, "rng": BOOTSTRAP_SEED}
    interval = estimate(*matrices, statistic, undefined=undefined, **options)
    return None if np.isnan(interval.point) else rounded(interval)


def smoothness_summary(runs: list[JobRecord]) -> Measures:
    """Mean per (seed, test set) of every measure with its interval; empty for results without paths."""
    if not _measured(runs):
        return {}
    return {m.key: _interval(st.bootstrap_ci, _matrix(runs, m)) for m in MEASURES}


def smoothness_difference(runs: list[JobRecord], baseline: list[JobRecord]) -> Measures:
    """Mean of `runs` minus mean of `baseline` for every measure, with a whole-policy interval."""
    if not (_measured(runs) and _measured(baseline)):
        return {}
    return {m.key: _interval(st.difference_ci, _matrix(runs, m), _matrix(baseline, m)) for m in MEASURES}


SHAPE = ("path_ratio", "heading_change_rad_per_m", "yaw_change_rad", "rms_jerk")


def path_shape(runs: list[JobRecord]) -> dict[str, float | None]:
    """Mean over every (seed, test set) of the whole-path measures (path ratio, heading change per
    metre, yaw change, RMS jerk), undefined values left out (None if none is defined); empty for
    results without paths."""
    if not _measured(runs):
        return {}
    shape: dict[str, float | None] = {}
    for name in SHAPE:
        defined = [v for run in runs for s in run.sets if (v := getattr(s.paths, name)) is not None]
        shape[name] = round(float(np.mean(defined)), 4) if defined else None
    return shape
