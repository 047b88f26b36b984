"""One job, done: train a policy and evaluate it (or evaluate stored policies, or the oracle) and
measure the logged paths (`execute`), or the same into a job store, as a worker does (`compute`).

Every policy job trains with the curriculum and the continuation episodes, runs the greedy policy
through the test sets with MCAP logs, both as it stood at the end of the curriculum (the paper's
protocol) and at the end (ours), and measures each logged path (`omniq.logs.measures`); then its
unlogged runs (the sets with a miss again at the longer limit, the generated sets) go in lockstep,
with those of every job of a batch done together (`execute_batch`; `omniq.study.run.evaluations`).
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from omniq.errors import PhysicsFailure
from omniq.learning.agents import decision_names
from omniq.learning.oracle import Oracle
from omniq.sim.physics import OmniPhysics
from omniq.study.base.jobspec import JobSpec
from omniq.study.base.records import EpisodeHistory, JobRecord, SetRecord, TrainingRecord
from omniq.study.run.evaluations import Recorded, Unlogged, evaluate_sets, evaluate_unlogged
from omniq.study.run.store import JobStore
from omniq.task.episodes import Controller
from omniq.task.trainer import train
from omniq.task.training import (
    Policy,
    TrainingResult,
    load_policy,
    save_policy,
    training_metadata,
)


def _evaluate(
    controller,
    spec: JobSpec,
    log_dir: Path,
    metadata: dict,
) -> list[SetRecord]:
    """Evaluate on each of `spec`'s sets, under its task, and measure the logged paths (`evaluate_sets`)."""
    return evaluate_sets(
        controller,
        spec.test_sets,
        task=spec.task,
        model=spec.model,
        seed=spec.seed,
        log_dir=log_dir if spec.log else None,
        metadata=metadata,
    )


def _again_longer(controller, spec: JobSpec, records: list[SetRecord]) -> Unlogged:
    """The sets of `records` that missed a target, to run again (no logs) at `spec.long_limit` per
    target: the greedy policy and the physics are deterministic, so a run without a miss would be
    the same at both limits (no sets when `spec` has no longer limit)."""
    missed = {r.name for r in records if r.missed} if spec.long_limit is not None else set()
    sets = tuple(s for s in spec.test_sets if s.name in missed)
    task = spec.task if spec.long_limit is None else replace(spec.task, target_time_limit=spec.long_limit)
    return Unlogged(controller, sets, task, spec.model, spec.seed)


def _training_record(result: TrainingResult, policy: Path, curriculum: TrainingResult, first: Path):
    return TrainingRecord(
        policy=str(policy),
        episodes=result.episodes,
        curriculum_episodes=sum(h.phase == "curriculum" for h in result.history),
        curriculum_sweeps=result.sweeps,
        converged=result.converged,
        training_wall_s=result.wall_time_s,
        learning_curve=EpisodeHistory(
            [h.steps for h in result.history],
            [round(h.episode_return, 3) for h in result.history],
            [h.reached for h in result.history],
        ),
        greedy_actions=result.greedy_actions(),
        curriculum_policy=str(first),
        curriculum_greedy_actions=curriculum.greedy_actions(),
        curve=list(result.curve or []),  # what save_policy wrote to the policy folder's curve.json
    )


def execute(
    spec: JobSpec, folder: Path, source: JobRecord | None = None, trained: Trained | None = None
) -> JobRecord:
    """Do one job, writing its policies and logs under `folder`; return its record. An evaluation
    job evaluates the policies of `source`, the finished record of `spec.policy`; a policy job whose
    training a batch has done (`trained`: its result, the physics steps it took, the batch's size)
    only evaluates. PhysicsFailure where its physics failed."""
    [record] = execute_batch([(spec, folder, source, trained)])
    if isinstance(record, PhysicsFailure):
        raise record
    return record


Job = tuple[JobSpec, Path, "JobRecord | None", "Trained | None"]  # what `execute` takes


def execute_batch(jobs: Sequence[Job]) -> list[JobRecord | PhysicsFailure]:
    """Do every job of `jobs` as `execute` does it: each one's training (where not done) and logged
    runs one job after another, then the unlogged runs of all of them (the re-runs at the longer
    limit, the generated sets) in lockstep (`evaluate_unlogged`). Each job's record is the one it has
    alone (its wall time, `job_wall_s`, is its own part's and an even share of the lockstep part's),
    or the PhysicsFailure that ended it (the others go on)."""
    started: list[_Started | PhysicsFailure] = []
    for job in jobs:
        try:
            started.append(_start(*job))
        except PHYSICS_FAILURES as exc:
            started.append(exc)
    live = [job for job in started if not isinstance(job, PhysicsFailure)]
    requests = [request for job in live for request in job.unlogged()]
    start = time.perf_counter()
    recorded = iter(evaluate_unlogged(requests))
    share = (time.perf_counter() - start) / max(1, len(live))
    return [job if isinstance(job, PhysicsFailure) else job.record(recorded, share) for job in started]


