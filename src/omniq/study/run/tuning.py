"""What a tuning needs of the run room: its rounds through the engine (progress across them, their
summaries summed) and the tpe sampler's Optuna glue (Optuna imported only where asked for)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Protocol

from omniq.errors import ConfigError
from omniq.study.base.jobspec import JobSpec
from omniq.study.base.records import JobRecord, RunTotals
from omniq.study.run.engine import EngineOptions, run_specs
from omniq.study.run.store import JobStore

OPTUNA_MISSING = 'the tpe sampler needs Optuna: pip install -e ".[tune]" (or pip install "optuna>=3.5")'

RunSpecs = Callable[..., tuple[dict[str, JobRecord], object]]  # `run_specs`'s signature
StudyFactory = Callable[[int], tuple[object, object]]  # seed -> (study with ask/tell, failed state)


def check_optuna() -> None:
    """ConfigError (one line) where Optuna, the tpe sampler's, is not installed."""
    try:
        import optuna  # noqa: F401
    except ImportError:
        raise ConfigError(OPTUNA_MISSING) from None


def optuna_study(seed: int, startup_trials: int = 10) -> tuple[object, object]:
    """A new Optuna study maximising the score with TPE seeded by `seed`, proposing at random for its
    first `startup_trials` trials, and the state a failed trial is told with."""
    check_optuna()
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=startup_trials)
    study = optuna.create_study(direction="maximize", sampler=sampler)
    return study, optuna.trial.TrialState.FAIL


class SearchRange(Protocol):
    """One hyperparameter's range of a tuning's space (`omniq.study.design.tuning.Range`)."""

    low: float
    high: float
    log: bool


class Proposer:
    """One method's ask and tell on an Optuna-like study: `ask` a trial's values from the space,
    `tell` its score (None: failed)."""

    def __init__(self, study: object, failed_state: object, space: Mapping[str, SearchRange]) -> None:
        self.study, self.failed_state, self.space = study, failed_state, space

    def ask(self) -> tuple[object, dict[str, float]]:
        handle = self.study.ask()
        values = {n: handle.suggest_float(n, r.low, r.high, log=r.log) for n, r in self.space.items()}
        return handle, values

    def enqueue(self, values: Mapping[str, float]) -> None:
        """Have the next `ask` give `values` (Optuna's `enqueue_trial`): the defaults' trial."""
        self.study.enqueue_trial(dict(values), skip_if_exists=False)

    def tell(self, handle: object, score: float | None) -> None:
        if score is None:
            self.study.tell(handle, state=self.failed_state)
        else:
            self.study.tell(handle, score)


class Rounds:
    """The engine's runs of one tuning: progress across them (of `total` jobs), their summaries summed."""

    def __init__(
        self, store: JobStore, total: int, options: EngineOptions, run: RunSpecs = run_specs
    ) -> None:
        self.store, self.total, self.options, self.run = store, total, options, run
        self.done = 0
        self.totals = RunTotals(options.engine, options.workers, str(store.root))

    def __call__(self, specs: list[JobSpec]) -> tuple[dict[str, JobRecord], dict[str, str]]:
        """Every job's record by key (failed ones missing), and each failed job's reason by key."""
        offset, told = self.done, self.options.progress

        def progress(done: int, total: int, what: str) -> None:
            self.done = offset + done
            if told:
                told(self.done, max(self.total, self.done), what)

        records, summary = self.run(specs, self.store, self.options.with_progress(progress))
        self.totals.add(summary)
        failures = {s.key: self.store.failure(s) or "not computed" for s in specs if s.key not in records}
        return records, failures
