"""`omniq tune`: trials as jobs through the study engine, their scores, and each method's best trial
(`omniq.study.design.tuning` has the spec; `omniq.study.report.tuning` writes the outputs).

A trial's jobs are policy jobs whose test sets are the validation sets; they live in the job store
like any study's, so a tuning resumes after an interruption, reuses what an earlier run computed,
and runs on Ray as on local workers. The grid sampler's trials all run at once; the tpe sampler
(Optuna's TPE, imported only then) proposes each method's trials in rounds of `batch` through
ask and tell: a round's jobs, every method's, run together, then each trial's score is told.

Scores: a seed's score is its final policy's mean SCT over the validation sets (each set's SCT the
mean over its legs, a missed target counting 0: `omniq.task.legs`), its success the share of the
sets' targets reached; a trial's score and success are the means over its seeds (so over seeds x
sets). A trial with a failed job (unstable physics) has no score and is never chosen; the next run
computes the job again. A method's best trial is the one with the highest score (the first
proposed among equals); with at least `MIN_INTERVAL_SEEDS` seeds its score has a 95 % bootstrap
interval over whole policies (a resampled seed brings all its sets), with fewer it is flagged.

trials.json, where its schema is written down: `format_version`; `spec` (the spec's identity);
`engine` (summed over the engine's runs: jobs, reused, computed, failed, physics_steps,
wall_time_s, rounds, and the store); `trials`, in the order proposed: `key`, `method`, `round`
(0 for grid), `values` (the hyperparameters searched), `q` (the whole QLearningConfig), `score`,
`success` (null where a job failed), `training_steps` (the seeds' mean control steps of experience:
what the budget bought; the curriculum's episodes end when it converges, so the caps are equal
across methods and trials, not the steps), `failed` (reasons), and `seeds`: per seed `seed`, `job`
(its folder in the store), `score`, `success`, `sets` ({name: SCT}), `episodes`,
`training_steps` (control steps of experience), `physics_steps` (the whole job's, evaluations included).

tune.json: `format_version`, `spec`, `note`, and `methods`: per method `trials` (scored / in
all) and `best`: `trial` (its key), `values`, `q`, `score`, `success`, `seeds`, `training_steps`, `interval`
({point, low, high} of the score, or null) and `interval_note` (why there is none), null where no
trial of the method has a score; and `default`: the `key`, `score` and `success` of the trial at
`QLearningConfig`'s defaults, where the space holds it (else null).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np

from omniq.errors import ConfigError, OmniqError
from omniq.files import TEMPORARIES, OutputKind
from omniq.inputs import read_json
from omniq.learning.config import QLearningConfig
from omniq.study.analysis.statistics import bootstrap_ci
from omniq.study.base.jobspec import JobSpec, with_prerequisites
from omniq.study.base.records import JobRecord
from omniq.study.design.tuning import Range, Trial, TuneSpec
from omniq.study.run.engine import BARE_SECONDS, run_specs
from omniq.study.run.store import STORE_FOLDER, JobStore
from omniq.task.training import TrainingConfig

TUNE_FORMAT_VERSION = 1
MIN_INTERVAL_SEEDS = 5  # seeds a best score needs for its interval
FIGURE = "sensitivity.png"
TUNE_OUTPUT = OutputKind(
    "a tuning output",
    ("trials.json", "tune.json", FIGURE, STORE_FOLDER, *TEMPORARIES),
    ("trials.json", "tune.json", STORE_FOLDER),
)
"""What `omniq tune --out` writes (a tuning interrupted before trials.json holds its store)."""

SELECTION_NOTE = (
    "each best score is the highest of several noisy scores on the validation sets, so it overstates "
    "what the chosen values give on fresh seeds and sets; read the verdicts from a study on the test sets"
)
OPTUNA_MISSING = 'the tpe sampler needs Optuna: pip install -e ".[tune]" (or pip install "optuna>=3.5")'

Progress = Callable[[int, int, str], None]
RunSpecs = Callable[..., tuple[dict[str, JobRecord], object]]  # `run_specs`'s signature


# -- the tpe sampler's glue -------------------------------------------------------------------
def check_optuna() -> None:
    """ConfigError (one line) where Optuna, the tpe sampler's, is not installed."""
    try:
        import optuna  # noqa: F401
    except ImportError:
        raise ConfigError(OPTUNA_MISSING) from None


def optuna_study(seed: int) -> tuple[object, object]:
    """A new Optuna study maximising the score with TPE seeded by `seed`, and the state a failed
    trial is told with."""
    check_optuna()
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.TPESampler(seed=seed))
    return study, optuna.trial.TrialState.FAIL


StudyFactory = Callable[[int], tuple[object, object]]  # seed -> (study with ask/tell, failed state)


