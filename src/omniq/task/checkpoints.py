"""Checkpoints by experience: the greedy policy measured every K control steps of training.

With `TrainingConfig.checkpoint_every = K`, training stops after every K-th control step (counted
over the whole training, curriculum and continuation, so mid-episode where it falls; or with
`checkpoint_at`, after each of the listed control steps, e.g. log-spaced 500, 1000, 2000, ...), and
`Checkpoints` runs a copy of the learner's greedy policy through the first
`TrainingConfig.checkpoint_sets` (default 4) of the 16 shipped validation sets from
`checkpoint_first_set` on (default 0: the first ones; a study's curves start at 4, apart from the
sets `omniq tune` selects on)
(`omniq.task.target_sets`, seed 2, disjoint from the test sets): no learning, no exploration, each
set in an environment of its own (its own physics, and its own sensor-noise stream seeded with the
training's seed, so every checkpoint sees the same noise), all sets of a checkpoint stepped in
lockstep (`omniq.task.evaluation.evaluate_batch`: each set's result is the one it has alone), and
in a batched training (`omniq.task.batch_training`) the sets of every world whose checkpoint falls
at one control period in one batch (`measure_together`). Training's random streams, environment
and parameters are untouched: a training with checkpoints learns the bit-identical parameters of
the same training without them. Their physics steps are counted apart (`physics_steps`; training's
own are the rest of `OmniPhysics.steps_taken`).

Each checkpoint is one point of the learning curve, CURVE_FILE of the policy folder:
``{"control_steps", "sim_seconds" (the simulated time of experience), "episode" (0-based, the
training episode it fell in), "score" (mean SCT over the sets: `omniq.task.legs`), "success" (the
share of the sets' targets reached)}``. A point is taken at every positive multiple of K, none at 0.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import ClassVar

from dm_control.rl import control

from omniq.errors import OmniqError, PhysicsFailure
from omniq.inputs import json_number, read_json
from omniq.learning.agents import Agent
from omniq.task.evaluation import SetResult, SetRun, TestSet, evaluate_batch
from omniq.task.target_sets import shipped_generated_sets
from omniq.task.training import CURVE_FILE, CurvePoint, EpisodeRecord, TrainingConfig


class Checkpoints:
    """Counts training's control steps and measures the greedy policy at every multiple of
    `config.checkpoint_every` on `sets` (default: the first `config.checkpoint_sets` validation sets).
    `seconds_taken` counts the wall seconds every instance in this process spent measuring (what
    `omniq bench --cost budget` reads to tell the checkpoints' time from training's)."""

    seconds_taken: ClassVar[float] = 0.0

    def __init__(self, config: TrainingConfig, sets: Sequence[TestSet] | None = None) -> None:
        if not config.has_checkpoints:
            raise ValueError("checkpoints need checkpoint_every or checkpoint_at")
        self.config = config
        first = config.checkpoint_first_set
        self.sets = tuple(
            sets or shipped_generated_sets("validation")[first : first + config.checkpoint_sets]
        )
        self.control_steps = 0
        self.physics_steps = 0  # taken by the checkpoints' evaluations
        self.points: list[CurvePoint] = []
        self.at = frozenset(config.checkpoint_at or ())

    def after_step(self, agent: Agent, history: Sequence[EpisodeRecord], env: control.Environment) -> None:
        """Training made one more control step in `env` (its episodes so far in `history`); a
        checkpoint where the count reaches a multiple of `checkpoint_every` (or one of `checkpoint_at`)."""
        seconds = self.count_step(history, env)
        if seconds is not None:
            [failure] = measure_together([self.due(agent, len(history), seconds)])
            if failure is not None:
                raise failure

    def count_step(self, history: Sequence[EpisodeRecord], env: control.Environment) -> float | None:
        """Count one more control step of training in `env`; where a checkpoint falls now, the
        simulated seconds of experience so far (its `sim_seconds`), else None."""
        self.control_steps += 1
        every = self.config.checkpoint_every
        if (self.control_steps % every) if every is not None else (self.control_steps not in self.at):
            return None
        return sum(h.elapsed_s for h in history) + float(env.physics.data.time)

    def due(self, agent: Agent, episode: int, sim_seconds: float) -> Due:
        """The checkpoint that falls now (training's `episode`, `sim_seconds` of experience), to be
        measured (`measure_together`): the greedy policy of a copy of `agent`'s parameters now, on
        each set."""
        policy = self.config.agent()
        policy.q[:] = agent.q  # a copy: nothing the check does reaches the learner
        runs = tuple(SetRun(policy, test_set, self.config.seed) for test_set in self.sets)
        return Due(self, runs, episode, sim_seconds)

    def add_point(self, episode: int, sim_seconds: float, results: Sequence[SetResult], steps: int) -> None:
        """The point of the checkpoint now, from the sets' `results` (which took `steps` physics steps)."""
        self.physics_steps += steps
        self.points.append(
            CurvePoint(
                self.control_steps,
                round(sim_seconds, 6),
                episode,
                round(sum(r.sct for r in results) / len(results), 6),
                round(sum(r.reached for r in results) / sum(r.targets for r in results), 6),
            )
        )

    def curve(self) -> list[CurvePoint]:
        """The points so far."""
        return list(self.points)


@dataclass(frozen=True)
class Due:
    """A checkpoint that falls now: whose, its runs (`Checkpoints.due`), its training episode and seconds."""

    checkpoints: Checkpoints
    runs: tuple[SetRun, ...]
    episode: int
    sim_seconds: float


def measure_together(due: Sequence[Due]) -> list[PhysicsFailure | None]:
    """Every checkpoint of `due` (of one task and model: a batch's) measured at once: the sets of all
    of them evaluated in one lockstep batch (`evaluate_batch`; each set's result the one it has alone),
    each one's point added. For each, the PhysicsFailure of one of its sets (no point added), or None."""
    if not due:
        return []
    config = due[0].checkpoints.config
    start = time.perf_counter()
    try:
        runs = [run for d in due for run in d.runs]
        outcomes = iter(evaluate_batch(runs, task=config.task, model=config.model))
    finally:
        Checkpoints.seconds_taken += time.perf_counter() - start
    failures: list[PhysicsFailure | None] = []
    for d in due:
        own = [next(outcomes) for _ in d.runs]
        failure = next((r for r, _ in own if isinstance(r, PhysicsFailure)), None)
        if failure is None:
            d.checkpoints.add_point(d.episode, d.sim_seconds, [r for r, _ in own], sum(s for _, s in own))
        failures.append(failure)
    return failures


def load_curve(policy_dir: str | Path) -> list[CurvePoint]:
    """The learning curve of a policy folder (CURVE_FILE); OmniqError if it has none or it is malformed."""
    path = Path(policy_dir) / CURVE_FILE
    data = read_json(path, "learning curve")
    if not isinstance(data, list):
        raise OmniqError(f"{path}: a learning curve is a list of points, got {type(data).__name__}")
    points, kinds = [], {f.name: str(f.type) for f in fields(CurvePoint)}
    for index, entry in enumerate(data, start=1):
        if not isinstance(entry, dict) or sorted(entry) != sorted(kinds):
            raise OmniqError(f"{path}: point {index} must have exactly {', '.join(kinds)}")
        where = f"{path}: point {index}: "
        values = {k: json_number(entry[k], where + k, integer=kind == "int") for k, kind in kinds.items()}
        points.append(CurvePoint(**values))
    return points
