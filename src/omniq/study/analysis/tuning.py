"""What a tuning found, as typed values: each trial's scores from its jobs' records, and each method's
best trial. `TuningResult.trials_json` and `tune_json` are trials.json's and tune.json's content,
these classes their schema, key for key.

Scores: a seed's score is its final policy's mean SCT over the validation sets (each set's SCT the
mean over its legs, a missed target counting 0: `omniq.task.legs`), its success the share of the
sets' targets reached; a trial's score and success are the means over its seeds (so over seeds x
sets): its selection score. A trial with a failed job (unstable physics) has no score and is never
chosen. Each method's top trials by selection score (the first proposed among equals) are re-scored
on fresh seeds (`omniq.study.design.rescoring`), and its best is the one with the highest re-score
(the higher selection score among equals): the best of several noisy selection scores overstates what
its values give, the re-score does not. With at least `MIN_INTERVAL_SEEDS` re-scoring seeds the
re-score has a 95 % bootstrap interval over whole policies (a resampled seed brings all its sets).

trials.json: `format_version`; `spec` (the spec's identity); `engine` (summed over the engine's runs:
jobs, reused, computed, failed, physics_steps, wall_time_s, rounds, engine, workers and the store);
`trials`, in the order proposed: `key`, `method`, `round` (0 for grid), `values` (the hyperparameters
searched), `q` (the whole QLearningConfig), `score`, `success` (null where a job failed),
`default` (whether it is the trial at `QLearningConfig`'s defaults), `training_steps` (the seeds'
mean control steps of experience: what the budget bought; the
curriculum's episodes end when it converges, so the caps are equal across methods and trials, not the
steps), `failed` (reasons), and `seeds`: per seed `seed`, `job` (its folder in the store), `score`,
`success`, `sets` ({name: SCT}), `episodes`, `training_steps` (control steps of experience),
`physics_steps` (the whole job's, evaluations included); `rescore_seeds`, and `rescores`: the
re-scoring trials, in the same form.

tune.json: `format_version`, `spec`, `note`, `rescore_seeds`, and `methods`: per method `trials`
(scored / in all), `rescored` (its top trials by selection score, best first, each as `best` is) and
`best`: `trial` (its key), `values`, `q`, `default` (whether it is the defaults' trial), `selection`
({`key`, `score`, `success`, `seeds`, `training_steps`} on the spec's seeds) and `rescore` (the same
on the re-scoring seeds, with `interval`: {point, low, high} of the score or null, and
`interval_note`); null where no trial of the method has a re-score. `default`: the `key`, `score`,
`success` and `rescore` (its re-score, null where it was not among the top) of the defaults' trial.
`paired`: the configurations every method was scored at (a grid's, or a sampler's start-up trials
drawn with one seed for all: the same values), `configurations` their count and per method beside
`reference` (the first method) `higher` (in how many it scored above the reference), `ties` and
`sign_p_value` (the exact two-sided sign test over the untied configurations).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import stats

from omniq.errors import OmniqError
from omniq.learning.config import QLearningConfig
from omniq.study.analysis.statistics import Interval, bootstrap_ci
from omniq.study.base.records import JobRecord, RunTotals

TUNE_FORMAT_VERSION = 2  # 2: the defaults' trial, the re-scoring
MIN_INTERVAL_SEEDS = 5  # seeds a best score needs for its interval
SELECTION_NOTE = (
    "each best score is the highest of several noisy scores on the validation sets, so it overstates "
    "what the chosen values give on fresh seeds and sets, so each method's top trials are re-scored on "
    "fresh seeds and the best is the highest re-score; read the verdicts from a study on the test sets"
)


@dataclass(frozen=True)
class SeedResult:
    """One seed of a trial: its final policy on the validation sets."""

    seed: int
    job: str  # its folder in the store
    score: float  # mean SCT over the sets
    success: float  # share of the sets' targets reached
    sets: dict[str, float]  # SCT per set
    episodes: int
    training_steps: int  # control steps of experience
    physics_steps: int  # the whole job's, evaluations included


@dataclass(frozen=True)
class TrialResult:
    """One trial: a method with one set of values, scored over its seeds (None where a job failed)."""

    key: str
    method: str
    round: int  # the tpe round that proposed it (0 for grid)
    values: dict[str, float]  # the hyperparameters searched
    q: QLearningConfig  # the whole configuration they give
    score: float | None
    success: float | None
    training_steps: float | None  # the seeds' mean control steps of experience (None without a seed)
    failed: list[str]
    seeds: list[SeedResult]

    @property
    def is_default(self) -> bool:
        """Whether this is the trial at `QLearningConfig`'s defaults."""
        return self.q == QLearningConfig()

    def summary(self) -> dict:
        """Its key and scores over its seeds (tune.json's `selection` and `rescore`)."""
        seeds = [s.seed for s in self.seeds]
        return {"key": self.key, "score": self.score, "success": self.success, "seeds": seeds,
                "training_steps": self.training_steps}  # fmt: skip

    def to_dict(self) -> dict:
        """JSON-ready form (one of trials.json's trials)."""
        return {**asdict(self), "q": asdict(self.q), "default": self.is_default}


