"""Learning curves by experience: per variant the IQM over seeds at each checkpoint, and how much
experience each method needs.

Each policy job trained with checkpoints (`TrainingConfig.checkpoint_every = K`) carries its curve
(`TrainingRecord.curve`: the points of `omniq.task.checkpoints`, a validation score, the mean SCT,
and a success rate every K control steps). Per variant, at each checkpoint: the IQM over seeds of the
score and of the success rate, with a 95 % whole-policy bootstrap band (`statistics.bootstrap_ci`: the
seed is the unit, and with one rng seed every checkpoint sees the same resampled seeds). Seeds share K
and, with a budget, the budget, so they share their checkpoints; without a budget each seed's curve
ends with its training, and the variant's curve is truncated to the shortest (`truncated`, with every
seed's own length in `seed_points`).

Per variant, on the IQM curve:

- `to_score_90`: the experience (control steps) at which the IQM score first reaches 90 % of its own
  final value (the last common checkpoint's);
- `to_success_90`: the experience at which the IQM success rate first reaches 0.9;
- `auc`: the area under each seed's score curve normalised by the experience it spans, the mean
  score over the checkpoints (with checkpoints every K steps up to a budget that is a multiple of K,
  the area over the budget), as the IQM over seeds;
- `late`: each seed's mean score over the last quarter of the checkpoints (LATE_SHARE, at least one),
  as the IQM over seeds: what training that keeps learning gives at a random late moment, where the
  last checkpoint alone can fall into a single checkpoint's collapse (docs/findings/resolution.md, "The dips").

A crossing is known only to the two checkpoints that bracket it: it is reported as (`after`, point]
(interval-censored), and its interval's low end is the checkpoint before the low resamples'
crossing. Each crossing has a bootstrap interval over seeds in which a resample that never gets there counts
as censored at the last checkpoint (the budget), not dropped: `point_censored` and `high_censored`
say where a value is only a lower bound (">= budget"). A final IQM score of 0 never reaches "90 % of
itself": censored too.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from omniq.study.analysis.statistics import Interval, bootstrap_ci, iqm
from omniq.study.base.records import JobRecord, StudyRecord

SCORE_SHARE = 0.9  # to_score_90: this share of the variant's own final IQM score
SUCCESS_LEVEL = 0.9  # to_success_90: this IQM success rate
LATE_SHARE = 0.25  # late: the mean over this last share of the checkpoints
REPS = 2000


@dataclass(frozen=True)
class Crossing:
    """The experience (control steps) at which a curve first reaches a level, with its interval over
    seeds; a value that never gets there is `censored_at` (the last checkpoint's control steps)."""

    steps: Interval
    censored_at: int
    point_censored: bool  # the IQM curve itself never gets there: `steps.point` is a lower bound
    high_censored: bool  # some resamples never get there: `steps.high` is a lower bound
    after: int = 0  # the checkpoint before `steps.point` (0: none): the crossing lies in (after, point]

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "steps": self.steps.as_dict(),
            "after": self.after,
            "censored_at": self.censored_at,
            "point_censored": self.point_censored,
            "high_censored": self.high_censored,
        }


@dataclass(frozen=True)
class VariantCurve:
    """One variant's learning curve over its seeds, and its experience to the thresholds."""

    seeds: int
    seed_points: list[int]  # each seed's own number of checkpoints
    truncated: bool  # the seeds' curves differ in length: all cut to the shortest
    control_steps: list[int]
    score: list[Interval]  # IQM over seeds of the mean SCT on the validation sets, per checkpoint
    success: list[Interval]  # IQM over seeds of the share of validation targets reached
    to_score_90: Crossing
    to_success_90: Crossing
    auc: Interval  # IQM over seeds of the mean score over the checkpoints
    late: Interval  # IQM over seeds of the mean score over the last LATE_SHARE of the checkpoints

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "seeds": self.seeds,
            "seed_points": list(self.seed_points),
            "truncated": self.truncated,
            "control_steps": list(self.control_steps),
            "score": [i.as_dict() for i in self.score],
            "success": [i.as_dict() for i in self.success],
            "to_score_90": self.to_score_90.to_dict(),
            "to_success_90": self.to_success_90.to_dict(),
            "auc": self.auc.as_dict(),
            "late": self.late.as_dict(),
        }


