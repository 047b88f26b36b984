"""Variants of one study against each other (`omniq compare FOLDER --pairs A B ...`): A minus B on
seven measures, each a difference of mean per-seed values with Welch's t 95 % interval and a
two-sided permutation p-value (the seed is the unit; `omniq.study.analysis.inference`, as the
report's), Holm-adjusted, every pair's measures one family. Where that family cannot reach 0.05 at
its seeds (the exact test's smallest p-value, 2/252 at 5 seeds a side, times the family's size above
0.05), `Contrasts.decidable` is false and the table prints no p-values. Each measure's test and
interval carry their size and coverage measured at the pair's seed counts on that measure's own
per-seed values (`omniq.study.analysis.calibration.calibrate`, `CALIBRATION_REPLICATES` simulated
studies), so a table at 5 seeds says how far its procedure holds there.

The measures: the test-set SCT, the final validation score, the area under the learning curve, the
mean validation score over the last quarter of the checkpoints and the worst one of their second
half (how steady the greedy policy stays while it keeps learning), the experience to validation
success 0.9 (a seed that never reaches it counts at the budget, censored as in the report's
learning curves) and the command variation per metre over the reached legs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from omniq.study.analysis import inference as inf
from omniq.study.analysis.calibration import calibrate
from omniq.study.analysis.curves import LATE_SHARE, first_crossing, late_window
from omniq.study.analysis.resampling import holm
from omniq.study.analysis.results import MIN_SEEDS
from omniq.study.analysis.scores import set_matrix
from omniq.study.analysis.smoothness import THRESHOLD_FREE
from omniq.study.analysis.statistics import Interval
from omniq.study.base.records import JobRecord, SetRecord, StudyRecord

SUCCESS = 0.9
ALPHA = 0.05
CALIBRATION_REPLICATES = 1000  # simulated studies per measure (size to about +-0.007 at 0.05)

Matrix = Callable[[list[JobRecord]], np.ndarray]


def _steps_to_success(run: JobRecord) -> float:
    curve = run.training.curve
    steps = [point.control_steps for point in curve]
    reached = first_crossing(np.array([point.success for point in curve]), steps, SUCCESS)
    return min(reached, float(steps[-1]))  # censored at the budget, as in the report's curves


def _scores(run: JobRecord) -> list[float]:
    return [point.score for point in run.training.curve]


def _late(scores: list[float], share: float) -> np.ndarray:
    """The last `share` of the checkpoints (at least one), as the report's late score takes them."""
    return late_window(np.array([scores]), share)


def _per_seed(value: Callable[[JobRecord], float]) -> Matrix:
    return lambda runs: np.array([[value(r)] for r in runs], dtype=float)


_VARIATION = next(m for m in THRESHOLD_FREE if m.key == "command_variation_per_m")


def _variation(record: SetRecord) -> float:
    value = _VARIATION.value(record)  # over the reached legs; None where no leg was reached
    return float("nan") if value is None else value


MEASURES: dict[str, Matrix] = {
    "SCT on the test sets": lambda runs: set_matrix(runs, lambda s: s.sct),
    "final validation score": _per_seed(lambda r: r.training.curve[-1].score),
    "AUC (validation score)": _per_seed(lambda r: float(np.mean(_scores(r)))),
    "late validation score (last quarter)": _per_seed(
        lambda r: float(np.mean(_late(_scores(r), LATE_SHARE)))
    ),
    "worst validation score (second half)": _per_seed(lambda r: float(np.min(_late(_scores(r), 0.5)))),
    "control steps to success 0.9": _per_seed(_steps_to_success),
    "command variation per metre": lambda runs: set_matrix(runs, _variation),
}
WITHOUT_CURVES = ("SCT on the test sets", "command variation per metre")
"""The measures a study without checkpoints (no learning curves) still has."""


def _has_curve(run: JobRecord) -> bool:
    return run.training is not None and bool(run.training.curve)


@dataclass(frozen=True)
class MeasureContrast:
    """One measure of a pair: each side's mean over seeds, A minus B with its Welch interval (None under
    2 seeds a side) and the permutation p-value, raw (1.0 without an interval) and Holm-adjusted."""

    measure: str
    mean_a: float
    mean_b: float
    difference: float
    interval: Interval | None
    p_value: float
    size_at_n: float | None  # the test's measured rejections of a true null at these seeds
    coverage_at_n: float | None  # the difference interval's measured coverage at these seeds
    holm_p: float  # adjusted over the whole family (every pair's measures)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        keys = ("measure", "mean_a", "mean_b", "difference", "p_value", "size_at_n", "coverage_at_n")
        data = {k: getattr(self, k) for k in (*keys, "holm_p")}
        return {**data, "interval": None if self.interval is None else self.interval.as_dict()}


