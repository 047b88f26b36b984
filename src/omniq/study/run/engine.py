"""The study engine: run the jobs a job store lacks, on local worker processes or on Ray.

`run_specs` looks every job up in the store, computes only the missing ones (longest first, so
the last job to finish is a short one), and returns every record. The jobs run through an
executor: in this process (one worker), a pool of spawned worker processes
(`omniq.study.run.local_pool`) or Ray tasks (`omniq.study.run.on_ray`), at most `workers` in flight.
Either way a worker computes a job into the store's `tmp/` and renames it into place, so results
never depend on the engine, and a killed study loses at most the jobs in flight. With `worlds` K > 1,
a worker trains up to K compatible policy jobs at once (`omniq.study.run.batches`): the unit in
flight is a batch, whose jobs are stored one by one as each one's evaluation finishes.

Before the first job and after the last, one bare `mj_step` loop per worker runs at the same time
(`bare_seconds` long), to measure the physics bound the study is compared with.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from omniq.errors import ConfigError
from omniq.study.base.jobspec import JobSpec, with_prerequisites
from omniq.study.base.records import FailedJob, JobRecord, RunSummary
from omniq.study.run.batches import Batch, group_jobs
from omniq.study.run.execute import Outcome
from omniq.study.run.executor import Executor
from omniq.study.run.local_pool import in_process, local_pool
from omniq.study.run.ray_address import check_reachable, parse_address
from omniq.study.run.store import JobStore

ENGINES = ("local", "ray")
BARE_SECONDS = 2.0  # length of each bare-physics measurement, before the first job and after the last

Progress = Callable[[int, int, str], None]  # (jobs done, jobs in all, what just finished)


@dataclass(frozen=True)
class EngineOptions:
    """How the engine runs jobs, the same for a study, a sweep and a tuning: `workers` processes (or Ray
    tasks in flight), the `engine` ("local" or "ray") and Ray's cluster `address`, a `progress`
    callback, and the length of each bare-rate measurement, `bare_seconds` (tests shorten it)."""

    workers: int = 1
    engine: str = "local"
    address: str | None = None
    progress: Progress | None = None
    bare_seconds: float = BARE_SECONDS
    worlds: int = 1  # policy jobs a worker trains at once (`omniq.study.run.batches`)

    def check(self) -> None:
        """Refuse, before any work, an engine that cannot run here or a `worlds` that is not a
        positive whole number (ConfigError)."""
        check_engine(self.engine, self.address)
        check_worlds(self.worlds)

    def with_progress(self, progress: Progress | None) -> EngineOptions:
        """The same options with another progress callback."""
        return replace(self, progress=progress)


# -- engines -----------------------------------------------------------------------------------
Submit = Callable[[Batch], None]  # start one batch of jobs
WaitOne = Callable[[], tuple[Batch, list[Outcome]]]  # the next batch to finish, its jobs' outcomes


def _schedule(
    todo: Sequence[JobSpec], workers: int, submit: Submit, wait_one: WaitOne, done: Callable, worlds: int = 1
) -> None:
    """Keep `workers` batches in flight (`group_jobs`: up to `worlds` policy jobs each): longest
    first, each evaluation job as soon as the policy job it evaluates has finished (so evaluation
    overlaps with training)."""
    keys = {spec.key for spec in todo}
    blocked: dict[str, list[JobSpec]] = {}
    first: list[JobSpec] = []
    for spec in sorted(todo, key=lambda s: -s.estimated_steps()):
        if spec.policy is not None and spec.policy.key in keys:
            blocked.setdefault(spec.policy.key, []).append(spec)
        else:
            first.append(spec)
    ready = group_jobs(first, worlds)
    in_flight = 0
    while ready or in_flight:
        while ready and in_flight < workers:
            submit(ready.pop(0))
            in_flight += 1
        batch, outcomes = wait_one()
        in_flight -= 1
        for spec, outcome in zip(batch, outcomes):
            done(spec, outcome)
            dependents = blocked.pop(spec.key, [])
            if outcome[0] == "done":
                ready[:0] = [(dependent,) for dependent in dependents]  # short jobs, next in line
            else:
                for dependent in dependents:
                    done(dependent, ("failed", f"its policy job failed: {outcome[1]}", 0))


class _Collector:
    """Gathers outcomes as they arrive and reports progress."""

    def __init__(self, store: JobStore, total: int, progress: Progress | None, summary: RunSummary):
        self.store, self.total, self.progress, self.summary = store, total, progress, summary
        self.records: dict[str, JobRecord] = {}
        self.started = self.stopped = time.perf_counter()

    def start(self) -> None:
        """The computing begins (after the bare measurement at the start)."""
        self.started = time.perf_counter()

    def stop(self) -> None:
        """The computing has ended (before the bare measurement at the end)."""
        self.stopped = time.perf_counter()

    def reuse(self, spec: JobSpec) -> None:
        self.records[spec.key] = self.store.load(spec)
        self.summary.reused += 1
        self._tell(f"{_what(spec)} (reused)")

    def __call__(self, spec: JobSpec, outcome: Outcome) -> None:
        status, payload, steps = outcome
        if status == "done":
            self.records[spec.key] = payload
            self.summary.computed += 1
            self.summary.physics_steps += steps
            self._tell(_what(spec))
        else:
            self.summary.failed.append(FailedJob(_what(spec), payload))
            self._tell(f"{_what(spec)} FAILED")

    def _tell(self, what: str) -> None:
        if self.progress:
            done = self.summary.reused + self.summary.computed + len(self.summary.failed)
            self.progress(done, self.total, what)


def _what(spec: JobSpec) -> str:
    return "oracle" if spec.kind == "oracle" else f"{spec.label} seed {spec.seed}"


def run_specs(
    specs: Sequence[JobSpec], store: JobStore, options: EngineOptions = EngineOptions()
) -> tuple[dict[str, JobRecord], RunSummary]:
    """Every job's record by key (failed jobs missing), computing what `store` lacks, each worker
    training up to `options.worlds` compatible policy jobs at once; the bare rate is measured for
    `options.bare_seconds` before and after."""
    options.check()
    engine, workers, address, worlds = options.engine, options.workers, options.address, options.worlds
    unique = with_prerequisites(specs)
    summary = RunSummary(engine, workers, worlds, jobs=len(unique), store=str(store.root))
    collector = _Collector(store, len(unique), options.progress, summary)
    todo = []
    for spec in unique:
        if store.has(spec):
            collector.reuse(spec)
        else:
            todo.append(spec)
    if todo:
        workers = summary.workers = max(1, min(workers, len(todo)))  # no idle worker for fewer jobs
        store.clear_own_temporaries()
        model = todo[0].model
        with _executor(engine, store, workers, address) as executor:
            summary.bare_steps_per_s = executor.measure(model, options.bare_seconds)
            collector.start()
            _schedule(todo, workers, executor.submit, executor.wait_one, collector, worlds)
            collector.stop()
            summary.bare_steps_per_s_end = executor.measure(model, options.bare_seconds)
        summary.wall_time_s = collector.stopped - collector.started
    return collector.records, summary


def _executor(
    engine: str, store: JobStore, workers: int, address: str | None
) -> contextlib.AbstractContextManager[Executor]:
    if engine == "ray":
        from omniq.study.run.on_ray import on_ray  # Ray is an optional extra

        return on_ray(store, workers, address)
    return in_process(store) if workers == 1 else local_pool(store, workers)


def check_worlds(worlds: object) -> None:
    """Refuse, before any work, a number of worlds per worker that is not a positive integer."""
    if isinstance(worlds, bool) or not isinstance(worlds, int) or worlds < 1:
        raise ConfigError(f"worlds must be a positive whole number of policy jobs per worker, got {worlds!r}")


def check_engine(engine: str, address: str | None) -> None:
    """Refuse, before any work, an engine that cannot run here (ConfigError)."""
    if engine not in ENGINES:
        raise ConfigError(f"unknown engine {engine!r}; choose from {', '.join(ENGINES)}")
    if address and engine != "ray":
        raise ConfigError("--address needs --engine ray")
    if engine == "ray":
        if address:
            parse_address(address)  # its form, before Ray is imported
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ConfigError('--engine ray needs Ray: pip install -e ".[ray]"') from None
        if address:
            check_reachable(address)  # seconds, not Ray's minutes of retries
