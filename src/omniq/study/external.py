"""Any controller through the study's protocol: a Gymnasium policy (a deep-RL baseline, a hand-written
law: `omniq.gym.policy_controller`) or one of omniq's own, run greedily through the test sets with an
MCAP log per set, scored and measured exactly as the study scores and measures its learners.

Scores: each set's elapsed time over the oracle's on the same set, task and robot (the oracle is run
here too, or given), and the study's normalised IQM, complete runs and targets reached
(`omniq.study.analysis.scores.method_scores`); smoothness: the study's measures of the logged paths
(`omniq.study.analysis.smoothness`). As every final policy of the study, the controller also runs the
16 shipped generated test sets (unlogged: SCT, SPL and success with intervals over the sets,
`omniq.study.analysis.target_sets`) and the test sets where it missed a target again at 60 s per
target (how many of those misses were slow successes). With one policy the intervals are points;
`summarise` pools several seeds of one method with the study's whole-policy intervals.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from omniq.errors import ConfigError
from omniq.inputs import SEED, TARGET_TIME_LIMIT, check_instance, check_model, check_name, check_unique_names
from omniq.learning.agents import decision_names
from omniq.learning.oracle import Oracle
from omniq.logs.recording import run_folder
from omniq.provenance import provenance
from omniq.study.analysis.scores import method_scores
from omniq.study.analysis.smoothness import smoothness_summary
from omniq.study.analysis.target_sets import generated_scores, long_limit
from omniq.study.base.records import JobRecord
from omniq.study.run.evaluations import evaluate_sets
from omniq.task.env import TaskConfig
from omniq.task.episodes import Controller
from omniq.task.evaluation import TestSet, shipped_test_sets
from omniq.task.policies import ObservationPolicy
from omniq.task.target_sets import shipped_generated_sets

LONG_TARGET_TIME_LIMIT = 60.0  # s per target: the study's re-runs of the runs with a miss


@dataclass(frozen=True)
class PolicyEvaluation:
    """A controller's runs through the test sets beside the oracle's, with the study's numbers."""

    record: JobRecord  # per set: elapsed time, targets reached, its log and the measures of its path
    oracle: JobRecord  # the oracle on the same sets, task and robot
    scores: dict  # normalised_iqm, complete_runs, targets_reached: {"point", "low", "high"}
    smoothness: dict  # per smoothness measure {"point", "low", "high"}; empty without logs
    generated: dict | None = None  # sets, seeds, sct, spl, success on the generated sets (None: none run)
    long_limit: dict | None = None  # limit_s, runs, misses, recovered, new_misses (None: no re-runs)

    @property
    def normalised(self) -> list[float]:
        """Each set's elapsed time over the oracle's (1 = the oracle)."""
        return [s.elapsed_s / o.elapsed_s for s, o in zip(self.record.sets, self.oracle.sets)]

    def as_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "policy": self.record.to_dict(),
            "oracle": self.oracle.to_dict(),
            "normalised": [round(v, 4) for v in self.normalised],
            "scores": self.scores,
            "smoothness": self.smoothness,
            "generated": self.generated,
            "long_limit": self.long_limit,
        }


@dataclass(frozen=True)
class Extra:
    """Beyond the test sets, as the study's final policies: the generated sets, the longer limit."""

    generated_sets: tuple[TestSet, ...] = field(default_factory=tuple)
    long_limit: float | None = None  # s per target for the runs with a miss (None: no re-runs)


def check_sets(test_sets: object, where: str, *, empty: bool = False) -> list[TestSet]:
    """`test_sets` (an API argument `where`) as a list of TestSet of distinct names (empty only with
    `empty`); TypeError or ConfigError naming `where` otherwise."""
    if isinstance(test_sets, (str, bytes)) or not isinstance(test_sets, Iterable):
        raise TypeError(f"{where} must be a list of TestSet, got {test_sets!r}"[:200])
    sets = list(test_sets)
    if not sets and not empty:
        raise ConfigError(f"{where} must hold at least one TestSet (None: the four shipped ones)")
    for index, test_set in enumerate(sets):
        check_instance(test_set, TestSet, f"{where}[{index}]", "a TestSet")
    check_unique_names([s.name for s in sets], where)
    return sets


def check_arguments(
    label: object, task: object, model: object, test_sets: object, seed: object, log_dir: object
) -> list[TestSet]:
    """The test sets to run (default: the four shipped ones), once every argument is what it may be;
    TypeError or ConfigError naming the argument otherwise, before anything runs or is written. The
    label and the set names become file names, so they are checked as names (never paths)."""
    check_instance(label, str, "label", "text (it names the log folder)")
    check_name(label, "label")
    if task is not None:
        check_instance(task, TaskConfig, "task", "a TaskConfig or None")
    check_model(model)
    SEED.check(seed, "seed")
    if log_dir is not None:
        check_instance(log_dir, (str, os.PathLike), "log_dir", "a folder's path, or None (no logs)")
    return shipped_test_sets() if test_sets is None else check_sets(test_sets, "test_sets")