@dataclass(frozen=True)
class PairContrast:
    """Variant `a` against its reference `b`, `seeds` a side (the smaller side's count)."""

    a: str
    b: str
    seeds: int
    measures: tuple[MeasureContrast, ...]

    @property
    def reliable(self) -> bool:
        """Whether both sides have the `MIN_SEEDS` seeds the table prints an interval for."""
        return self.seeds >= MIN_SEEDS

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        measures = [m.to_dict() for m in self.measures]
        return {
            "a": self.a,
            "b": self.b,
            "seeds": self.seeds,
            "reliable": self.reliable,
            "measures": measures,
        }


@dataclass(frozen=True)
class Contrasts:
    """Every pair's contrasts, one Holm family; `smallest_p` the least raw p-value the exact test can
    give at the pairs' seeds (the largest over the pairs)."""

    pairs: tuple[PairContrast, ...]
    smallest_p: float
    measures: tuple[str, ...]  # of `MEASURES`: all, or `WITHOUT_CURVES` where a run has no learning curve

    @property
    def family(self) -> int:
        """How many comparisons the Holm correction spans."""
        return sum(len(p.measures) for p in self.pairs)

    @property
    def decidable(self) -> bool:
        """Whether the family can reach `ALPHA` at all at these seeds."""
        return self.smallest_p * self.family <= ALPHA

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        pairs = [p.to_dict() for p in self.pairs]
        return {
            "family": self.family,
            "smallest_p": self.smallest_p,
            "decidable": self.decidable,
            "measures": list(self.measures),
            "pairs": pairs,
        }


def _calibration(x: np.ndarray, y: np.ndarray) -> tuple[float | None, float | None]:
    """(size, difference coverage) of the test and interval at x's and y's seed counts, measured on
    their own values; (None, None) under `MIN_SEEDS` a side or where every value is the same."""
    if min(x.size, y.size) < MIN_SEEDS or np.ptp(np.concatenate([x, y])) == 0:
        return None, None
    measured = calibrate(x, y, x.size, y.size, replicates=CALIBRATION_REPLICATES)
    return measured.size, measured.difference_coverage


def _contrast(x_runs: list[JobRecord], y_runs: list[JobRecord], name: str) -> tuple:
    """(mean A, mean B, A minus B, its interval or None, the raw p-value, size, coverage) of one
    measure."""
    x, y = inf.per_seed(MEASURES[name](x_runs)), inf.per_seed(MEASURES[name](y_runs))
    interval = inf.difference_interval(x, y) if min(x.size, y.size) >= 2 else None
    p_value = inf.p_value(x, y) if interval is not None else None
    mean_x, mean_y = (float(np.mean(v)) if v.size else math.nan for v in (x, y))  # no defined seed: nan
    p_value = 1.0 if p_value is None else p_value
    return mean_x, mean_y, mean_x - mean_y, interval, p_value, *_calibration(x, y)


def check_pairs(study: StudyRecord, pairs: Sequence[tuple[str, str]]) -> str | None:
    """What is wrong with `pairs` for `study` (a variant against itself, one it does not have), or None."""
    if not pairs:
        return "name at least one pair of variants (A B)"
    known = study.by_variant()
    for a, b in pairs:
        if a == b:
            return f"{a!r} against itself: name two different variants"
        for name in (a, b):
            if name not in known:
                return f"no variant {name!r} (the study has {', '.join(study.variant_order)})"
    return None


def contrast_variants(study: StudyRecord, pairs: Sequence[tuple[str, str]]) -> Contrasts:
    """Each pair's A minus B on every measure of `MEASURES` (`WITHOUT_CURVES` alone where a run of
    the pairs has no learning curve), Holm over all of them as one family. ValueError where
    `check_pairs` finds a fault."""
    problem = check_pairs(study, pairs)
    if problem is not None:
        raise ValueError(problem)
    runs = study.by_variant()
    named = [r for a, b in pairs for r in runs[a] + runs[b]]
    names = tuple(MEASURES) if all(_has_curve(r) for r in named) else WITHOUT_CURVES
    raw = [[_contrast(runs[a], runs[b], name) for name in names] for a, b in pairs]
    adjusted = iter(holm([row[4] for pair in raw for row in pair]))
    found = []
    for (a, b), rows in zip(pairs, raw):
        measures = tuple(MeasureContrast(name, *row, next(adjusted)) for name, row in zip(names, rows))
        found.append(PairContrast(a, b, min(len(runs[a]), len(runs[b])), measures))
    smallest = max(inf.smallest_p_value(p.seeds, p.seeds) for p in found)
    return Contrasts(tuple(found), smallest, names)
