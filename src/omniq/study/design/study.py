"""The paper's study as a set of independent jobs: train one policy, evaluate it, measure it.

A *variant* is a learner with its options (method, blend, state grid); a *job* is one variant
with one seed (`omniq.study.jobspec.JobSpec`). Every job trains with the curriculum and the
continuation episodes, runs the greedy policy through the test sets with MCAP logs, both as it
stood at the end of the curriculum (the paper's protocol) and at the end (ours), and measures the
smoothness of the logged trajectories. `execute` does one job in a folder; `omniq.study.run.engine`
runs them in worker processes or on Ray and keeps their results in a job store.
"""

from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from omniq.errors import ConfigError
from omniq.learning.agents import decision_names
from omniq.learning.oracle import Oracle
from omniq.logs.measures import log_measures
from omniq.logs.recording import evaluation_log
from omniq.sim.physics import OmniPhysics
from omniq.study.base.jobspec import JobSpec
from omniq.study.base.records import JobRecord, SetRecord, TrainingRecord
from omniq.study.smoothness import Smoothness, trajectory_smoothness
from omniq.task.env import TaskConfig
from omniq.task.evaluation import TestSet, evaluate, shipped_test_sets
from omniq.task.training import (
    Policy,
    TrainingConfig,
    TrainingResult,
    load_policy,
    save_policy,
    train,
    training_metadata,
)


@dataclass(frozen=True)
class Variant:
    """One learner configuration of the study."""

    name: str
    method: str
    blend: str = "fixed-speed"
    n_distance: int = 2
    n_angle: int = 8

    @property
    def n_states(self) -> int:
        return self.n_distance * self.n_angle


MAIN = (
    Variant("conventional", "conventional"),
    Variant("fuzzy", "fuzzy"),
    Variant("fql", "fql"),
)
BLENDS = (
    Variant("fuzzy-literal", "fuzzy", blend="literal"),
    Variant("fql-literal", "fql", blend="literal"),
    Variant("fuzzy-max-component", "fuzzy", blend="max-component"),
)
GRIDS = (
    Variant("conventional-64", "conventional", n_distance=4, n_angle=16),
    Variant("conventional-256", "conventional", n_distance=8, n_angle=32),
)


@dataclass(frozen=True)
class StudyConfig:
    """Everything `omniq reproduce` runs, in one place."""

    seeds: int = 5  # seeds of the main variants (conventional, fuzzy, fql)
    blend_seeds: int = 2  # seeds of the other blends (capped at `seeds`)
    grid_seeds: int = (
        1  # seeds of the finer crisp grids (capped at `seeds`; each costs about 4x a 16-state job)
    )
    workers: int = field(default_factory=lambda: os.cpu_count() or 1)
    test_sets: tuple[str, ...] = ("Test1", "Test2", "Test3", "Test4")
    max_episodes: int = 600
    continuation_episodes: int = 100
    task: TaskConfig = field(default_factory=TaskConfig)
    variants: tuple[Variant, ...] = MAIN + BLENDS + GRIDS
    model: str | None = None
    log: bool = True  # write an MCAP log of every evaluation (the smoothness measures read them)

    def __post_init__(self) -> None:
        for name, least in (
            ("seeds", 1),
            ("blend_seeds", 1),
            ("grid_seeds", 0),
            ("workers", 1),
            ("max_episodes", 1),
            ("continuation_episodes", 0),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise ConfigError(
                    f"study option {name} must be an integer of at least {least}, got {value!r}"
                )

    @classmethod
    def quick(cls, seeds: int = 1, workers: int | None = None) -> StudyConfig:
        """A tiny configuration (minutes): short caps, one test set, no finer grids beyond 64."""
        return cls(
            seeds=seeds,
            workers=workers or os.cpu_count() or 1,
            test_sets=("Test1",),
            max_episodes=20,
            continuation_episodes=5,
            variants=MAIN + BLENDS + GRIDS[:1],
        )

    def jobs(self) -> list[tuple[Variant, int]]:
        """(variant, seed) pairs in the study's order."""
        return [(v, s) for v in self.variants for s in range(self.seeds_of(v))]

    def specs(self) -> list[JobSpec]:
        """Every job of the study (the policies, then the oracle), as the engine runs them."""
        sets = tuple(self.selected_sets())
        policies = [
            JobSpec(v.name, s, self.task, sets, self.training_config(v, s), self.model, self.log)
            for v, s in self.jobs()
        ]
        return [*policies, JobSpec("oracle", 0, self.task, sets, None, self.model, self.log)]

    def seeds_of(self, variant: Variant) -> int:
        """How many seeds `variant` is trained with."""
        if variant in GRIDS:
            return min(self.grid_seeds, self.seeds)
        if variant in BLENDS:
            return min(self.blend_seeds, self.seeds)
        return self.seeds

    def training_config(self, variant: Variant, seed: int) -> TrainingConfig:
        """The training configuration of one job."""
        return TrainingConfig(
            method=variant.method,
            seed=seed,
            blend=variant.blend,
            task=self.task,
            n_distance=variant.n_distance,
            n_angle=variant.n_angle,
            max_episodes=self.max_episodes,
            continuation_episodes=self.continuation_episodes,
            model=self.model,
        )

    def selected_sets(self) -> list[TestSet]:
        """The test sets named in `test_sets`."""
        by_name = {s.name: s for s in shipped_test_sets()}
        return [by_name[name] for name in self.test_sets]


def _evaluate(
    controller,
    spec: JobSpec,
    log_dir: Path,
    metadata: dict,
) -> list[SetRecord]:
    """Evaluate on each set (with an MCAP log unless `spec.log` is off) and measure the logged path."""
    rows = []
    for test_set in spec.test_sets:
        recorder = evaluation_log(log_dir, metadata, test_set.name, keep=True) if spec.log else None
        result = evaluate(
            controller, test_set, task=spec.task, model=spec.model, log=recorder, seed=spec.seed
        )
        smooth, paths = Smoothness.undefined(), {}
        if recorder is not None and recorder.episode_log is not None:
            log = recorder.episode_log  # what read_episode of the file gives, without reading it
            targets = np.array(test_set.targets[: len(result.appeared_s)])
            smooth = trajectory_smoothness(log.frame_times, log.base_poses, result.appeared_s, targets)
            paths = log_measures(log).as_dict()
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
                smooth,
                paths,
            )
        )
    return rows