@dataclass(frozen=True)
class BestTrial:
    """One of a method's top trials by selection score and its re-score on fresh seeds, with the
    re-score's interval over whole policies (None with few seeds or a failed job)."""

    trial: TrialResult  # as selected, on the spec's seeds
    rescore: TrialResult  # its values again on the re-scoring seeds
    interval: Interval | None
    interval_note: str

    def to_dict(self) -> dict:
        """JSON-ready form (tune.json's `best`)."""
        t = self.trial
        interval = None if self.interval is None else self.interval.as_dict()
        rescore = {**self.rescore.summary(), "interval": interval, "interval_note": self.interval_note}
        return {"trial": t.key, "values": t.values, "q": asdict(t.q), "default": t.is_default,
                "selection": t.summary(), "rescore": rescore}  # fmt: skip


@dataclass(frozen=True)
class MethodChoice:
    """One method's trials: how many scored, its top trials re-scored, the best of them, and the
    trial at the defaults (None where its job failed)."""

    scored: int
    trials: int
    best: BestTrial | None
    default: TrialResult | None  # the trial at omniq's defaults: what tuning gained
    rescored: tuple[BestTrial, ...] = ()  # the top trials by selection score, in that order

    def to_dict(self) -> dict:
        """JSON-ready form (one of tune.json's methods)."""
        d = self.default
        again = next((b.rescore.score for b in self.rescored if d is not None and b.trial.key == d.key), None)
        default = None if d is None else {"key": d.key, "score": d.score, "success": d.success}
        return {
            "trials": {"scored": self.scored, "all": self.trials},
            "best": None if self.best is None else self.best.to_dict(),
            "rescored": [b.to_dict() for b in self.rescored],
            "default": None if default is None else {**default, "rescore": again},
        }


@dataclass(frozen=True)
class TuningResult:
    """A tuning's result: its spec's identity, how the engine ran, every trial and each method's choice."""

    spec: dict  # the JSON identity of the tuning's spec: the report needs nothing of the design
    engine: RunTotals
    trials: list[TrialResult]
    methods: dict[str, MethodChoice]
    rescores: list[TrialResult] = field(default_factory=list)  # the re-scoring trials
    rescore_seeds: tuple[int, ...] = ()
    note: str = SELECTION_NOTE

    def trials_json(self) -> dict:
        """trials.json's content."""
        return {
            "format_version": TUNE_FORMAT_VERSION,
            "spec": self.spec,
            "engine": self.engine.as_dict(),
            "trials": [t.to_dict() for t in self.trials],
            "rescore_seeds": list(self.rescore_seeds),
            "rescores": [t.to_dict() for t in self.rescores],
        }

    def tune_json(self) -> dict:
        """tune.json's content (the figure aside)."""
        return {
            "format_version": TUNE_FORMAT_VERSION,
            "spec": self.spec,
            "note": self.note,
            "rescore_seeds": list(self.rescore_seeds),
            "methods": {name: m.to_dict() for name, m in self.methods.items()},
            "paired": paired_configurations(self.trials, list(self.methods)),
        }


