"""The paper's study: its variants (learner configurations) and `StudyConfig`, which makes the jobs.

A *variant* is a learner with its options (method, blend, state grid); a *job* is one variant
with one seed (`omniq.study.base.jobspec.JobSpec`), built by `Variant.training`, the one builder a
plain study and a sweep share (a plain study is one nominal cell). `omniq.study.run` runs them.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field, replace

from omniq.errors import ConfigError
from omniq.inputs import check_name
from omniq.learning.config import QLearningConfig
from omniq.sim.backends import Backend
from omniq.study.base.jobspec import JobSpec
from omniq.task.env import TaskConfig
from omniq.task.evaluation import TestSet, shipped_test_sets
from omniq.task.target_sets import shipped_generated_sets
from omniq.task.training import VALIDATION_SETS, TrainingConfig


@dataclass(frozen=True)
class Variant:
    """One learner configuration of the study."""

    name: str
    method: str
    blend: str = "fixed-speed"
    n_distance: int = 2
    n_angle: int = 8
    learned_by: str | None = None  # an evaluation-only variant: the variant whose trained tables it runs
    execution: str | None = None  # ... and the method whose execution rule runs them (`JobSpec.execution`)
    n_actions: int = 6  # the learner's action set (omniq.learning.actions)
    curriculum: bool = True  # False: random-target episodes alone (TrainingConfig.curriculum)
    alpha_decay: float = 0.0  # the learning rate's decay (QLearningConfig.alpha_decay); 0: constant

    def __post_init__(self) -> None:
        check_name(self.name, "variant")  # it names the variant's folders and files

    @property
    def n_states(self) -> int:
        return self.n_distance * self.n_angle

    def training(self, seed: int, task: TaskConfig, model: str | None, **settings: object) -> TrainingConfig:
        """This learner's training configuration with one seed on `task` (`settings`: the curriculum
        caps, membership functions or Q-learning settings): the one builder of a job's training; the
        variant's own action set, schedule and learning-rate decay where they are not the defaults."""
        if self.alpha_decay:
            settings["q"] = replace(settings.get("q") or QLearningConfig(), alpha_decay=self.alpha_decay)
        if self.n_actions != 6:
            settings["n_actions"] = self.n_actions
        if not self.curriculum:
            settings["curriculum"] = False
        return TrainingConfig(
            method=self.method,
            seed=seed,
            blend=self.blend,
            task=task,
            n_distance=self.n_distance,
            n_angle=self.n_angle,
            model=model,
            **settings,
        )


TEST_SETS = ("Test1", "Test2", "Test3", "Test4")  # the shipped test sets a study runs by default


def named_sets(names: tuple[str, ...] | list[str]) -> tuple[TestSet, ...]:
    """The shipped test sets of these names, in their order."""
    by_name = {s.name: s for s in shipped_test_sets()}
    return tuple(by_name[name] for name in names)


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
# The resolution study (`omniq reproduce --variants resolution`): crisp Q-learning on 16, 64 and 256
# states and the fuzzy method on 16 and on the 64-state 4 x 16 partition, every one with `seeds`
# seeds, one budget of experience and checkpoints (names of their own: GRIDS' seed cap is not theirs).
RESOLUTION = (
    Variant("crisp-16", "conventional"),
    Variant("crisp-64", "conventional", n_distance=4, n_angle=16),
    Variant("crisp-256", "conventional", n_distance=8, n_angle=32),
    Variant("fuzzy-16", "fuzzy"),
    Variant("fuzzy-64", "fuzzy", n_distance=4, n_angle=16),
)
# Learning apart from execution (no new training): the conventional tables executed with the fuzzy
# blend (each active state's greedy action weighted by membership), the fuzzy tables executed crisply
# (the dominant state's greedy action); with conventional and fuzzy, a 2 x 2 of learning x execution.
EXECUTION = (
    Variant("conventional-exec-blend", "conventional", learned_by="conventional", execution="fuzzy"),
    Variant("fuzzy-exec-crisp", "fuzzy", learned_by="fuzzy", execution="conventional"),
)
POWERED = MAIN + EXECUTION  # the default study: the paper's question, powered (the oracle always runs)

POWERED_SEEDS = 12
"""Seeds a method of the default study: the fewest at which a true fuzzy/conventional SCT ratio of
1.20 (the README's 30-seed estimate) is decided with 80 % power, from the per-seed spreads behind
that study's intervals (`omniq.study.analysis.power`; simulated power 0.82 at 12, 0.78 at 11)."""

