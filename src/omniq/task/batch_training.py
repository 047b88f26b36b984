"""Training many seeds in one process, in lockstep: one physics call per control period for all.

`train_batch` trains N configurations that share a robot and a task (`batch_key`: the model, the
task with its faults, the learner's kind) as `omniq.task.trainer.train` trains each alone: every world follows its
own `training_schedule`, learns with its own random stream and its own sensor-noise stream, and
keeps its own checkpoints (those of every world that fall at one period are measured together, in
one lockstep evaluation: `omniq.task.checkpoints.measure_together`), while the batch steps every world that is still training through one
`step_worlds` call per control period (`omniq.task.batch_episodes` applies the task's rules to each
world's frames). A world whose episode ends starts its next one at the next period; a world whose
training ends leaves the batch. A seed's Q table, history, curve and elapsed times are bit-identical
to `train`'s for the same configuration, alone or in a batch of any size (tests check both; the
rules that make it hold are in `omniq.task.batch_episodes`). Training logs are not batched:
`train(config, log_factory=...)` writes them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from omniq.errors import ConfigError, PhysicsFailure
from omniq.learning.batch import StackedAgents
from omniq.learning.rows import DecisionRows
from omniq.sim.batch import BatchRollout, batch_rollout, step_worlds
from omniq.task.batch_episodes import BatchWorld, apply_frames_batch, command_worlds
from omniq.task.checkpoints import Checkpoints, Due, measure_together
from omniq.task.env import make_env
from omniq.task.episodes import EpisodeResult
from omniq.task.schedule import EpisodeRequest, Schedule, ScheduleEnd, training_schedule
from omniq.task.training import EpisodeRecord, TrainingConfig, TrainingResult

BatchProgress = Callable[[int, int, int], None]  # (world, episodes done, episodes at most)


def batch_key(config: TrainingConfig) -> tuple:
    """What configurations trained in one batch must share: the model, the task (its faults too)
    and the learner's kind and shape (the method, the state grid, the action set)."""
    return (
        config.model,
        config.task,
        config.method,
        config.n_distance,
        config.n_angle,
        config.distance_breakpoints,
        config.n_actions,
    )


@dataclass
class _Training:
    """One world's training in progress."""

    config: TrainingConfig
    world: BatchWorld
    rng: np.random.Generator
    history: list[EpisodeRecord] = field(default_factory=list)
    request: EpisodeRequest | None = None
    end: ScheduleEnd | None = None
    failure: PhysicsFailure | None = None
    observed: tuple[float, float] = (0.0, 0.0)
    steps: int = 0  # of the episode
    total: float = 0.0  # its return
    checkpoints: Checkpoints | None = None  # with checkpoints
    schedule: Schedule | None = None

    def start(self, request: EpisodeRequest | None) -> None:
        """The next episode of the schedule (None: the training is over)."""
        self.request = request
        if request is not None:
            self.world.task.set_targets([request.target])
            self.observed = self.world.reset()
            self.steps, self.total = 0, 0.0

    def finish_episode(self) -> None:
        """Tell the schedule what the episode did, and start the next one."""
        task = self.world.task
        result = EpisodeResult(
            self.steps, float(self.world.physics.data.time), self.total, tuple(task.outcomes), task.finished
        )
        try:
            self.start(self.schedule.send(result))
        except StopIteration as stop:
            self.end, self.request = stop.value, None


def _check(configs: Sequence[TrainingConfig]) -> None:
    if not configs:
        raise ConfigError("a batch needs at least one configuration")
    if len({batch_key(c) for c in configs}) != 1:
        raise ConfigError("a batch's configurations must share the model, the task and the learner's kind")