def paired_configurations(trials: Sequence[TrialResult], methods: Sequence[str]) -> dict:
    """How each method scored against the first of `methods` at the configurations all of them were
    scored at (tune.json's `paired`)."""
    scores: dict[str, dict[str, float]] = {}
    for t in trials:
        if t.score is not None:
            scores.setdefault(repr(sorted(t.values.items())), {}).setdefault(t.method, t.score)
    shared = [s for s in scores.values() if all(m in s for m in methods)]
    reference, versus = (methods[0] if methods else None), {}
    for method in methods[1:]:
        higher = sum(s[method] > s[reference] for s in shared)
        ties = sum(s[method] == s[reference] for s in shared)
        untied = len(shared) - ties
        p = stats.binomtest(higher, untied).pvalue if untied else None
        versus[method] = {"higher": higher, "ties": ties, "sign_p_value": p}
    return {"reference": reference, "configurations": len(shared), "versus": versus}


def seed_result(seed: int, job: str, record: JobRecord) -> SeedResult:
    """A seed's result from its job's record; OmniqError for a record without per-leg scores."""
    for s in record.sets:
        if not s.has_leg_scores:
            raise OmniqError(
                f"job {job} has no per-leg scores (computed before they existed); use another store"
            )
    scores = [s.sct for s in record.sets]
    steps = record.training.learning_curve.steps if record.training else []
    return SeedResult(
        seed,
        job,
        float(np.mean(scores)),
        float(np.mean([s.success for s in record.sets])),
        {s.name: s.sct for s in record.sets},
        record.training.episodes if record.training else 0,
        int(sum(steps)),
        record.physics_steps,
    )


def trial_result(
    key: str,
    method: str,
    values: Mapping[str, float],
    seeds: list[SeedResult],
    failed: list[str],
    round_: int = 0,
) -> TrialResult:
    """A trial's result from its computed seeds and the lines of its failed jobs."""
    whole = not failed
    return TrialResult(
        key,
        method,
        round_,
        dict(values),
        QLearningConfig(**values),
        float(np.mean([s.score for s in seeds])) if whole else None,
        float(np.mean([s.success for s in seeds])) if whole else None,
        float(np.mean([s.training_steps for s in seeds])) if seeds else None,
        list(failed),
        list(seeds),
    )


def top_trials(trials: Sequence[TrialResult], method: str, count: int) -> list[TrialResult]:
    """`method`'s `count` scored trials with the highest selection score, best first (the first
    proposed among equals; a trial tpe proposed twice counts once)."""
    firsts: dict[str, TrialResult] = {}
    for trial in trials:
        if trial.method == method and trial.score is not None:
            firsts.setdefault(trial.key, trial)
    return sorted(firsts.values(), key=lambda t: -t.score)[:count]  # sorted is stable


def _rescored(trial: TrialResult, rescore: TrialResult) -> BestTrial:
    seeds = rescore.seeds
    if rescore.score is None:
        return BestTrial(trial, rescore, None, f"a re-scoring job failed ({'; '.join(rescore.failed)})")
    if len(seeds) < MIN_INTERVAL_SEEDS:
        return BestTrial(
            trial, rescore, None, f"{len(seeds)} seeds, fewer than {MIN_INTERVAL_SEEDS}: no interval"
        )
    names = list(seeds[0].sets)
    matrix = np.array([[s.sets[n] for n in names] for s in seeds], dtype=float)
    interval = bootstrap_ci(matrix, np.mean, rng=0)
    return BestTrial(trial, rescore, interval, "95 % bootstrap over whole policies")


def best_trials(
    trials: Sequence[TrialResult], methods: Sequence[str], rescores: Mapping[str, TrialResult], top: int
) -> dict[str, MethodChoice]:
    """Per method: its `top` trials by selection score with their re-scores (`rescores`: by the
    selected trial's key), the best the highest re-score (the higher selection score among equals;
    None where every re-score failed), and the trial at the defaults."""
    chosen: dict[str, MethodChoice] = {}
    for method in methods:
        own = [t for t in trials if t.method == method]
        defaults = [t for t in own if t.score is not None and t.is_default]
        again = tuple(
            _rescored(t, rescores[t.key]) for t in top_trials(trials, method, top) if t.key in rescores
        )
        scored = [b for b in again if b.rescore.score is not None]
        best = max(scored, key=lambda b: b.rescore.score) if scored else None  # max keeps the first
        count = sum(t.score is not None for t in own)
        chosen[method] = MethodChoice(count, len(own), best, defaults[0] if defaults else None, again)
    return chosen
