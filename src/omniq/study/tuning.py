"""`omniq tune`: trials as jobs through the study engine, and each method's best trial
(`omniq.study.design.tuning` has the spec; `omniq.study.analysis.tuning` scores the trials, its
classes trials.json's and tune.json's schema; `omniq.study.report.tuning` writes the outputs).

A trial's jobs are policy jobs whose test sets are the validation sets; they live in the job store
like any study's, so a tuning resumes after an interruption, reuses what an earlier run computed,
and runs on Ray as on local workers. The grid sampler's trials all run at once; the tpe sampler
(Optuna's TPE, imported only then: `omniq.study.run.tuning`) proposes each method's trials in rounds
of `batch` through ask and tell: a round's jobs, every method's, run together, then each trial's
score is told. A trial with a failed job has no score; the next run computes the job again.
Each method's first trial is at the defaults (`omniq.study.design.rescoring`), and after the trials
each method's top 3 by selection score run again on 5 fresh seeds, in one more engine run, before the
best is named: the highest re-score (`omniq.study.analysis.tuning.best_trials`).
"""

from __future__ import annotations

import math
from functools import partial
from pathlib import Path

from omniq.files import TEMPORARIES, OutputKind
from omniq.inputs import read_json
from omniq.learning.config import QLearningConfig
from omniq.study.analysis.tuning import (
    TUNE_FORMAT_VERSION,
    TrialResult,
    TuningResult,
    best_trials,
    seed_result,
    top_trials,
    trial_result,
)
from omniq.study.base.jobspec import with_prerequisites
from omniq.study.base.records import JobRecord
from omniq.study.design.rescoring import (
    RESCORE_TOP,
    default_values,
    rescore_jobs,
    rescore_seeds,
    rescore_trial,
    tuning_trials,
)
from omniq.study.design.tuned import parse_best
from omniq.study.design.tuning import Trial, TuneSpec
from omniq.study.run.engine import EngineOptions, run_specs
from omniq.study.run.store import STORE_FOLDER, JobStore
from omniq.study.run.tuning import Proposer, Rounds, RunSpecs, StudyFactory, optuna_study
from omniq.task.training import TrainingConfig

FIGURE = "sensitivity.png"
TUNE_OUTPUT = OutputKind(
    "a tuning output",
    ("trials.json", "tune.json", FIGURE, STORE_FOLDER, *TEMPORARIES),
    ("trials.json", "tune.json", STORE_FOLDER),
)
"""What `omniq tune --out` writes (a tuning interrupted before trials.json holds its store)."""


def score_trial(
    trial: Trial, records: dict[str, JobRecord], failures: dict[str, str], round_: int = 0
) -> TrialResult:
    """The result of `trial` from its jobs' records (`failures`: reasons by job key)."""
    seeds = [seed_result(job.seed, job.name, records[job.key]) for job in trial.jobs if job.key in records]
    failed = [
        f"seed {job.seed}: {failures.get(job.key, 'not computed')}"
        for job in trial.jobs
        if job.key not in records
    ]
    return trial_result(trial.key, trial.method, dict(trial.values), seeds, failed, round_)


