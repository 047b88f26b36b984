"""One job, done: train a policy and evaluate it (or evaluate stored policies, or the oracle) and
measure the logged paths (`execute`), or the same into a job store, as a worker does (`compute`).

Every policy job trains with the curriculum and the continuation episodes, runs the greedy policy
through the test sets with MCAP logs, both as it stood at the end of the curriculum (the paper's
protocol) and at the end (ours), and measures each logged path (`omniq.logs.measures`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from omniq.errors import PhysicsFailure
from omniq.learning.agents import decision_names
from omniq.learning.oracle import Oracle
from omniq.logs.legs import leg_shapes
from omniq.logs.measures import log_measures
from omniq.logs.recording import evaluation_log
from omniq.sim.physics import OmniPhysics
from omniq.study.base.jobspec import JobSpec
from omniq.study.base.records import EpisodeHistory, JobRecord, SetRecord, TrainingRecord
from omniq.study.run.store import JobStore
from omniq.task.env import TaskConfig
from omniq.task.episodes import Controller
from omniq.task.evaluation import TestSet, evaluate
from omniq.task.policies import ObservationPolicy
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


def evaluate_sets(
    controller: Controller | ObservationPolicy,
    test_sets: Sequence[TestSet],
    *,
    task: TaskConfig,
    model: str | None,
    seed: int,
    log_dir: Path | None,
    metadata: dict,
) -> list[SetRecord]:
    """Evaluate `controller` on each set (with an MCAP log <log_dir>/<set>.mcap carrying `metadata`,
    unless `log_dir` is None) and measure the logged path; `seed`: of the sensor noise."""
    rows = []
    for test_set in test_sets:
        recorder = None if log_dir is None else evaluation_log(log_dir, metadata, test_set.name, keep=True)
        result = evaluate(controller, test_set, task=task, model=model, log=recorder, seed=seed)
        paths = legs = None
        if recorder is not None and recorder.episode_log is not None:
            paths = log_measures(recorder.episode_log)  # what read_episode of the file gives, unread
            bounds = [(a, a + t) for a, t in zip(result.appeared_s, result.per_target_s)]
            reached = [i not in result.missed for i in range(1, len(bounds) + 1)]
            legs = leg_shapes(recorder.episode_log, bounds, reached)
        rows.append(
            SetRecord(
                result.name,
                result.elapsed_s,
                result.reached,
                result.targets,
                result.per_target_s,
                result.missed,
                result.appeared_s,
                str(recorder.path) if recorder is not None else "",
                paths,
                result.per_target_spl,
                result.per_target_sct,
                result.per_target_least_s,
                *(legs or (None, None)),
            )
        )
    return rows


def _again_longer(controller, spec: JobSpec, records: list[SetRecord]) -> list[SetRecord]:
    """The sets of `records` that missed a target, run again (no logs) at `spec.long_limit` per
    target: the greedy policy and the physics are deterministic, so a run without a miss would be
    the same at both limits (nothing when `spec` has no longer limit)."""
    if spec.long_limit is None:
        return []
    missed = {r.name for r in records if r.missed}
    sets = [s for s in spec.test_sets if s.name in missed]
    task = replace(spec.task, target_time_limit=spec.long_limit)
    return evaluate_sets(
        controller, sets, task=task, model=spec.model, seed=spec.seed, log_dir=None, metadata={}
    )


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
    training a batch has done (`trained`: its result and the physics steps it took) only evaluates."""
    start = time.perf_counter()
    steps_before = OmniPhysics.steps_taken - (0 if trained is None else trained[1])
    if spec.policy is not None:
        if source is None or source.training is None:
            raise ValueError("an evaluation job needs the finished record of its policy job")
        (final, sets), (first, curriculum_sets) = _evaluate_stored(spec, source.training, folder)
        training = source.training
    elif spec.kind == "oracle":
        meta = {"method": "oracle", **decision_names()}
        final = first = Oracle()
        sets = curriculum_sets = _evaluate(final, spec, folder / "logs", meta)
        training = None
    else:
        done = None if trained is None else trained[0]
        (final, sets), (first, curriculum_sets), training = _train_and_evaluate(spec, folder, done)
    long_sets = _again_longer(final, spec, sets)
    curriculum_long = long_sets if curriculum_sets is sets else _again_longer(first, spec, curriculum_sets)
    generated = evaluate_sets(  # unlogged
        final,
        spec.generated_sets,
        task=spec.task,
        model=spec.model,
        seed=spec.seed,
        log_dir=None,
        metadata={},
    )
    if spec.kind == "oracle":
        curriculum_sets = curriculum_long = []  # the oracle has one protocol
    return JobRecord(
        spec.label if spec.kind != "oracle" else "oracle",
        spec.seed,
        sets,
        training,
        time.perf_counter() - start,
        curriculum_sets,
        _steps_since(steps_before),
        generated,
        long_sets,
        curriculum_long,
        batch_size=1 if trained is None else trained[2],
        backend=spec.backend.name,
        device=spec.backend.device,
    )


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
