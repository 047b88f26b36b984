"""What a tuning found, as typed values: each trial's scores from its jobs' records, and each method's
best trial. `TuningResult.trials_json` and `tune_json` are trials.json's and tune.json's content,
these classes their schema, key for key.

Scores: a seed's score is its final policy's mean SCT over the validation sets (each set's SCT the
mean over its legs, a missed target counting 0: `omniq.task.legs`), its success the share of the
sets' targets reached; a trial's score and success are the means over its seeds (so over seeds x
sets). A trial with a failed job (unstable physics) has no score and is never chosen. A method's best
trial is the one with the highest score (the first proposed among equals); with at least
`MIN_INTERVAL_SEEDS` seeds its score has a 95 % bootstrap interval over whole policies (a resampled
seed brings all its sets), with fewer it is flagged.

trials.json: `format_version`; `spec` (the spec's identity); `engine` (summed over the engine's runs:
jobs, reused, computed, failed, physics_steps, wall_time_s, rounds, engine, workers and the store);
`trials`, in the order proposed: `key`, `method`, `round` (0 for grid), `values` (the hyperparameters
searched), `q` (the whole QLearningConfig), `score`, `success` (null where a job failed),
`training_steps` (the seeds' mean control steps of experience: what the budget bought; the
curriculum's episodes end when it converges, so the caps are equal across methods and trials, not the
steps), `failed` (reasons), and `seeds`: per seed `seed`, `job` (its folder in the store), `score`,
`success`, `sets` ({name: SCT}), `episodes`, `training_steps` (control steps of experience),
`physics_steps` (the whole job's, evaluations included).

tune.json: `format_version`, `spec`, `note`, and `methods`: per method `trials` (scored / in all) and
`best`: `trial` (its key), `values`, `q`, `score`, `success`, `seeds`, `training_steps`, `interval`
({point, low, high} of the score, or null) and `interval_note` (why there is none), null where no
trial of the method has a score; and `default`: the `key`, `score` and `success` of the trial at
`QLearningConfig`'s defaults, where the space holds it (else null).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from omniq.errors import OmniqError
from omniq.learning.config import QLearningConfig
from omniq.study.analysis.statistics import Interval, bootstrap_ci
from omniq.study.base.records import JobRecord, RunTotals

TUNE_FORMAT_VERSION = 1
MIN_INTERVAL_SEEDS = 5  # seeds a best score needs for its interval
SELECTION_NOTE = (
    "each best score is the highest of several noisy scores on the validation sets, so it overstates "
    "what the chosen values give on fresh seeds and sets; read the verdicts from a study on the test sets"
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

    def to_dict(self) -> dict:
        """JSON-ready form (one of trials.json's trials)."""
        return {**asdict(self), "q": asdict(self.q)}


@dataclass(frozen=True)
class BestTrial:
    """A method's best trial, with its score's interval over whole policies (None with few seeds)."""

    trial: TrialResult
    interval: Interval | None
    interval_note: str

    def to_dict(self) -> dict:
        """JSON-ready form (tune.json's `best`)."""
        t = self.trial
        return {
            "trial": t.key,
            "values": t.values,
            "q": asdict(t.q),
            "score": t.score,
            "success": t.success,
            "seeds": len(t.seeds),
            "training_steps": t.training_steps,
            "interval": None if self.interval is None else self.interval.as_dict(),
            "interval_note": self.interval_note,
        }


@dataclass(frozen=True)
class MethodChoice:
    """One method's trials: how many scored, the best, and the trial at the defaults (where tried)."""

    scored: int
    trials: int
    best: BestTrial | None
    default: TrialResult | None  # the trial at omniq's defaults: what tuning gained

    def to_dict(self) -> dict:
        """JSON-ready form (one of tune.json's methods)."""
        default = self.default
        return {
            "trials": {"scored": self.scored, "all": self.trials},
            "best": None if self.best is None else self.best.to_dict(),
            "default": None
            if default is None
            else {"key": default.key, "score": default.score, "success": default.success},
        }


@dataclass(frozen=True)
class TuningResult:
    """A tuning's result: its spec's identity, how the engine ran, every trial and each method's choice."""

    spec: dict  # the JSON identity of the tuning's spec: the report needs nothing of the design
    engine: RunTotals
    trials: list[TrialResult]
    methods: dict[str, MethodChoice]
    note: str = SELECTION_NOTE

    def trials_json(self) -> dict:
        """trials.json's content."""
        return {
            "format_version": TUNE_FORMAT_VERSION,
            "spec": self.spec,
            "engine": self.engine.as_dict(),
            "trials": [t.to_dict() for t in self.trials],
        }

    def tune_json(self) -> dict:
        """tune.json's content (the figure aside)."""
        return {
            "format_version": TUNE_FORMAT_VERSION,
            "spec": self.spec,
            "note": self.note,
            "methods": {name: m.to_dict() for name, m in self.methods.items()},
        }


def seed_result(seed: int, job: str, record: JobRecord) -> SeedResult:
    """A seed's result from its job's record; OmniqError for a record without per-leg scores."""
    for s in record.sets:
        if not s.has_leg_scores:
            raise OmniqError(
                f"job {job} has no per-leg scores (computed before they existed); use another store"
            )
    scores = [s.sct for s in record.sets]
    curve = record.training.learning_curve if record.training else {}
    return SeedResult(
        seed,
        job,
        float(np.mean(scores)),
        float(np.mean([s.success for s in record.sets])),
        {s.name: s.sct for s in record.sets},
        record.training.episodes if record.training else 0,
        int(sum(curve.get("steps", []))),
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


def _best(trial: TrialResult) -> BestTrial:
    seeds = trial.seeds
    if len(seeds) < MIN_INTERVAL_SEEDS:
        return BestTrial(trial, None, f"{len(seeds)} seeds, fewer than {MIN_INTERVAL_SEEDS}: no interval")
    names = list(seeds[0].sets)
    matrix = np.array([[s.sets[n] for n in names] for s in seeds], dtype=float)
    return BestTrial(trial, bootstrap_ci(matrix, np.mean, rng=0), "95 % bootstrap over whole policies")


def best_trials(trials: Sequence[TrialResult], methods: Sequence[str]) -> dict[str, MethodChoice]:
    """Per method its best scored trial (the first among equal scores) and the trial at the defaults."""
    chosen: dict[str, MethodChoice] = {}
    for method in methods:
        own = [t for t in trials if t.method == method]
        scored = [t for t in own if t.score is not None]
        defaults = [t for t in scored if t.q == QLearningConfig()]
        best = _best(max(scored, key=lambda t: t.score)) if scored else None  # max keeps the first of equals
        chosen[method] = MethodChoice(len(scored), len(own), best, defaults[0] if defaults else None)
    return chosen