@dataclass
class _Started:
    """A job whose training and logged runs are done: what its unlogged runs and its record need."""

    spec: JobSpec
    wall_s: float  # of the part done
    steps: int  # physics steps of the part done (its training's too)
    final: Evaluated
    curriculum: Evaluated
    training: TrainingRecord | None
    batch_size: int

    def unlogged(self) -> list[Unlogged]:
        """Its unlogged runs: the re-runs at the longer limit (of the curriculum's policy too, where it
        is another), the final policy on the generated sets."""
        (final, sets), (first, curriculum_sets), spec = self.final, self.curriculum, self.spec
        requests = [_again_longer(final, spec, sets)]
        if curriculum_sets is not sets:
            requests.append(_again_longer(first, spec, curriculum_sets))
        requests.append(Unlogged(final, tuple(spec.generated_sets), spec.task, spec.model, spec.seed))
        return requests

    def record(self, recorded: Iterator[Recorded], share_s: float) -> JobRecord | PhysicsFailure:
        """Its record, from the next of `recorded` (its unlogged runs' records, in `unlogged`'s order),
        or the first PhysicsFailure among them."""
        own = [next(recorded) for _ in self.unlogged()]
        failure = next((r for r, _ in own if isinstance(r, PhysicsFailure)), None)
        if failure is not None:
            return failure
        spec, (_, sets), (_, curriculum_sets) = self.spec, self.final, self.curriculum
        long_sets, *rest, generated = (records for records, _ in own)
        curriculum_long = rest[0] if rest else long_sets
        if spec.kind == "oracle":
            curriculum_sets = curriculum_long = []  # the oracle has one protocol
        return JobRecord(
            spec.label if spec.kind != "oracle" else "oracle",
            spec.seed,
            sets,
            self.training,
            self.wall_s + share_s,
            curriculum_sets,
            self.steps + sum(steps for _, steps in own),
            generated,
            long_sets,
            curriculum_long,
            batch_size=self.batch_size,
            backend=spec.backend.name,
            device=spec.backend.device,
        )


def _start(spec: JobSpec, folder: Path, source: JobRecord | None, trained: Trained | None) -> _Started:
    """A job's training (unless `trained` holds it) and logged runs (see `execute`)."""
    start = time.perf_counter()
    steps_before = OmniPhysics.steps_taken - (0 if trained is None else trained[1])
    if spec.policy is not None:
        if source is None or source.training is None:
            raise ValueError("an evaluation job needs the finished record of its policy job")
        final, curriculum = _evaluate_stored(spec, source.training, folder)
        training = source.training
    elif spec.kind == "oracle":
        meta = {"method": "oracle", **decision_names()}
        oracle = Oracle()
        final = curriculum = (oracle, _evaluate(oracle, spec, folder / "logs", meta))
        training = None
    else:
        done = None if trained is None else trained[0]
        final, curriculum, training = _train_and_evaluate(spec, folder, done)
    wall, steps = time.perf_counter() - start, _steps_since(steps_before)
    return _Started(spec, wall, steps, final, curriculum, training, 1 if trained is None else trained[2])


Evaluated = tuple[Controller, list[SetRecord]]  # a policy and its runs through the test sets
Trained = tuple[TrainingResult, int, int]  # a batch's training of a job: result, physics steps, batch size


def _train_and_evaluate(
    spec: JobSpec, folder: Path, result: TrainingResult | None = None
) -> tuple[Evaluated, Evaluated, TrainingRecord]:
    """Train `spec`'s policy (unless `result` holds its training) and evaluate it at the end and at
    the end of the curriculum."""
    training = spec.training
    result = result or train(training)
    curriculum = result.curriculum_only()
    policy_dir = save_policy(result, folder / "policy")
    meta = {**training_metadata(training), "variant": spec.label}
    final = Policy(training, result.q, {}).agent()
    sets = _evaluate(final, spec, folder / "logs", meta)
    if any(h.phase == "continuation" for h in result.history):  # (a budget may leave none)
        first_dir = save_policy(curriculum, folder / "policy-curriculum")
        first_meta = {**training_metadata(curriculum.config), "variant": spec.label, "protocol": "curriculum"}
        first = Policy(curriculum.config, curriculum.q, {}).agent()
        curriculum_sets = _evaluate(first, spec, folder / "logs-curriculum", first_meta)
    else:  # the curriculum is the whole training: the same policy
        first_dir, first, curriculum_sets = policy_dir, final, sets
    record = _training_record(result, policy_dir, curriculum, first_dir)
    return (final, sets), (first, curriculum_sets), record


def _evaluate_stored(spec: JobSpec, trained: TrainingRecord, folder: Path) -> tuple[Evaluated, Evaluated]:
    """Evaluate a policy job's two policies (at the end, and at the end of the curriculum) under
    `spec`'s task; the logs say what it was trained under and what it is evaluated under."""
    runs = []
    pairs = [(trained.policy, "logs"), (trained.curriculum_policy, "logs-curriculum")]
    if trained.curriculum_policy == trained.policy:  # no continuation: one policy
        pairs = pairs[:1]
    for policy_dir, logs in pairs:
        policy = load_policy(policy_dir)
        meta = {
            **training_metadata(policy.config),
            "variant": spec.label,
            "evaluated_faults": spec.task.faults.to_dict(),
            **({} if spec.execution is None else {"execution": spec.execution}),
        }
        agent = policy.agent(method=spec.execution)
        runs.append((agent, _evaluate(agent, spec, folder / logs, meta)))
    return runs[0], runs[-1]


def _steps_since(before: int) -> int:
    return OmniPhysics.steps_taken - before


# -- in a worker: one job into the store ------------------------------------------------------
Outcome = tuple[str, "JobRecord | str", int]  # ("done", record, steps) or ("failed", reason, 0)


def compute(spec: JobSpec, store_root: str) -> Outcome:
    """Compute one job into the store: ("done", its record as stored, steps) or ("failed", reason, 0)."""
    store = JobStore(store_root)
    source = store.load(spec.policy) if spec.policy is not None else None
    work = store.new_work_folder(spec)
    try:
        record = execute(spec, work, source)
    except PHYSICS_FAILURES as exc:
        store.record_failure(spec, work, _reason(exc))
        return "failed", _reason(exc), 0
    store.commit(spec, work, record)
    return "done", store.load(spec), record.physics_steps  # a frozen dataclass pickles as it is


def _reason(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


PHYSICS_FAILURES = (PhysicsFailure,)  # a job whose physics went unstable is recorded as failed