def _training_record(result: TrainingResult, policy: Path, curriculum: TrainingResult, first: Path):
    return TrainingRecord(
        policy=str(policy),
        episodes=result.episodes,
        curriculum_episodes=sum(h.phase == "curriculum" for h in result.history),
        curriculum_sweeps=result.sweeps,
        converged=result.converged,
        training_wall_s=result.wall_time_s,
        learning_curve={
            "steps": [h.steps for h in result.history],
            "return": [round(h.episode_return, 3) for h in result.history],
            "reached": [h.reached for h in result.history],
        },
        greedy_actions=np.argmax(result.q, axis=1).tolist(),
        curriculum_policy=str(first),
        curriculum_greedy_actions=np.argmax(curriculum.q, axis=1).tolist(),
    )


def execute(spec: JobSpec, folder: Path, source: JobRecord | None = None) -> JobRecord:
    """Do one job, writing its policies and logs under `folder`; return its record. An evaluation
    job evaluates the policies of `source`, the finished record of `spec.policy`."""
    start = time.perf_counter()
    steps_before = OmniPhysics.steps_taken
    if spec.policy is not None:
        if source is None or source.training is None:
            raise ValueError("an evaluation job needs the finished record of its policy job")
        sets, curriculum_sets = _evaluate_stored(spec, source.training, folder)
        wall = time.perf_counter() - start
        steps = _steps_since(steps_before)
        return JobRecord(spec.label, spec.seed, sets, source.training, wall, curriculum_sets, steps)
    if spec.training is None:
        meta = {"method": "oracle", **decision_names()}
        sets = _evaluate(Oracle(), spec, folder / "logs", meta)
        return JobRecord("oracle", 0, sets, None, time.perf_counter() - start, [], _steps_since(steps_before))
    training = spec.training
    result = train(training)
    curriculum = result.curriculum_only()
    policy_dir = save_policy(result, folder / "policy")
    meta = {**training_metadata(training), "variant": spec.label}
    sets = _evaluate(Policy(training, result.q, {}).agent(), spec, folder / "logs", meta)
    if training.continuation_episodes:
        first_dir = save_policy(curriculum, folder / "policy-curriculum")
        first_meta = {**training_metadata(curriculum.config), "variant": spec.label, "protocol": "curriculum"}
        agent = Policy(curriculum.config, curriculum.q, {}).agent()
        curriculum_sets = _evaluate(agent, spec, folder / "logs-curriculum", first_meta)
    else:  # the curriculum is the whole training: the same policy
        first_dir, curriculum_sets = policy_dir, sets
    record = _training_record(result, policy_dir, curriculum, first_dir)
    wall = time.perf_counter() - start
    return JobRecord(spec.label, spec.seed, sets, record, wall, curriculum_sets, _steps_since(steps_before))


def _evaluate_stored(spec: JobSpec, trained: TrainingRecord, folder: Path) -> tuple[list, list]:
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
        }
        runs.append(_evaluate(policy.agent(), spec, folder / logs, meta))
    return runs[0], runs[-1]


def _steps_since(before: int) -> int:
    return OmniPhysics.steps_taken - before


def config_dict(config: StudyConfig) -> dict:
    """The study's configuration, JSON-ready (results.json's "config")."""
    data = asdict(config)
    data["variants"] = [asdict(v) for v in config.variants]
    return data
