"""What one job of a study is, and the key that names its result.

A job is a *policy* job (train one learner with one seed, then evaluate the greedy policy on the
test sets, at the end of the curriculum and after the continuation episodes), an *evaluation* job
(evaluate the policies another job trained, on a robot or task that differs from the one they
were trained on: the deployment question of a sweep; or by another method's execution rule,
`execution`: learning apart from execution), or the *oracle* job (evaluate the oracle). Its key is the SHA-256 of everything that
decides its result: the training configuration (seed, task, learner, curriculum caps), the test
sets' targets, the robot model's contents (not its path, so a study moved to another machine
still finds its jobs), whether episode logs are written, and `JOB_VERSION`, which changes when
what a job computes changes. A variant's display name is not part of the key: two studies that
call the same configuration by different names share its result.

The physics backend enters the key where it is not MuJoCo C (every job stored before the Warp
backend was a C job, and keeps its key): a MuJoCo Warp job's identity has "backend": {"name": "warp",
"device": "cpu" or "cuda"}. The device is part of it because Warp's float32 arithmetic is not the
same bits on the CPU (LLVM) and on a GPU (CUDA's fused multiply-adds, its own transcendental
functions and the order of atomic sums), so a job checked on the CPU never stands for a GPU's.
The versions of mujoco-warp and warp-lang are not (as MuJoCo's is not for C jobs: the extra pins
them, and a change of what a job computes bumps `JOB_VERSION`); the job record names them.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from functools import cached_property, lru_cache
from pathlib import Path

from omniq.sim.backends import Backend
from omniq.sim.model import model_path
from omniq.task.env import TaskConfig
from omniq.task.evaluation import TestSet
from omniq.task.training import TrainingConfig

JOB_VERSION = 3  # 2: the physics of explicit contact pairs, PGS and one rollout per step; 3: per-leg
# scores and leg shapes in the records, the generated sets and the longer limit
"""Bumped when a job's outputs change meaning, so that older stored results are not reused."""

KEY_LENGTH = 16  # hex digits of the key used in folder names (64 bits)

# Settings added after stores were first written enter the identity only where they differ from
# their defaults, so that every job computed before they existed keeps its key.
LATER_SETTINGS = {
    "task": {"goal_radius": TaskConfig().goal_radius, "ramp": "bang"},
    "training": {
        "distance_breakpoints": None,
        "n_actions": 6,
        "checkpoint_every": None,
        "checkpoint_at": None,
        "checkpoint_sets": 4,
        "checkpoint_first_set": 0,
        "budget_steps": None,
        "curriculum": True,
    },
    "q": {"alpha_decay": 0.0},
}


def _identity_part(values: dict, section: str) -> dict:
    """`values` (a task's or a training's settings) without the later settings at their defaults."""
    later = LATER_SETTINGS[section]
    part = {k: v for k, v in values.items() if k not in later or v != later[k]}
    if section == "training" and isinstance(part.get("task"), dict):
        part["task"] = _identity_part(part["task"], "task")
    if section == "training" and isinstance(part.get("q"), dict):
        part["q"] = _identity_part(part["q"], "q")
    return part