class Proposer:
    """One method's ask and tell on an Optuna-like study: `ask` a trial's values from the space,
    `tell` its score (None: failed)."""

    def __init__(self, study: object, failed_state: object, space: dict[str, Range]) -> None:
        self.study, self.failed_state, self.space = study, failed_state, space

    def ask(self) -> tuple[object, dict[str, float]]:
        handle = self.study.ask()
        values = {n: handle.suggest_float(n, r.low, r.high, log=r.log) for n, r in self.space.items()}
        return handle, values

    def tell(self, handle: object, score: float | None) -> None:
        if score is None:
            self.study.tell(handle, state=self.failed_state)
        else:
            self.study.tell(handle, score)


# -- scores -----------------------------------------------------------------------------------
def _seed_entry(job: JobSpec, record: JobRecord) -> dict:
    for s in record.sets:
        if not s.has_leg_scores:
            raise OmniqError(
                f"job {job.name} has no per-leg scores (computed before they existed); use another store"
            )
    scores = [s.sct for s in record.sets]
    curve = record.training.learning_curve if record.training else {}
    return {
        "seed": job.seed,
        "job": job.name,
        "score": float(np.mean(scores)),
        "success": float(np.mean([s.success for s in record.sets])),
        "sets": {s.name: s.sct for s in record.sets},
        "episodes": record.training.episodes if record.training else 0,
        "training_steps": int(sum(curve.get("steps", []))),
        "physics_steps": record.physics_steps,
    }


def score_trial(
    trial: Trial, records: dict[str, JobRecord], failures: dict[str, str], round_: int = 0
) -> dict:
    """trials.json's entry of `trial` from its jobs' records (`failures`: reasons by job key)."""
    seeds = [_seed_entry(job, records[job.key]) for job in trial.jobs if job.key in records]
    failed = [
        f"seed {job.seed}: {failures.get(job.key, 'not computed')}"
        for job in trial.jobs
        if job.key not in records
    ]
    whole = not failed
    values = dict(trial.values)
    return {
        "key": trial.key,
        "method": trial.method,
        "round": round_,
        "values": values,
        "q": asdict(QLearningConfig(**values)),
        "score": float(np.mean([s["score"] for s in seeds])) if whole else None,
        "success": float(np.mean([s["success"] for s in seeds])) if whole else None,
        "training_steps": float(np.mean([s["training_steps"] for s in seeds])) if seeds else None,
        "failed": failed,
        "seeds": seeds,
    }


def best_trials(trials: Sequence[dict], methods: Sequence[str]) -> dict:
    """tune.json's `methods`: per method its best scored trial (the first among equal scores)."""
    chosen: dict[str, dict] = {}
    for method in methods:
        own = [t for t in trials if t["method"] == method]
        scored = [t for t in own if t["score"] is not None]
        entry: dict = {"trials": {"scored": len(scored), "all": len(own)}, "best": None, "default": None}
        defaults = [t for t in scored if t["q"] == asdict(QLearningConfig())]
        if defaults:  # the trial at omniq's defaults, where the space holds it: what tuning gained
            entry["default"] = {k: defaults[0][k] for k in ("key", "score", "success")}
        if scored:
            best = max(scored, key=lambda t: t["score"])  # max keeps the first of equals
            entry["best"] = {
                "trial": best["key"],
                "values": best["values"],
                "q": best["q"],
                "score": best["score"],
                "success": best["success"],
                "seeds": len(best["seeds"]),
                "training_steps": best.get("training_steps"),
                **_best_interval(best),
            }
        chosen[method] = entry
    return chosen


def _best_interval(trial: dict) -> dict:
    seeds = trial["seeds"]
    if len(seeds) < MIN_INTERVAL_SEEDS:
        note = f"{len(seeds)} seeds, fewer than {MIN_INTERVAL_SEEDS}: no interval"
        return {"interval": None, "interval_note": note}
    names = list(seeds[0]["sets"])
    matrix = np.array([[s["sets"][n] for n in names] for s in seeds], dtype=float)
    interval = bootstrap_ci(matrix, np.mean, rng=0)
    return {"interval": interval.as_dict(), "interval_note": "95 % bootstrap over whole policies"}


# -- running ------------------------------------------------------------------------------------
class _Engine:
    """The engine's runs of one tuning: progress across them, their summaries summed."""

    def __init__(
        self,
        store: JobStore,
        total: int,
        run: RunSpecs,
        options: dict,
        progress: Progress | None,
    ) -> None:
        self.store, self.total, self.run, self.options, self.progress = store, total, run, options, progress
        self.done = 0
        self.summary: dict = {"jobs": 0, "reused": 0, "computed": 0, "failed": [], "physics_steps": 0}
        self.summary.update(wall_time_s=0.0, rounds=0)

    def __call__(self, specs: list[JobSpec]) -> tuple[dict[str, JobRecord], dict[str, str]]:
        offset = self.done

        def progress(done: int, total: int, what: str) -> None:
            self.done = offset + done
            if self.progress:
                self.progress(self.done, max(self.total, self.done), what)

        records, summary = self.run(specs, self.store, progress=progress, **self.options)
        info = summary.as_dict()
        for key in ("jobs", "reused", "computed", "physics_steps"):
            self.summary[key] += info[key]
        self.summary["failed"] += info["failed"]
        self.summary["wall_time_s"] = round(self.summary["wall_time_s"] + info["wall_time_s"], 2)
        self.summary["rounds"] += 1
        failures = {s.key: self.store.failure(s) or "not computed" for s in specs if s.key not in records}
        return records, failures


