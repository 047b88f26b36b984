"""Any controller through the study's protocol: a Gymnasium policy (a deep-RL baseline, a hand-written
law: `omniq.gym.policy_controller`) or one of omniq's own, run greedily through the test sets with an
MCAP log per set, scored and measured exactly as the study scores and measures its learners.

Scores: each set's elapsed time over the oracle's on the same set, task and robot (the oracle is run
here too, or given), and the study's normalised IQM, complete runs and targets reached
(`omniq.study.analysis.scores.method_scores`); smoothness: the study's measures of the logged paths
(`omniq.study.analysis.smoothness`). With one policy the intervals are points; `summarise` pools
several seeds of one method with the study's whole-policy intervals.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from omniq.learning.agents import decision_names
from omniq.learning.oracle import Oracle
from omniq.logs.recording import run_folder
from omniq.provenance import provenance
from omniq.study.analysis.scores import method_scores
from omniq.study.analysis.smoothness import smoothness_summary
from omniq.study.base.records import JobRecord
from omniq.study.run.execute import evaluate_sets
from omniq.task.env import TaskConfig
from omniq.task.episodes import Controller
from omniq.task.evaluation import TestSet, shipped_test_sets
from omniq.task.policies import ObservationPolicy


@dataclass(frozen=True)
class PolicyEvaluation:
    """A controller's runs through the test sets beside the oracle's, with the study's numbers."""

    record: JobRecord  # per set: elapsed time, targets reached, its log and the measures of its path
    oracle: JobRecord  # the oracle on the same sets, task and robot
    scores: dict  # normalised_iqm, complete_runs, targets_reached: {"point", "low", "high"}
    smoothness: dict  # per smoothness measure {"point", "low", "high"}; empty without logs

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
        }


def _runs(
    controller: Controller | ObservationPolicy,
    label: str,
    metadata: dict,
    test_sets: Sequence[TestSet],
    task: TaskConfig,
    model: str | None,
    seed: int,
    log_dir: str | Path | None,
) -> JobRecord:
    folder = None if log_dir is None else run_folder(log_dir, f"evaluate-{label}")
    # as a learner's log: the task (its unit speeds scale the command changes), versions, faults
    meta = {"config": {"task": asdict(task)}, **provenance(), **metadata}
    meta.update(faults=task.faults.to_dict(), noise_seed=seed)
    sets = evaluate_sets(
        controller, test_sets, task=task, model=model, seed=seed, log_dir=folder, metadata=meta
    )
    return JobRecord(label, seed, sets)


def oracle_runs(
    *,
    task: TaskConfig | None = None,
    model: str | None = None,
    test_sets: Sequence[TestSet] | None = None,
    seed: int = 0,
    log_dir: str | Path | None = "logs",
) -> JobRecord:
    """The oracle through the test sets (default: the four shipped ones), logged under <log_dir>/evaluate-oracle-*."""
    sets = list(test_sets) if test_sets is not None else shipped_test_sets()
    meta = {"method": "oracle", **decision_names()}
    return _runs(Oracle(), "oracle", meta, sets, task or TaskConfig(), model, seed, log_dir)


def summarise(records: Sequence[JobRecord], oracle: JobRecord) -> dict[str, dict]:
    """The study's scores and smoothness of several runs of one method (e.g. seeds), whole-policy intervals."""
    runs = list(records)
    smoothness = {k: None if v is None else v.as_dict() for k, v in smoothness_summary(runs).items()}
    return {"scores": method_scores(runs, oracle).to_dict(), "smoothness": smoothness}


def evaluate_controller(
    controller: Controller | ObservationPolicy,
    *,
    label: str = "policy",
    task: TaskConfig | None = None,
    model: str | None = None,
    test_sets: Sequence[TestSet] | None = None,
    seed: int = 0,
    log_dir: str | Path | None = "logs",
    metadata: dict | None = None,
    oracle: JobRecord | None = None,
) -> PolicyEvaluation:
    """Run `controller` through `test_sets` (default: the four shipped ones) under `task` on `model`,
    each set logged to <log_dir>/evaluate-<label>-<time>/<set>.mcap (None: no logs, no smoothness), and
    score it against `oracle` (default: run now, with the same settings). `metadata` goes into the logs
    (``method`` defaults to `label`); `seed`: of the sensor noise of ``task.faults``."""
    task = task or TaskConfig()
    sets = list(test_sets) if test_sets is not None else shipped_test_sets()
    partition = getattr(controller, "partition", None)
    meta = {"method": label, **decision_names(partition), **(metadata or {})}
    record = _runs(controller, label, meta, sets, task, model, seed, log_dir)
    if oracle is None:
        oracle = oracle_runs(task=task, model=model, test_sets=sets, seed=seed, log_dir=log_dir)
    if [s.name for s in oracle.sets] != [s.name for s in record.sets]:
        raise ValueError("the oracle's runs are not on the same test sets")
    summary = summarise([record], oracle)
    return PolicyEvaluation(record, oracle, summary["scores"], summary["smoothness"])