def train_batch(
    configs: Sequence[TrainingConfig], *, progress: BatchProgress | None = None
) -> list[TrainingResult | PhysicsFailure]:
    """Train every configuration of `configs` (one `batch_key`) in lockstep; each one's result, as
    `train` gives it (its `wall_time_s`: from the batch's start to the end of its own training; its
    `physics_steps` counted), or the PhysicsFailure that ended its training (the others go on)."""
    _check(configs)
    start = time.perf_counter()
    runs = [
        _Training(
            c,
            BatchWorld(make_env(task=c.task, model=c.model, noise_seed=c.seed)),
            np.random.default_rng(c.seed),
        )
        for c in configs
    ]
    agents = StackedAgents([c.agent() for c in configs])
    for i, run in enumerate(runs):
        tell = None if progress is None else (lambda done, total, i=i: progress(i, done, total))
        agent = agents.agents[i]
        run.schedule = training_schedule(run.config, run.rng, lambda agent=agent: agent.q, run.history, tell)
        if run.config.has_checkpoints:
            run.checkpoints = Checkpoints(run.config)
        run.start(next(run.schedule))
    rollout = batch_rollout([run.world.physics for run in runs])
    rngs = [run.rng for run in runs]
    walls = [0.0] * len(runs)
    while True:
        which = [i for i, run in enumerate(runs) if run.request is not None]
        if not which:
            break
        _period(runs, which, agents, rollout, rngs)
        for i in which:
            if runs[i].request is None:
                walls[i] = time.perf_counter() - start
    return [_result(run, agents.agents[i].q, walls[i]) for i, run in enumerate(runs)]


def _period(
    runs: list[_Training],
    which: list[int],
    agents: StackedAgents,
    rollout: BatchRollout,
    rngs: list[np.random.Generator],
) -> None:
    """One control period of every world in `which` (`rngs`: every world's learner's stream): decide,
    step them all at once, learn."""
    decisions = agents.act_rows(
        which, [runs[i].observed for i in which], [runs[i].request.epsilon for i in which], rngs
    )
    for i in which:
        runs[i].steps += 1
    commands = decisions.commands if isinstance(decisions, DecisionRows) else [d.command for d in decisions]
    command_worlds([runs[i].world for i in which], commands)
    frames = step_worlds(rollout, which, runs[which[0]].world.n_sub_steps)
    stepped = which
    failed = [k for k, world_frames in enumerate(frames) if isinstance(world_frames, PhysicsFailure)]
    if failed:
        for k in failed:
            runs[which[k]].failure, runs[which[k]].request = frames[k], None
        kept = [k for k in range(len(which)) if k not in failed]
        stepped, frames = [which[k] for k in kept], [frames[k] for k in kept]
        decisions = (
            decisions.take(kept) if isinstance(decisions, DecisionRows) else [decisions[k] for k in kept]
        )
    worlds = [runs[i].world for i in stepped]
    apply_frames_batch([w.task for w in worlds], [w.physics for w in worlds], frames)
    ended = [world.end_step() for world in worlds]  # (reward, distance, angle, last) each
    agents.update(
        stepped,
        decisions,
        [reward for reward, _, _, _ in ended],
        [(distance, angle) for _, distance, angle, _ in ended],
        # a missed target only truncates
        [last and world.task.goal_reached() for world, (*_, last) in zip(worlds, ended)],
    )  # each learner from its own transition (the order across worlds changes nothing: no state is shared)
    due: list[tuple[int, Due]] = []  # the checkpoints that fall now: measured together
    for i, (reward, distance, angle, last) in zip(stepped, ended):
        run = runs[i]
        run.total += reward
        run.observed = (distance, angle)
        seconds = None if run.checkpoints is None else run.checkpoints.count_step(run.history, run.world.env)
        if seconds is not None:
            due.append((i, run.checkpoints.due(agents.agents[i], len(run.history), seconds)))
        if last or (run.request.max_steps is not None and run.steps >= run.request.max_steps):
            run.finish_episode()
    for (i, _), failure in zip(due, measure_together([d for _, d in due])):
        if failure is not None:  # the checkpoint's physics failed: its training fails, as alone
            runs[i].failure, runs[i].request = failure, None


def _result(run: _Training, q: np.ndarray, wall: float) -> TrainingResult | PhysicsFailure:
    if run.failure is not None:
        return run.failure
    end = run.end
    result = TrainingResult(
        run.config, q.copy(), run.history, end.sweeps, end.converged, wall, end.curriculum_q
    )
    if run.checkpoints is not None:
        result.curve, result.checkpoint_steps = run.checkpoints.curve(), run.checkpoints.physics_steps
    control_steps = sum(h.steps for h in run.history)
    result.physics_steps = control_steps * run.world.n_sub_steps + result.checkpoint_steps
    return result