def planned_jobs(spec: TuneSpec) -> int:
    """How many jobs the tuning runs (for tpe at most: a value proposed twice is one trial's jobs)."""
    if spec.sampler == "grid":
        return len(with_prerequisites([j for t in spec.grid_trials() for j in t.jobs]))
    return len(spec.methods) * spec.trials * spec.seeds


def run_tuning(
    spec: TuneSpec,
    store: JobStore,
    *,
    workers: int,
    engine: str = "local",
    address: str | None = None,
    progress: Progress | None = None,
    bare_seconds: float = BARE_SECONDS,
    study_factory: StudyFactory | None = None,
    run: RunSpecs = run_specs,
    worlds: int = 1,
) -> dict:
    """Every trial through the engine (reusing the store); trials.json's content (see the module
    docstring) with tune.json's `methods` and `note`. `study_factory` makes the tpe sampler's
    studies (default `optuna_study`); `run` stands for `run_specs` in tests. The tpe sampler runs
    the engine once per round (each run measures the bare rate and starts its workers, or Ray)."""
    options = {"workers": workers, "engine": engine, "address": address, "bare_seconds": bare_seconds}
    if worlds != 1:  # policy jobs per worker (`run_specs`)
        options["worlds"] = worlds
    runner = _Engine(store, planned_jobs(spec), run, options, progress)
    if spec.sampler == "grid":
        trials = spec.grid_trials()
        records, failures = runner([j for t in trials for j in t.jobs])
        entries = [score_trial(t, records, failures) for t in trials]
    else:
        entries = _tpe(spec, runner, study_factory or optuna_study)
    return {
        "format_version": TUNE_FORMAT_VERSION,
        "spec": spec.identity(),
        "engine": {**runner.summary, "engine": engine, "workers": workers, "store": str(store.root)},
        "trials": entries,
        "methods": best_trials(entries, spec.methods),
        "note": SELECTION_NOTE,
    }


def first_round(spec: TuneSpec, study_factory: StudyFactory | None = None) -> list[Trial]:
    """The tpe sampler's first round of trials (what `run_tuning` proposes before any tell: the
    same every run), for --dry-run."""
    proposers = {m: Proposer(*(study_factory or optuna_study)(spec.seed), spec.space) for m in spec.methods}
    size = min(spec.batch, spec.trials)
    return [spec.trial(m, p.ask()[1]) for m, p in proposers.items() for _ in range(size)]


def _tpe(spec: TuneSpec, runner: _Engine, study_factory: StudyFactory) -> list[dict]:
    """The tpe sampler's rounds: per method `batch` asks, every method's jobs at once, then the tells.
    Every method's study has the sampler's seed, so all methods start from the same random trials."""
    proposers = {m: Proposer(*study_factory(spec.seed), spec.space) for m in spec.methods}
    entries: list[dict] = []
    for round_ in range(math.ceil(spec.trials / spec.batch)):
        size = min(spec.batch, spec.trials - round_ * spec.batch)
        asked = [
            (method, handle, spec.trial(method, values))
            for method, proposer in proposers.items()
            for handle, values in (proposer.ask() for _ in range(size))
        ]
        records, failures = runner([j for _, _, trial in asked for j in trial.jobs])
        for method, handle, trial in asked:
            entry = score_trial(trial, records, failures, round_)
            proposers[method].tell(handle, entry["score"])
            entries.append(entry)
    return entries


# -- using the result -------------------------------------------------------------------------
STUDY_TRAINING = ("max_episodes", "continuation_episodes", "budget_steps")  # what a study sets itself


def load_best(path: str | Path) -> tuple[dict[str, QLearningConfig], dict[str, object]]:
    """From a tune.json: per tuned method its best trial's Q-learning settings, and the training
    settings the tuning trained with (those a study sets itself: `STUDY_TRAINING`, defaults filled
    in), so a study at each method's best trains as its trials did. ConfigError (one line) on a
    file that is not a tune.json or a method without a scored trial."""
    data = read_json(path, "tune.json")
    try:
        methods, training = data["methods"], data["spec"]["training"]
        tuned = {
            method: QLearningConfig(**entry["best"]["q"])
            for method, entry in methods.items()
            if entry["best"]
        }
        missing = [method for method, entry in methods.items() if not entry["best"]]
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: not an omniq tune.json (no {exc})") from None
    if missing:
        raise ConfigError(f"{path}: method {missing[0]} has no scored trial to take its best from")
    defaults = TrainingConfig(method="conventional")
    return tuned, {key: training.get(key, getattr(defaults, key)) for key in STUDY_TRAINING}