def planned_jobs(spec: TuneSpec) -> int:
    """How many jobs the tuning runs, the defaults' trials and the re-scoring's included (at most: a
    value proposed twice is one trial's jobs; a method with fewer scored trials re-scores fewer)."""
    if spec.sampler == "grid":
        trials = tuning_trials(spec)
        jobs = len(with_prerequisites([j for t in trials for j in t.jobs]))
        return jobs + rescore_jobs(spec, len(trials) // len(spec.methods))
    return len(spec.methods) * spec.trials * spec.seeds + rescore_jobs(spec, spec.trials)


def run_tuning(
    spec: TuneSpec,
    store: JobStore,
    options: EngineOptions,
    *,
    study_factory: StudyFactory | None = None,
    run: RunSpecs = run_specs,
) -> TuningResult:
    """Every trial through the engine (reusing the store), scored, and each method's best.
    `study_factory` makes the tpe sampler's studies (default `optuna_study`); `run` stands for
    `run_specs` in tests. The tpe sampler runs the engine once per round (each run measures the bare
    rate and starts its workers, or Ray)."""
    rounds = Rounds(store, planned_jobs(spec), options, run)
    if spec.sampler == "grid":
        trials = tuning_trials(spec)
        records, failures = rounds([j for t in trials for j in t.jobs])
        results = [score_trial(t, records, failures) for t in trials]
    else:
        results = _tpe(spec, rounds, study_factory)
    rescores = _rescore(spec, rounds, results)
    chosen = best_trials(results, spec.methods, rescores, RESCORE_TOP)
    seeds = tuple(rescore_seeds(spec))
    return TuningResult(spec.identity(), rounds.totals, results, chosen, list(rescores.values()), seeds)


def _rescore(spec: TuneSpec, rounds: Rounds, results: list[TrialResult]) -> dict[str, TrialResult]:
    """Each method's top trials by selection score on the re-scoring seeds, every method's jobs in
    one engine run: the re-scores by the selected trial's key."""
    top = [t for method in spec.methods for t in top_trials(results, method, RESCORE_TOP)]
    again = {t.key: rescore_trial(spec, t.method, t.values) for t in top}
    if not again:
        return {}
    records, failures = rounds([j for t in again.values() for j in t.jobs])
    return {key: score_trial(trial, records, failures) for key, trial in again.items()}


def _proposers(spec: TuneSpec, study_factory: StudyFactory | None) -> dict[str, Proposer]:
    """Per method an ask-and-tell proposer whose first trial is the defaults' (enqueued). Every
    method's study has the sampler's seed, so all methods start from the same random trials."""
    factory = study_factory or partial(optuna_study, startup_trials=spec.startup_trials)
    proposers = {m: Proposer(*factory(spec.seed), spec.space) for m in spec.methods}
    for proposer in proposers.values():
        proposer.enqueue(default_values(spec))
    return proposers


def first_round(spec: TuneSpec, study_factory: StudyFactory | None = None) -> list[Trial]:
    """The tpe sampler's first round of trials (what `run_tuning` proposes before any tell: the
    same every run), for --dry-run."""
    proposers = _proposers(spec, study_factory)
    size = min(spec.batch, spec.trials)
    return [spec.trial(m, p.ask()[1]) for m, p in proposers.items() for _ in range(size)]


def _tpe(spec: TuneSpec, rounds: Rounds, study_factory: StudyFactory | None) -> list[TrialResult]:
    """The tpe sampler's rounds: per method `batch` asks, every method's jobs at once, then the tells."""
    proposers = _proposers(spec, study_factory)
    results: list[TrialResult] = []
    for round_ in range(math.ceil(spec.trials / spec.batch)):
        size = min(spec.batch, spec.trials - round_ * spec.batch)
        asked = [
            (method, handle, spec.trial(method, values))
            for method, proposer in proposers.items()
            for handle, values in (proposer.ask() for _ in range(size))
        ]
        records, failures = rounds([j for _, _, trial in asked for j in trial.jobs])
        for method, handle, trial in asked:
            result = score_trial(trial, records, failures, round_)
            proposers[method].tell(handle, result.score)
            results.append(result)
    return results


# -- using the result -------------------------------------------------------------------------
STUDY_TRAINING = ("max_episodes", "continuation_episodes", "budget_steps")  # what a study sets itself


def load_best(path: str | Path) -> tuple[dict[str, QLearningConfig], dict[str, object]]:
    """From a tune.json: per tuned method its best trial's Q-learning settings, and the training
    settings the tuning trained with (those a study sets itself: `STUDY_TRAINING`, defaults filled
    in), so a study at each method's best trains as its trials did. ConfigError (one line) on a
    file that is not a tune.json or a method without a scored trial."""
    tuned, training = parse_best(read_json(path, "tune.json"), str(path), TUNE_FORMAT_VERSION)
    defaults = TrainingConfig(method="conventional")
    return tuned, {key: training.get(key, getattr(defaults, key)) for key in STUDY_TRAINING}
