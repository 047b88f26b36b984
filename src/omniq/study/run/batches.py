"""Jobs packed into batches: the policy jobs that can train side by side, trained in one process.

`group_jobs` packs the policy jobs that share what a batch needs (`omniq.task.batch_training
.batch_key`: the model, the task with its faults, the learner's kind; and the job's physics backend
and device, `JobSpec.backend`) and the shape of their
budget (the budget, the episode caps, the checkpoints, so that the worlds of a batch train about
equally long) into batches of at most `worlds` jobs, in the order given (longest first); every
other job (the oracle, evaluation jobs) is a batch of one. `compute_batch` trains a batch's jobs
with `train_batch` (a batch of one with `train`, as always), evaluates them (`execute_batch`: the
logged runs job after job, the unlogged runs of all jobs in lockstep) and then stores each job in
turn: a killed batch leaves none of its jobs stored until all its evaluations have finished, and
every job it had stored after; a rerun recomputes only the others. A job's record is the record it has computed alone (a
seed's training does not depend on its batch), but for its wall times and `batch_size`. A batch runs
on its jobs' backend (`omniq.sim.backends.using`): a MuJoCo Warp batch's worlds step in lockstep on
Warp (`omniq.sim.warp_backend.WarpBatch`), its evaluations on Warp too.
"""

from __future__ import annotations

from collections.abc import Sequence

from omniq.errors import PhysicsFailure
from omniq.sim.backends import using
from omniq.study.base.jobspec import JobSpec
from omniq.study.run.execute import Outcome, _reason, compute, execute_batch
from omniq.study.run.store import JobStore
from omniq.task.batch_training import batch_key, train_batch

Batch = tuple[JobSpec, ...]


def _key(spec: JobSpec) -> tuple | None:
    """What `spec` must share with the jobs of its batch; None for a job that trains nothing."""
    training = spec.training
    if spec.policy is not None or training is None:
        return None
    shape = (
        training.budget_steps,
        training.max_episodes,
        training.continuation_episodes,
        training.checkpoint_every,
        training.checkpoint_at,
        training.checkpoint_sets,
    )
    return (batch_key(training), shape, spec.backend)


def group_jobs(specs: Sequence[JobSpec], worlds: int) -> list[Batch]:
    """`specs` in batches of at most `worlds` compatible policy jobs, each batch where its first job
    stood in `specs`; every other job alone."""
    batches: list[list[JobSpec]] = []
    open_batches: dict[tuple, list[JobSpec]] = {}
    for spec in specs:
        key = _key(spec) if worlds > 1 else None
        if key is None:
            batches.append([spec])
            continue
        batch = open_batches.get(key)
        if batch is None or len(batch) >= worlds:
            batch = open_batches[key] = []
            batches.append(batch)
        batch.append(spec)
    return [tuple(batch) for batch in batches]


def compute_batch(batch: Batch, store_root: str) -> list[Outcome]:
    """Compute every job of `batch` into the store, as `compute` does one job, on the jobs' physics
    backend; their outcomes."""
    with using(batch[0].backend):
        return _compute_batch(batch, store_root)


def _compute_batch(batch: Batch, store_root: str) -> list[Outcome]:
    if len(batch) == 1:
        return [compute(batch[0], store_root)]
    store = JobStore(store_root)
    results = train_batch([spec.training for spec in batch])
    works = [store.new_work_folder(spec) for spec in batch]
    trained = [(s, w, r) for s, w, r in zip(batch, works, results) if not isinstance(r, PhysicsFailure)]
    records = iter(execute_batch([(s, w, None, (r, r.physics_steps, len(batch))) for s, w, r in trained]))
    outcomes: list[Outcome] = []
    for spec, work, result in zip(batch, works, results):
        record = result if isinstance(result, PhysicsFailure) else next(records)
        if isinstance(record, PhysicsFailure):
            store.record_failure(spec, work, _reason(record))
            outcomes.append(("failed", _reason(record), 0))
            continue
        store.commit(spec, work, record)
        outcomes.append(("done", store.load(spec), record.physics_steps))
    return outcomes