@dataclass(frozen=True)
class CurveAnalysis:
    """The learning curves of every variant that trained with checkpoints."""

    budget_steps: int | None  # the study's budget (None: trainings ran to their episode counts)
    checkpoint_every: int | None
    variants: dict[str, VariantCurve]
    skipped: dict[str, str]  # variants with curves left out, and why
    validation_sets: tuple[int, int] = (1, 4)  # the first and last validation set (1-based) scored

    def to_dict(self) -> dict:
        """JSON-ready form (results.json's analysis "curves")."""
        return {
            "budget_steps": self.budget_steps,
            "checkpoint_every": self.checkpoint_every,
            "variants": {k: v.to_dict() for k, v in self.variants.items()},
            "skipped": dict(self.skipped),
            "validation_sets": list(self.validation_sets),
        }


def checkpoint_intervals(matrix: np.ndarray, reps: int = REPS, confidence: float = 0.95) -> list[Interval]:
    """Per checkpoint (column), the IQM over seeds (rows) with its percentile bootstrap interval over
    whole policies: `bootstrap_ci(matrix[:, [j]], iqm, reps=reps, rng=0)` for every j, computed at once
    from the same resampled seeds (each replicate draws its rows as `statistics` does)."""
    matrix = np.asarray(matrix, dtype=float)
    gen, n = np.random.default_rng(0), matrix.shape[0]
    replicates = np.array([iqm_curve(matrix[gen.integers(0, n, size=n)]) for _ in range(reps)])
    alpha = 1.0 - confidence
    low, high = np.percentile(replicates, [100 * alpha / 2, 100 * (1 - alpha / 2)], axis=0)
    return [Interval(float(p), float(a), float(b)) for p, a, b in zip(iqm_curve(matrix), low, high)]


CENSORED = 0.5  # a resample that never gets there: the last checkpoint plus this, as a marker


def first_crossing(curve: np.ndarray, steps: Sequence[int], level: float) -> float:
    """The control steps of the first point of `curve` at or above `level`; where none is, the last
    point's steps plus CENSORED (a marker above every checkpoint: the value is censored there)."""
    hits = np.flatnonzero(np.asarray(curve, dtype=float) >= level - 1e-12)
    return float(steps[hits[0]]) if hits.size else float(steps[-1]) + CENSORED


def late_window(matrix: np.ndarray, share: float = LATE_SHARE) -> np.ndarray:
    """The last `share` of the checkpoints (columns) of a (seeds, checkpoints) matrix, at least one."""
    return matrix[:, -max(1, int(round(share * matrix.shape[1]))) :]


def iqm_curve(matrix: np.ndarray) -> np.ndarray:
    """The IQM over seeds (rows) at each checkpoint (column): `statistics.iqm` of every column at once."""
    values = np.sort(np.asarray(matrix, dtype=float), axis=0)
    cut = int(0.25 * values.shape[0])
    return values[cut : values.shape[0] - cut].mean(axis=0)


def to_own_final(steps: Sequence[int], share: float = SCORE_SHARE) -> Callable[[np.ndarray], float]:
    """The statistic: experience at which the IQM curve first reaches `share` of its own last value."""

    def statistic(matrix: np.ndarray) -> float:
        curve = iqm_curve(matrix)
        if curve[-1] <= 0:  # never learned anything: a share of nothing is no threshold
            return float(steps[-1]) + CENSORED
        return first_crossing(curve, steps, share * curve[-1])

    return statistic


def to_level(steps: Sequence[int], level: float = SUCCESS_LEVEL) -> Callable[[np.ndarray], float]:
    """The statistic: experience at which the IQM curve first reaches `level`."""

    def statistic(matrix: np.ndarray) -> float:
        return first_crossing(iqm_curve(matrix), steps, level)

    return statistic


