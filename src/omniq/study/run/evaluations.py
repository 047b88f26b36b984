"""A job's runs through test sets as SetRecords: the logged ones one at a time, the unlogged ones of
one policy, or of many jobs, in lockstep.

A logged run (an MCAP log, whose path is measured: `omniq.logs.measures`, `omniq.logs.legs`) goes
through `omniq.task.evaluation.evaluate` with its recorder, one set after another. Unlogged runs
(the generated sets, the re-runs at the longer limit, the test sets of a `--no-log` study) go
through `omniq.task.evaluation.evaluate_batch`: every run of one task and model at once, one physics
call per control period for all; each run's record is the one it has alone (bit-identical).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from omniq.errors import PhysicsFailure
from omniq.logs.legs import leg_shapes
from omniq.logs.measures import log_measures
from omniq.logs.recording import evaluation_log
from omniq.study.base.records import SetRecord
from omniq.task.env import TaskConfig
from omniq.task.episodes import Controller
from omniq.task.evaluation import SetResult, SetRun, TestSet, evaluate, evaluate_batch
from omniq.task.policies import ObservationPolicy


@dataclass(frozen=True)
class Unlogged:
    """One policy's unlogged runs to make: `controller` through `test_sets` under `task` on `model`,
    its sensor noise seeded with `seed`."""

    controller: Controller | ObservationPolicy
    test_sets: tuple[TestSet, ...]
    task: TaskConfig
    model: str | None
    seed: int


Recorded = tuple[
    "list[SetRecord] | PhysicsFailure", int
]  # a request's records (or failure), its physics steps


def evaluate_unlogged(requests: Sequence[Unlogged]) -> list[Recorded]:
    """Every request's runs, all of them in lockstep where they share a task and a model (one
    `evaluate_batch` for each such group, in the order they first appear): each request's records in
    its sets' order, or the PhysicsFailure of its first set that failed (what evaluating its sets
    one after another would raise), with the physics steps its runs took."""
    groups: dict[tuple, list[tuple[int, SetRun]]] = {}
    for k, request in enumerate(requests):
        for test_set in request.test_sets:
            run = SetRun(request.controller, test_set, request.seed)
            groups.setdefault((request.task, request.model), []).append((k, run))
    outcomes: list[list[tuple[SetResult | PhysicsFailure, int]]] = [[] for _ in requests]
    for (task, model), runs in groups.items():
        done = evaluate_batch([run for _, run in runs], task=task, model=model)
        for (k, _), outcome in zip(runs, done):
            outcomes[k].append(outcome)
    recorded: list[Recorded] = []
    for own in outcomes:
        steps = sum(s for _, s in own)
        failure = next((r for r, _ in own if isinstance(r, PhysicsFailure)), None)
        recorded.append((failure, steps) if failure is not None else ([set_record(r) for r, _ in own], steps))
    return recorded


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
    and the logged path measured; unless `log_dir` is None: then all sets at once, in lockstep);
    `seed`: of the sensor noise. PhysicsFailure where a run's physics fails."""
    if log_dir is None:
        [(records, _)] = evaluate_unlogged([Unlogged(controller, tuple(test_sets), task, model, seed)])
        if isinstance(records, PhysicsFailure):
            raise records
        return records
    rows = []
    for test_set in test_sets:
        recorder = evaluation_log(log_dir, metadata, test_set.name, keep=True)
        result = evaluate(controller, test_set, task=task, model=model, log=recorder, seed=seed)
        rows.append(set_record(result, recorder))
    return rows


def set_record(result: SetResult, recorder=None) -> SetRecord:
    """The record of one run (`recorder`: its `omniq.logs.EpisodeRecorder`, whose log is measured;
    None for an unlogged run)."""
    paths = legs = None
    if recorder is not None and recorder.episode_log is not None:
        paths = log_measures(recorder.episode_log)  # what read_episode of the file gives, unread
        bounds = [(a, a + t) for a, t in zip(result.appeared_s, result.per_target_s)]
        reached = [i not in result.missed for i in range(1, len(bounds) + 1)]
        legs = leg_shapes(recorder.episode_log, bounds, reached)
    return SetRecord(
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
