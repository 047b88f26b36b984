"""The study engine: run the jobs a job store lacks, on local worker processes or on Ray.

`run_specs` looks every job up in the store, computes only the missing ones (longest first, so
the last job to finish is a short one), and returns every record. The local engine is a pool of
spawned worker processes that die with the study (each watches its parent and exits when it is
gone, on Linux also by the kernel's parent-death signal); the Ray engine runs the same function
as Ray tasks, at most `workers` in flight, on a private local Ray instance or an existing cluster.
Either way a worker computes a job into the store's `tmp/` and renames it into place, so results
never depend on the engine, and a killed study loses at most the jobs in flight.

Workers run with numeric libraries limited to one thread each. At the start, one bare `mj_step`
loop per worker runs at the same time, to measure the physics bound the study is compared with.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import queue
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

from omniq.errors import ConfigError, OmniqError, PhysicsFailure
from omniq.sim.steprate import bare_step_rate
from omniq.study.base.jobspec import JobSpec, with_prerequisites
from omniq.study.base.records import JobRecord, StudyRecord
from omniq.study.design.study import StudyConfig, config_dict, execute
from omniq.study.run.store import JobStore

ENGINES = ("local", "ray")
THREAD_LIMITS = {
    name: "1"
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")
}
BARE_SECONDS = 2.0  # length of the bare-physics measurement at the start of a run

Progress = Callable[[int, int, str], None]  # (jobs done, jobs in all, what just finished)


@dataclass
class RunSummary:
    """How a run of the engine went: what it reused and computed, and how close to the bound."""

    engine: str
    workers: int
    jobs: int = 0
    reused: int = 0
    computed: int = 0
    failed: list[dict] = field(default_factory=list)  # {"job", "reason"} of each failed job
    physics_steps: int = 0  # steps of the jobs computed in this run
    bare_steps_per_s: float = 0.0  # per worker, all workers measuring at once, at the start
    bare_steps_per_s_end: float = 0.0  # the same measurement once every job has finished
    wall_time_s: float = 0.0  # of the computing (from the first bare measurement's end to the second's start)

    def _efficiency(self, bare: float) -> float | None:
        if not self.physics_steps or not self.wall_time_s or not bare:
            return None
        return self.physics_steps / (bare * self.workers) / self.wall_time_s

    @property
    def efficiency(self) -> float | None:
        """Physics-bound time / wall time of this run's computing, at the bare rate measured at the
        start (None when nothing was computed)."""
        return self._efficiency(self.bare_steps_per_s)

    @property
    def efficiency_end(self) -> float | None:
        """The same at the bare rate measured at the end: the two bracket a machine whose speed
        drifts during the run (these machines' bare rate moves by 10-30 % within minutes)."""
        return self._efficiency(self.bare_steps_per_s_end)

    def as_dict(self) -> dict:
        """JSON-ready form (results.json's "engine")."""
        efficiency, efficiency_end = self.efficiency, self.efficiency_end
        return {
            "engine": self.engine,
            "workers": self.workers,
            "jobs": self.jobs,
            "reused": self.reused,
            "computed": self.computed,
            "failed": self.failed,
            "physics_steps": self.physics_steps,
            "bare_steps_per_s": round(self.bare_steps_per_s, 1),
            "bare_steps_per_s_end": round(self.bare_steps_per_s_end, 1),
            "wall_time_s": round(self.wall_time_s, 2),
            "efficiency": None if efficiency is None else round(efficiency, 4),
            "efficiency_end": None if efficiency_end is None else round(efficiency_end, 4),
        }


# -- what a worker does ----------------------------------------------------------------------
def compute(spec: JobSpec, store_root: str) -> tuple[str, dict | str, int]:
    """Compute one job into the store: ("done", record, steps) or ("failed", reason, steps)."""
    store = JobStore(store_root)
    source = store.load(spec.policy) if spec.policy is not None else None
    work = store.new_work_folder(spec)
    try:
        record = execute(spec, work, source)
    except PHYSICS_FAILURES as exc:
        store.record_failure(spec, work, _reason(exc))
        return "failed", _reason(exc), 0
    store.commit(spec, work, record)
    return "done", store.load(spec).to_dict(), record.physics_steps


def _reason(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


PHYSICS_FAILURES = (PhysicsFailure,)  # a job whose physics went unstable is recorded as failed


def _watch_parent(parent: int) -> None:
    """Worker initializer: exit as soon as the study process that started this worker is gone."""
    with contextlib.suppress(OSError, AttributeError):
        import ctypes
        import signal

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: the kernel kills us with the parent
    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="omniq-parent-watch").start()


def _compute_item(item: tuple[int, JobSpec, str]) -> tuple[int, tuple[str, dict | str, int]]:
    index, spec, root = item
    return index, compute(spec, root)


@contextlib.contextmanager
def _thread_limits() -> Iterator[None]:
    """Numeric libraries in the workers started within use one thread each."""
    saved = {name: os.environ.get(name) for name in THREAD_LIMITS}
    os.environ.update(THREAD_LIMITS)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


# -- engines -----------------------------------------------------------------------------------
Outcome = tuple[str, "dict | str", int]
Submit = Callable[[JobSpec], None]  # start one job
WaitOne = Callable[[], tuple[JobSpec, Outcome]]  # the next job to finish, and its outcome


def _schedule(
    todo: Sequence[JobSpec], workers: int, submit: Submit, wait_one: WaitOne, done: Callable
) -> None:
    """Keep `workers` jobs in flight: longest first, each evaluation job as soon as the policy job
    it evaluates has finished (so evaluation overlaps with training)."""
    keys = {spec.key for spec in todo}
    blocked: dict[str, list[JobSpec]] = {}
    ready: list[JobSpec] = []
    for spec in sorted(todo, key=lambda s: -s.estimated_steps()):
        if spec.policy is not None and spec.policy.key in keys:
            blocked.setdefault(spec.policy.key, []).append(spec)
        else:
            ready.append(spec)
    in_flight = 0
    while ready or in_flight:
        while ready and in_flight < workers:
            submit(ready.pop(0))
            in_flight += 1
        spec, outcome = wait_one()
        in_flight -= 1
        done(spec, outcome)
        dependents = blocked.pop(spec.key, [])
        if outcome[0] == "done":
            ready[:0] = dependents  # short jobs, next in line
        else:
            for dependent in dependents:
                done(dependent, ("failed", f"its policy job failed: {outcome[1]}", 0))


def _run_local(
    todo: Sequence[JobSpec], store: JobStore, workers: int, model: str | None, done: Callable
) -> float:
    """Run `todo` on `workers` spawned processes; returns the bare steps/s per worker at the start
    and at the end."""
    context = multiprocessing.get_context("spawn")
    with _thread_limits():
        pool = context.Pool(workers, initializer=_watch_parent, initargs=(os.getpid(),))
    finished: queue.Queue = queue.Queue()
    by_index: list[JobSpec] = []

    def submit(spec: JobSpec) -> None:
        by_index.append(spec)
        item = (len(by_index) - 1, spec, str(store.root))
        pool.apply_async(_compute_item, (item,), callback=finished.put, error_callback=finished.put)

    def wait_one() -> tuple[JobSpec, Outcome]:
        result = finished.get()
        if isinstance(result, BaseException):
            raise result
        index, outcome = result
        return by_index[index], outcome

    try:
        rates = pool.map(bare_step_rate, [model] * workers, chunksize=1)
        done.start()
        _schedule(todo, workers, submit, wait_one, done)
        done.stop()
        end_rates = pool.map(bare_step_rate, [model] * workers, chunksize=1)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
    return sum(rates) / len(rates), sum(end_rates) / len(end_rates)


def _run_ray(
    todo: Sequence[JobSpec],
    store: JobStore,
    workers: int,
    model: str | None,
    done: Callable,
    address: str | None,
) -> float:
    """Run `todo` as Ray tasks, at most `workers` in flight; returns the bare steps/s per worker at
    the start and at the end."""
    import ray

    runtime_env = {"env_vars": dict(THREAD_LIMITS)}
    if address:
        ray.init(address=address, runtime_env=runtime_env, log_to_driver=False)
    else:  # a private instance, whatever RAY_ADDRESS or an earlier `ray start` says
        os.environ.pop("RAY_ADDRESS", None)
        ray.init(
            address="local",
            num_cpus=workers,
            include_dashboard=False,
            runtime_env=runtime_env,
            log_to_driver=False,
        )
    try:
        rate_task = ray.remote(num_cpus=1)(bare_step_rate)
        rates = ray.get([rate_task.remote(model) for _ in range(workers)])
        done.start()
        task = ray.remote(num_cpus=1, max_retries=0)(compute)
        pending: dict = {}

        def submit(spec: JobSpec) -> None:
            pending[task.remote(spec, str(store.root))] = spec

        def wait_one() -> tuple[JobSpec, Outcome]:
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            return pending.pop(ref), ray.get(ref)

        _schedule(todo, workers, submit, wait_one, done)
        done.stop()
        end_rates = ray.get([rate_task.remote(model) for _ in range(workers)])
    finally:
        ray.shutdown()
    return sum(rates) / len(rates), sum(end_rates) / len(end_rates)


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

    def __call__(self, spec: JobSpec, outcome: tuple[str, dict | str, int]) -> None:
        status, payload, steps = outcome
        if status == "done":
            self.records[spec.key] = JobRecord.from_dict(payload)
            self.summary.computed += 1
            self.summary.physics_steps += steps
            self._tell(_what(spec))
        else:
            self.summary.failed.append({"job": _what(spec), "reason": payload})
            self._tell(f"{_what(spec)} FAILED")

    def _tell(self, what: str) -> None:
        if self.progress:
            done = self.summary.reused + self.summary.computed + len(self.summary.failed)
            self.progress(done, self.total, what)


def _what(spec: JobSpec) -> str:
    return "oracle" if spec.training is None else f"{spec.label} seed {spec.seed}"


def run_specs(
    specs: Sequence[JobSpec],
    store: JobStore,
    *,
    workers: int = 1,
    engine: str = "local",
    address: str | None = None,
    progress: Progress | None = None,
) -> tuple[dict[str, JobRecord], RunSummary]:
    """Every job's record by key (failed jobs missing), computing what `store` lacks."""
    check_engine(engine, address)
    unique = with_prerequisites(specs)
    summary = RunSummary(engine, workers, jobs=len(unique))
    collector = _Collector(store, len(unique), progress, summary)
    todo = []
    for spec in unique:
        if store.has(spec):
            collector.reuse(spec)
        else:
            todo.append(spec)
    if todo:
        store.clear_own_temporaries()
        model = todo[0].model
        if engine == "ray":
            rates = _run_ray(todo, store, workers, model, collector, address)
        elif workers == 1:
            start = bare_step_rate(model, BARE_SECONDS)
            collector.start()
            finished: list[tuple[JobSpec, Outcome]] = []

            def submit(spec: JobSpec) -> None:
                finished.append((spec, compute(spec, str(store.root))))

            _schedule(todo, 1, submit, finished.pop, collector)
            collector.stop()
            rates = start, bare_step_rate(model, BARE_SECONDS)
        else:
            rates = _run_local(todo, store, workers, model, collector)
        summary.bare_steps_per_s, summary.bare_steps_per_s_end = rates
        summary.wall_time_s = collector.stopped - collector.started
    return collector.records, summary


def check_engine(engine: str, address: str | None) -> None:
    """Refuse, before any work, an engine that cannot run here (ConfigError)."""
    if engine not in ENGINES:
        raise ConfigError(f"unknown engine {engine!r}; choose from {', '.join(ENGINES)}")
    if address and engine != "ray":
        raise ConfigError("--address needs --engine ray")
    if engine == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ConfigError('--engine ray needs Ray: pip install -e ".[ray]"') from None


def run_study(
    config: StudyConfig,
    store: JobStore,
    *,
    engine: str = "local",
    address: str | None = None,
    progress: Progress | None = None,
) -> StudyRecord:
    """Every job of the study from `store` (computing what it lacks), as one record."""
    start = time.perf_counter()
    specs = config.specs()
    records, summary = run_specs(
        specs, store, workers=config.workers, engine=engine, address=address, progress=progress
    )
    oracle_spec = specs[-1]
    if oracle_spec.key not in records:
        raise OmniqError(f"the oracle's job failed ({summary.failed[-1]['reason']}); nothing to compare with")
    runs = [records[s.key] for s in specs[:-1] if s.key in records]
    order = [v.name for v in config.variants]
    runs.sort(key=lambda r: (order.index(r.variant), r.seed))
    engine_info = {
        **summary.as_dict(),
        "store": str(store.root),
        "physics_steps_all_jobs": sum(r.physics_steps for r in records.values()),
    }
    study_wall = time.perf_counter() - start
    return StudyRecord(config_dict(config), study_wall, runs, records[oracle_spec.key], order, engine_info)