def _before(steps: Sequence[int], value: float) -> int:
    """The last checkpoint before `value` (0 where none is): a crossing seen at a checkpoint happened
    after the one before it."""
    earlier = [int(s) for s in steps if s < value]
    return earlier[-1] if earlier else 0


def crossing(matrix: np.ndarray, steps: Sequence[int], statistic: Callable, reps: int = REPS) -> Crossing:
    """`statistic` (to_own_final or to_level) of the (seeds, checkpoints) `matrix` with its bootstrap
    interval over seeds; a censored resample counts at the last checkpoint, and an end of the interval
    that censored resamples make (above the last checkpoint) is reported there, flagged. A crossing is
    known only to its checkpoint interval (interval-censored): the point is the bracket (`after`,
    point], and the interval's low end is the checkpoint before the low resamples' crossing."""
    raw = bootstrap_ci(matrix, statistic, reps=reps, rng=0)
    last = int(steps[-1])
    point, high = min(raw.point, float(last)), min(raw.high, float(last))
    interval = Interval(point, float(_before(steps, raw.low)), high)
    after = last if raw.point > last else _before(steps, raw.point)
    return Crossing(interval, last, raw.point > last, raw.high > last, after)


def variant_curve(runs: Sequence[JobRecord], reps: int = REPS) -> VariantCurve:
    """The learning curve of one variant's runs (each with a curve); ValueError where their
    checkpoints disagree (different K)."""
    return points_curve(
        [[(p.control_steps, p.score, p.success) for p in r.training.curve] for r in runs], reps
    )


def points_curve(curves: Sequence[Sequence[tuple[int, float, float]]], reps: int = REPS) -> VariantCurve:
    """The learning curve of one method's seeds, each a list of (control steps, score, success) per
    checkpoint (any learner's: `variant_curve` reads a study's records, a deep baseline gives its own);
    ValueError where their checkpoints disagree."""
    lengths = [len(c) for c in curves]
    n = min(lengths)
    steps = [int(p[0]) for p in curves[0][:n]]
    for curve in curves[1:]:
        if [int(p[0]) for p in curve[:n]] != steps:
            raise ValueError("the seeds' checkpoints fall at different control steps")
    score = np.array([[p[1] for p in c[:n]] for c in curves], dtype=float)
    success = np.array([[p[2] for p in c[:n]] for c in curves], dtype=float)
    bands = {"score": checkpoint_intervals(score, reps), "success": checkpoint_intervals(success, reps)}

    return VariantCurve(
        seeds=len(curves),
        seed_points=lengths,
        truncated=len(set(lengths)) > 1,
        control_steps=steps,
        score=bands["score"],
        success=bands["success"],
        to_score_90=crossing(score, steps, to_own_final(steps), reps),
        to_success_90=crossing(success, steps, to_level(steps), reps),
        auc=bootstrap_ci(score.mean(axis=1, keepdims=True), iqm, reps=reps, rng=0),
        late=bootstrap_ci(late_window(score).mean(axis=1, keepdims=True), iqm, reps=reps, rng=0),
    )


def learning_curves(study: StudyRecord, reps: int = REPS) -> CurveAnalysis | None:
    """The curves of every variant whose runs all carry one (None where no run has a curve)."""
    variants, skipped = {}, {}
    evaluation_only = {v["name"] for v in study.config.get("variants", []) if v.get("learned_by")}
    for name, runs in study.by_variant().items():
        if name in evaluation_only:  # another variant's tables, and so its curve
            continue
        trained = [r for r in runs if r.training is not None and r.training.curve]
        if not trained:
            continue
        if len(trained) < len(runs):
            skipped[name] = f"{len(runs) - len(trained)} of {len(runs)} seeds have no curve"
            continue
        try:
            variants[name] = variant_curve(trained, reps)
        except ValueError as exc:
            skipped[name] = str(exc)
    if not variants and not skipped:
        return None
    budget, every = study.config.get("budget_steps"), study.config.get("checkpoint_every")
    first, count = study.config.get("checkpoint_first_set", 0), study.config.get("checkpoint_sets", 4)
    return CurveAnalysis(budget, every, variants, skipped, (first + 1, first + count))