def _runs(
    controller: Controller | ObservationPolicy,
    label: str,
    metadata: dict,
    test_sets: Sequence[TestSet],
    task: TaskConfig,
    model: str | None,
    seed: int,
    log_dir: str | Path | None,
    extra: Extra | None = None,
) -> JobRecord:
    """`controller` through `test_sets` (logged under `log_dir`) and, with `extra`, the generated sets
    and the runs with a miss at the longer limit (both unlogged), as a study job's record."""
    folder = None if log_dir is None else run_folder(log_dir, f"evaluate-{label}")
    # as a learner's log: the task (its unit speeds scale the command changes), versions, faults
    meta = {"config": {"task": asdict(task)}, **provenance(), **metadata}
    meta.update(faults=task.faults.to_dict(), noise_seed=seed)
    run = dict(task=task, model=model, seed=seed)
    sets = evaluate_sets(controller, test_sets, **run, log_dir=folder, metadata=meta)
    if extra is None:
        return JobRecord(label, seed, sets)
    generated = evaluate_sets(controller, extra.generated_sets, **run, log_dir=None, metadata={})
    long_sets = []
    if extra.long_limit is not None:
        missed = [s for s, r in zip(test_sets, sets) if r.missed]
        longer = {**run, "task": replace(task, target_time_limit=extra.long_limit)}
        long_sets = evaluate_sets(controller, missed, **longer, log_dir=None, metadata={})
    return JobRecord(label, seed, sets, generated_sets=generated, long_sets=long_sets)


def oracle_runs(
    *,
    task: TaskConfig | None = None,
    model: str | None = None,
    test_sets: Sequence[TestSet] | None = None,
    seed: int = 0,
    log_dir: str | Path | None = "logs",
) -> JobRecord:
    """The oracle through the test sets (default: the four shipped ones), logged under <log_dir>/evaluate-oracle-*."""
    sets = check_arguments("oracle", task, model, test_sets, seed, log_dir)
    meta = {"method": "oracle", **decision_names()}
    return _runs(Oracle(), "oracle", meta, sets, task or TaskConfig(), model, seed, log_dir)


def summarise(records: Sequence[JobRecord], oracle: JobRecord, long_limit_s: float | None = None) -> dict:
    """The study's scores and smoothness of several runs of one method (e.g. seeds), whole-policy
    intervals, and, where the runs have them, the generated sets' scores and the longer limit's
    recoveries (`long_limit_s`: the limit the runs with a miss were run again at)."""
    runs = list(records)
    smoothness = {k: None if v is None else v.as_dict() for k, v in smoothness_summary(runs).items()}
    generated = generated_scores(runs)
    longer = long_limit(runs, long_limit_s)
    return {
        "scores": method_scores(runs, oracle).to_dict(),
        "smoothness": smoothness,
        "generated": None if generated is None else generated.to_dict(),
        "long_limit": None if longer is None else longer.to_dict(),
    }


def evaluate_controller(
    controller: Controller | ObservationPolicy,
    *,
    label: str = "policy",
    task: TaskConfig | None = None,
    model: str | None = None,
    test_sets: Sequence[TestSet] | None = None,
    generated_sets: Sequence[TestSet] | None = None,
    long_target_time_limit: float | None = LONG_TARGET_TIME_LIMIT,
    seed: int = 0,
    log_dir: str | Path | None = "logs",
    metadata: dict | None = None,
    oracle: JobRecord | None = None,
) -> PolicyEvaluation:
    """Run `controller` through `test_sets` (default: the four shipped ones) under `task` on `model`,
    each set logged to <log_dir>/evaluate-<label>-<time>/<set>.mcap (None: no logs, no smoothness), and
    score it against `oracle` (default: run now, with the same settings); then, unlogged, through
    `generated_sets` (default: the 16 shipped generated test sets; ``()``: none) and, where a test set
    had a miss, through that set again at `long_target_time_limit` s per target (None: not; it must
    exceed the task's limit). `metadata` goes into the logs (``method`` defaults to `label`); `seed`:
    of the sensor noise of ``task.faults``."""
    sets = check_arguments(label, task, model, test_sets, seed, log_dir)
    if generated_sets is not None:
        check_sets(generated_sets, "generated_sets", empty=True)
    if metadata is not None:
        check_instance(metadata, dict, "metadata", "a dict of what the logs say, or None")
    if oracle is not None:
        check_instance(oracle, JobRecord, "oracle", "a JobRecord (oracle_runs) or None")
    if long_target_time_limit is not None:
        TARGET_TIME_LIMIT.check(long_target_time_limit, "long_target_time_limit")
    task = task or TaskConfig()
    generated = tuple(generated_sets) if generated_sets is not None else tuple(shipped_generated_sets())
    if long_target_time_limit is not None and not long_target_time_limit > task.target_time_limit:
        raise ConfigError(
            f"long_target_time_limit must exceed the task's {task.target_time_limit:g} s per target "
            f"(or be None), got {long_target_time_limit!r}"
        )
    partition = getattr(controller, "partition", None)
    meta = {"method": label, **decision_names(partition), **(metadata or {})}
    extra = Extra(generated, long_target_time_limit)
    record = _runs(controller, label, meta, sets, task, model, seed, log_dir, extra)
    if oracle is None:
        oracle = oracle_runs(task=task, model=model, test_sets=sets, seed=seed, log_dir=log_dir)
    if [s.name for s in oracle.sets] != [s.name for s in record.sets]:
        raise ValueError("the oracle's runs are not on the same test sets")
    summary = summarise([record], oracle, long_target_time_limit)
    return PolicyEvaluation(
        record, oracle, summary["scores"], summary["smoothness"], summary["generated"], summary["long_limit"]
    )