@lru_cache(maxsize=16)
def _file_sha256(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def model_digest(model: str | None) -> str:
    """SHA-256 of the robot model's file contents (the shipped model when `model` is None)."""
    return _file_sha256(str(model_path(model).resolve()))


@dataclass(frozen=True)
class JobSpec:
    """One job: a policy to train and evaluate (`training` set), the evaluation of another job's
    policies (`policy` set), or the oracle (`training` None)."""

    label: str  # display name, e.g. "fuzzy" (a variant) or "oracle"; not part of the key
    seed: int
    task: TaskConfig
    test_sets: tuple[TestSet, ...]
    training: TrainingConfig | None = None
    model: str | None = None
    log: bool = True
    policy: JobSpec | None = None  # an evaluation job: the policy job whose policies it evaluates
    generated_sets: tuple[TestSet, ...] = ()  # also run (the final policy, no logs) on these
    long_limit: float | None = None  # a set with a miss is run again with this per-target limit (s)
    execution: str | None = None  # an evaluation job: run the tables by this method's rule (None: their own)
    backend: Backend = Backend()  # the physics that steps it (MuJoCo C, or MuJoCo Warp on a device)

    @property
    def kind(self) -> str:
        """One of "policy", "evaluation" and "oracle"."""
        if self.policy is not None:
            return "evaluation"
        return "oracle" if self.training is None else "policy"

    def identity(self) -> dict:
        """Everything that decides the job's result, JSON-ready (what the key hashes)."""
        training = None
        if self.kind == "policy":
            training = {k: v for k, v in self.training.to_dict().items() if k != "model"}
            training = _identity_part(training, "training")
        identity = {
            "job_version": JOB_VERSION,
            "kind": self.kind,
            "training": training,
            "policy": None if self.policy is None else self.policy.key,
            "task": _identity_part(asdict(self.task), "task"),
            "test_sets": [[s.name, [list(t) for t in s.targets]] for s in self.test_sets],
            "model_sha256": model_digest(self.model),
            "log": self.log,
            "generated_sets": [[s.name, [list(t) for t in s.targets]] for s in self.generated_sets],
            "long_limit": self.long_limit,
        }
        if self.execution is not None:  # (absent otherwise: every earlier evaluation job keeps its key)
            identity["execution"] = self.execution
        if not self.backend.is_c:  # (absent for MuJoCo C: every earlier job keeps its key)
            identity["backend"] = self.backend.to_dict()
        return json.loads(json.dumps(identity))  # tuples as lists: as a job.json reads back

    @cached_property  # a sweep's --dry-run asks it of thousands of jobs, several times each
    def key(self) -> str:
        """The job's key: a prefix of the SHA-256 of its canonical identity."""
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:KEY_LENGTH]

    @property
    def name(self) -> str:
        """The job's folder name in a store: readable label and seed, then the key."""
        who = "oracle" if self.kind == "oracle" else f"{self.label}-seed{self.seed}"
        return f"{who}-{self.key}"

    def estimated_steps(self) -> int:
        """A rough count of the physics steps the job takes, for the order jobs start in and --dry-run's
        estimate only (no result depends on it).

        The model, of the default study's jobs: a curriculum costs about 10 episodes per state of the
        learner's grid (capped by `max_episodes`), an episode about 10 s of simulated time, and an
        evaluation about 8 s per target.
        """
        dt = 0.004
        evaluations = 1 if self.kind == "oracle" else 2
        targets = sum(len(s.targets) for s in self.test_sets)
        steps = evaluations * targets * 8.0 / dt
        steps += sum(len(s.targets) for s in self.generated_sets) * 6.0 / dt  # unlogged, final policy only
        if self.kind == "policy":
            n_states = self.training.n_distance * self.training.n_angle
            episodes = min(self.training.max_episodes, 10 * n_states) + self.training.continuation_episodes
            steps += episodes * 10.0 / dt
            steps += experience_adjustment(self.training, episodes * 10.0 / dt, dt)
        return int(steps)


def experience_adjustment(training: TrainingConfig, estimated: float, dt: float) -> float:
    """What a budget (its control steps in place of the episode estimate `estimated`) and checkpoints
    (each about `checkpoint_sets` x 7 targets x 14 s: between a policy that reaches its targets in 8 s
    and one that misses them all, 20 s each) add to a policy job's estimated physics steps."""
    period = training.task.control_period
    training_steps = estimated if training.budget_steps is None else training.budget_steps * period / dt
    extra = training_steps - estimated
    if training.has_checkpoints:
        steps = int(training_steps * dt / period)
        at = training.checkpoint_at
        checkpoints = steps // training.checkpoint_every if at is None else sum(a <= steps for a in at)
        extra += checkpoints * training.checkpoint_sets * 7 * 14.0 / dt
    return extra


def with_prerequisites(specs: Sequence[JobSpec]) -> list[JobSpec]:
    """`specs` and the policy jobs their evaluation jobs need, each once (first occurrence kept)."""
    needed = [*specs, *(s.policy for s in specs if s.policy is not None)]
    return list({spec.key: spec for spec in needed}.values())
