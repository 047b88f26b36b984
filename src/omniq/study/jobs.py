"""The paper's study as a set of independent jobs: train one policy, evaluate it, measure it.

A *variant* is a learner with its options (method, blend, state grid); a *job* is one variant
with one seed. Every job trains with the curriculum, runs the greedy policy through the test
sets with MCAP logs, and measures the smoothness of the logged trajectories. Jobs run in worker
processes; `run_study` collects them into one JSON-ready dictionary that `omniq.study.report` turns
into tables and figures.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from omniq.errors import ConfigError
from omniq.learning.agents import decision_names
from omniq.learning.oracle import Oracle
from omniq.logs import read_episode
from omniq.logs.recording import evaluation_log
from omniq.study.paths import log_measures
from omniq.study.records import JobRecord, SetRecord, StudyRecord, TrainingRecord
from omniq.study.smoothness import trajectory_smoothness
from omniq.task.env import TaskConfig
from omniq.task.evaluation import TestSet, evaluate, shipped_test_sets
from omniq.task.training import Policy, TrainingConfig, save_policy, train, training_metadata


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
        """(variant, seed) pairs, slowest first so the pool stays busy."""
        pairs = [(v, s) for v in self.variants for s in range(self.seeds_of(v))]
        return sorted(pairs, key=lambda p: -p[0].n_states)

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


def _evaluate_logged(
    controller,
    test_sets: Sequence[TestSet],
    task: TaskConfig,
    log_dir: Path,
    metadata: dict,
    model: str | None,
) -> list[SetRecord]:
    """Evaluate on each set with an MCAP log, then measure the logged trajectory."""
    rows = []
    for test_set in test_sets:
        recorder = evaluation_log(log_dir, metadata, test_set.name)
        result = evaluate(controller, test_set, task=task, model=model, log=recorder)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            log = read_episode(recorder.path)
        appeared = result.appeared_s
        smooth = trajectory_smoothness(
            log.frame_times, log.base_poses, appeared, np.array(test_set.targets[: len(appeared)])
        )
        rows.append(
            SetRecord(
                result.name,
                result.elapsed_s,
                result.reached,
                result.targets,
                result.per_target_s,
                result.missed,
                result.appeared_s,
                str(recorder.path),
                smooth,
                log_measures(log).as_dict(),
            )
        )
    return rows


def run_job(config: StudyConfig, variant: Variant, seed: int, out: Path) -> JobRecord:
    """Train, save, evaluate and measure one policy."""
    start = time.perf_counter()
    training = config.training_config(variant, seed)
    result = train(training)
    policy_dir = save_policy(result, out / "policies" / f"{variant.name}-seed{seed}")
    policy = Policy(training, result.q, {})
    meta = {**training_metadata(training), "variant": variant.name}
    sets = _evaluate_logged(
        policy.agent(),
        config.selected_sets(),
        training.task,
        out / "logs" / f"{variant.name}-seed{seed}",
        meta,
        config.model,
    )
    record = TrainingRecord(
        policy=str(policy_dir),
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
    )
    return JobRecord(variant.name, seed, sets, record, time.perf_counter() - start)


def run_oracle(config: StudyConfig, out: Path) -> JobRecord:
    """The oracle through the same test sets (no training)."""
    sets = _evaluate_logged(
        Oracle(),
        config.selected_sets(),
        config.task,
        out / "logs" / "oracle",
        {"method": "oracle", **decision_names()},
        config.model,
    )
    return JobRecord("oracle", 0, sets)


def run_study(
    config: StudyConfig, out: str | Path, progress: Callable[[int, int, str], None] | None = None
) -> StudyRecord:
    """Run every job (in `config.workers` processes) and the oracle; return all records."""
    out = Path(out)
    jobs = config.jobs()
    start = time.perf_counter()
    records: list[JobRecord] = []
    total = len(jobs) + 1
    if config.workers <= 1:
        for variant, seed in jobs:
            records.append(run_job(config, variant, seed, out))
            if progress:
                progress(len(records), total, f"{variant.name} seed {seed}")
    else:
        with ProcessPoolExecutor(max_workers=config.workers) as pool:
            futures = {pool.submit(run_job, config, v, s, out): (v, s) for v, s in jobs}
            for future in as_completed(futures):
                records.append(future.result())
                variant, seed = futures[future]
                if progress:
                    progress(len(records), total, f"{variant.name} seed {seed}")
    oracle = run_oracle(config, out)
    if progress:
        progress(total, total, "oracle")
    order = [v.name for v in config.variants]
    records.sort(key=lambda r: (order.index(r.variant), r.seed))
    return StudyRecord(_config_dict(config), time.perf_counter() - start, records, oracle, order)


def _config_dict(config: StudyConfig) -> dict:
    data = asdict(replace(config))
    data["variants"] = [asdict(v) for v in config.variants]
    return data