VARIANT_SETS = {
    "powered": POWERED,
    "paper": MAIN + EXECUTION + BLENDS + GRIDS,
    "main": MAIN,
    "resolution": RESOLUTION,
}
"""The named variant sets of `omniq reproduce --variants` (default "powered", at `POWERED_SEEDS`)."""
DEFAULT_SET = "powered"
CURVE_FIRST_SET = 4  # a study's learning curves score on validation sets 5-8 (tuning selects on 1-4)
QUICK_SEEDS = 3  # `omniq reproduce --quick`: the default set at 3 seeds a method


@dataclass(frozen=True)
class StudyConfig:
    """Everything `omniq reproduce` runs, in one place."""

    seeds: int = POWERED_SEEDS  # seeds of the main variants (conventional, fuzzy, fql)
    blend_seeds: int = 5  # seeds of the other blends (capped at `seeds`)
    grid_seeds: int = (
        1  # seeds of the finer crisp grids (capped at `seeds`; each costs about 4x a 16-state job)
    )
    workers: int = field(default_factory=lambda: os.cpu_count() or 1)
    worlds: int = 1  # policy jobs each worker trains at once (omniq.study.run.batches)
    test_sets: tuple[str, ...] = TEST_SETS
    max_episodes: int = 600
    continuation_episodes: int = 100
    task: TaskConfig = field(default_factory=TaskConfig)
    variants: tuple[Variant, ...] = POWERED
    model: str | None = None
    log: bool = True  # write an MCAP log of every evaluation (the smoothness measures read them)
    generated_sets: int = 16  # the first this many shipped generated test sets, run by every final policy
    long_target_time_limit: float | None = 60.0  # s: a run with a miss is run again with this limit
    checkpoint_every: int | None = None  # every policy's checkpoints (TrainingConfig.checkpoint_every)
    checkpoint_sets: int = 4  # validation sets each checkpoint runs (TrainingConfig.checkpoint_sets)
    # ... from this one (0-based): 4, so that the curves score on sets 5-8, not on the first 4 that
    # `omniq tune` selects on (TrainingConfig.checkpoint_first_set)
    checkpoint_first_set: int = CURVE_FIRST_SET
    checkpoint_at: tuple[int, ...] | None = None  # or checkpoints at these control steps (TrainingConfig)
    budget_steps: int | None = None  # every policy's budget of control steps (TrainingConfig.budget_steps)
    first_seed: int = 0  # every variant's seeds are first_seed, first_seed + 1, ...
    # per variant name its Q-learning settings (omniq reproduce --tuned); the others at the defaults
    tuned: dict[str, QLearningConfig] = field(default_factory=dict)
    plan_sha256: str | None = None  # the pre-registered plan this study runs (omniq.study.design.plan)
    backend: Backend = Backend()  # the physics every job steps on (MuJoCo C, or Warp: keys of their own)

    def __post_init__(self) -> None:
        for name, least in (
            ("seeds", 1),
            ("blend_seeds", 1),
            ("grid_seeds", 0),
            ("workers", 1),
            ("worlds", 1),
            ("max_episodes", 1),
            ("continuation_episodes", 0),
            ("generated_sets", 0),
            ("first_seed", 0),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise ConfigError(
                    f"study option {name} must be an integer of at least {least}, got {value!r}"
                )
        available = len(shipped_generated_sets())
        if self.generated_sets > available:
            raise ConfigError(
                f"study option generated_sets must be at most {available}, got {self.generated_sets}"
            )
        longer = self.long_target_time_limit
        if longer is not None and not (
            isinstance(longer, (int, float)) and longer > self.task.target_time_limit
        ):
            raise ConfigError(
                f"study option long_target_time_limit must exceed the task's {self.task.target_time_limit} s, "
                f"got {longer!r}"
            )
        names = {v.name for v in self.variants}
        missing = [v for v in self.variants if v.learned_by is not None and v.learned_by not in names]
        if missing:
            raise ConfigError(
                f"study variant {missing[0].name!r} runs the tables of {missing[0].learned_by!r}, "
                "which the study does not train"
            )
        unknown = sorted(set(self.tuned) - names)
        if unknown:
            raise ConfigError(
                f"study option tuned names {unknown[0]!r}, which is not one of the study's variants"
            )
        if (
            isinstance(self.checkpoint_sets, int)
            and self.checkpoint_first_set + self.checkpoint_sets > VALIDATION_SETS
        ):
            # more sets than fit after it: they start earlier, into the tuning's
            object.__setattr__(self, "checkpoint_first_set", max(0, VALIDATION_SETS - self.checkpoint_sets))
        if self.checkpoint_at is not None:  # its own checks, before any job is made
            TrainingConfig(checkpoint_every=self.checkpoint_every, checkpoint_at=self.checkpoint_at)
        for name in ("checkpoint_every", "budget_steps"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise ConfigError(f"study option {name} must be a positive integer or None, got {value!r}")

    @classmethod
    def quick(
        cls, seeds: int = QUICK_SEEDS, workers: int | None = None, variants: tuple[Variant, ...] = POWERED
    ) -> StudyConfig:
        """A tiny configuration (minutes): short caps, one test set, two generated sets, and the runs
        with a miss again at 30 s per target (not 60: a barely trained policy misses most targets, and
        those re-runs were half of the quick study's physics); of the finer grids only 64 states."""
        return cls(
            seeds=seeds,
            workers=workers or os.cpu_count() or 1,
            test_sets=("Test1",),
            max_episodes=20,
            continuation_episodes=5,
            variants=tuple(v for v in variants if v not in GRIDS[1:]),
            generated_sets=2,
            long_target_time_limit=30.0,
        )

    def jobs(self) -> list[tuple[Variant, int]]:
        """(variant, seed) pairs in the study's order."""
        first = self.first_seed
        return [(v, s) for v in self.variants for s in range(first, first + self.seeds_of(v))]

    def specs(self) -> list[JobSpec]:
        """Every job of the study (the policies, then the oracle), as the engine runs them."""
        sets = self.selected_sets()
        extra = {
            "generated_sets": self.generated(),
            "long_limit": self.long_target_time_limit,
            "backend": self.backend,
        }
        by_name = {v.name: v for v in self.variants}

        def policy_job(v: Variant, s: int) -> JobSpec:
            return JobSpec(
                v.name, s, self.task, sets, self.training_config(v, s), self.model, self.log, **extra
            )

        jobs = []
        for v, s in self.jobs():
            if v.learned_by is None:
                jobs.append(policy_job(v, s))
            else:  # an evaluation job: the learner's policy job's tables, run by another execution rule
                source = policy_job(by_name[v.learned_by], s)
                jobs.append(
                    JobSpec(
                        v.name,
                        s,
                        self.task,
                        sets,
                        None,
                        self.model,
                        self.log,
                        source,
                        **extra,
                        execution=v.execution,
                    )
                )
        return [*jobs, JobSpec("oracle", 0, self.task, sets, None, self.model, self.log, **extra)]

    def generated(self) -> tuple[TestSet, ...]:
        """The generated test sets every final policy runs (`omniq.task.target_sets`)."""
        return tuple(shipped_generated_sets()[: self.generated_sets])

    def seeds_of(self, variant: Variant) -> int:
        """How many seeds `variant` is trained with (an evaluation-only variant: its learner's)."""
        if variant.learned_by is not None:
            return self.seeds_of(next(v for v in self.variants if v.name == variant.learned_by))
        if variant in GRIDS:
            return min(self.grid_seeds, self.seeds)
        if variant in BLENDS:
            return min(self.blend_seeds, self.seeds)
        return self.seeds

    def training_config(self, variant: Variant, seed: int) -> TrainingConfig:
        """The training configuration of one job."""
        return variant.training(
            seed,
            self.task,
            self.model,
            max_episodes=self.max_episodes,
            continuation_episodes=self.continuation_episodes,
            checkpoint_every=self.checkpoint_every,
            checkpoint_sets=self.checkpoint_sets,
            # (without checkpoints it means nothing: left at its default, so no job's key changes)
            checkpoint_first_set=self.checkpoint_first_set if self.has_checkpoints else 0,
            checkpoint_at=self.checkpoint_at,
            budget_steps=self.budget_steps,
            q=self.tuned.get(variant.name, QLearningConfig()),
        )

    @property
    def has_checkpoints(self) -> bool:
        """Whether every policy is measured along its training (checkpoint_every or checkpoint_at)."""
        return self.checkpoint_every is not None or self.checkpoint_at is not None

    def selected_sets(self) -> tuple[TestSet, ...]:
        """The test sets named in `test_sets`."""
        return named_sets(self.test_sets)


def config_dict(config: StudyConfig) -> dict:
    """The study's configuration, JSON-ready (results.json's "config")."""
    data = asdict(config)
    data["variants"] = [asdict(v) for v in config.variants]
    return data
