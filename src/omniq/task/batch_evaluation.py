"""Greedy episodes of many worlds in lockstep: the evaluations of N (controller, targets) runs at once.

`greedy_episodes` runs each `GreedyRun` (a controller, its targets and the seed of its sensor noise)
through an episode of its own environment, as `omniq.task.episodes.run_episode` runs it greedily
(no learning, no logs), while every world still in its episode steps its control period in one
`omniq.sim.batch.step_worlds` call; the task's rules are applied to the period's frames of every
world at once (`omniq.task.batch_episodes.apply_frames_batch`). A world whose episode ends (every
target had its turn, or its time limit) leaves the batch; a world whose physics fails leaves it
with its PhysicsFailure, and the others go on. Each world is built as `omniq.task.evaluation.evaluate`
builds its one (`make_env(..., noise_seed=seed)`: its own physics, task and sensor-noise stream), so
its episode is bit-identical to the one it has alone, in a batch of any size (the rules that make it
hold are in `omniq.task.batch_episodes`'s docstring; the controllers decide one by one, each from its
own world's observation).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import dm_env

from omniq.errors import PhysicsFailure
from omniq.inputs import SEED
from omniq.learning.agents import Decision
from omniq.sim.batch import batch_rollout, step_worlds
from omniq.task.batch_episodes import BatchWorld, apply_frames_batch, command_worlds
from omniq.task.env import TaskConfig, make_env
from omniq.task.episodes import Controller, EpisodeResult
from omniq.task.policies import ObservationPolicy

RunProgress = Callable[[int, int], None]  # (run, targets ended so far), after each control period
Ended = tuple["EpisodeResult | PhysicsFailure", int]  # a run's episode (or failure), its physics steps


@dataclass(frozen=True)
class GreedyRun:
    """One greedy episode to run: `controller` through `targets`, its sensor noise seeded with `seed`."""

    controller: Controller | ObservationPolicy
    targets: tuple[tuple[float, float], ...]
    seed: int = 0

    def __post_init__(self) -> None:
        SEED.check(self.seed, "seed")
        controller = self.controller
        if not isinstance(controller, ObservationPolicy) and not callable(
            getattr(controller, "greedy", None)
        ):
            raise TypeError(
                f"controller must be an omniq controller or ObservationPolicy, got {controller!r}"[:200]
            )


@dataclass
class _Episode:
    """One world's greedy episode in progress."""

    run: GreedyRun
    world: BatchWorld
    timestep: dm_env.TimeStep  # the latest (its observation: what an ObservationPolicy decides from)
    observed: tuple[float, float]  # the (distance, angle) a controller decides from
    steps: int = 0
    total: float = 0.0

    def decide(self) -> Decision:
        """The next control step's decision, as `run_episode` makes it greedily."""
        controller = self.run.controller
        if isinstance(controller, ObservationPolicy):  # decides from the whole observation
            return controller.decide(self.timestep.observation, step=self.steps + 1)
        return controller.greedy(*self.observed)

    def conclude(self) -> bool:
        """After the rules were applied to the period's frames: the reward counted, the next
        observation taken (the task's whole observation only for an ObservationPolicy); whether the
        episode is over."""
        if isinstance(self.run.controller, ObservationPolicy):
            self.timestep = self.world.end_timestep()
            reward, last = float(self.timestep.reward), self.timestep.last()
        else:
            reward, distance, angle, last = self.world.end_step()
            self.observed = (distance, angle)
        self.total += reward
        return last

    def result(self) -> EpisodeResult:
        """What the episode did, as `run_episode` reports it."""
        task = self.world.task
        time = float(self.world.physics.data.time)
        return EpisodeResult(self.steps, time, self.total, tuple(task.outcomes), task.finished)

    def ended_targets(self) -> int:
        """How many targets have ended (reached or missed): all shown but the one on show."""
        shown = self.world.task.outcomes
        return len(shown) - (bool(shown) and shown[-1].ended_s is None)


def _start(run: GreedyRun, task: TaskConfig, model: str | None) -> _Episode:
    world = BatchWorld(make_env(targets=run.targets, task=task, model=model, noise_seed=run.seed))
    timestep = world.start()
    obs = timestep.observation
    return _Episode(run, world, timestep, (float(obs["target_distance"][0]), float(obs["target_angle"][0])))


def greedy_episodes(
    runs: Sequence[GreedyRun],
    *,
    task: TaskConfig | None = None,
    model: str | None = None,
    progress: RunProgress | None = None,
) -> list[Ended]:
    """Each run's greedy episode under `task` on `model` (one task and one model for the batch), all
    stepped in lockstep: each one's EpisodeResult (what `run_episode` gives for it alone) or the
    PhysicsFailure that ended it, with the physics steps it took (what `OmniPhysics.steps_taken`
    counted for it). `progress` hears, after every control period, each stepped run's count of
    ended targets."""
    for run in runs:
        if not isinstance(run, GreedyRun):
            raise TypeError(f"runs must be GreedyRun instances, got {run!r}"[:200])
    task = task or TaskConfig()
    episodes = [_start(run, task, model) for run in runs]
    if not episodes:
        return []
    out: list[EpisodeResult | PhysicsFailure | None] = [None] * len(episodes)
    rollout = batch_rollout([e.world.physics for e in episodes])
    nstep = episodes[0].world.n_sub_steps
    live = list(range(len(episodes)))
    try:
        while live:
            decisions = [episodes[i].decide() for i in live]
            for i in live:
                episodes[i].steps += 1
            command_worlds([episodes[i].world for i in live], [d.command for d in decisions])
            frames = step_worlds(rollout, live, nstep)
            for i, world_frames in zip(live, frames):
                if isinstance(world_frames, PhysicsFailure):
                    out[i] = world_frames
            stepped = [(i, f) for i, f in zip(live, frames) if not isinstance(f, PhysicsFailure)]
            worlds = [episodes[i].world for i, _ in stepped]
            apply_frames_batch([w.task for w in worlds], [w.physics for w in worlds], [f for _, f in stepped])
            for i, _ in stepped:
                if episodes[i].conclude():
                    out[i] = episodes[i].result()
                if progress is not None:
                    progress(i, episodes[i].ended_targets())
            live = [i for i in live if out[i] is None]
    finally:
        rollout.close()
    return [(ended, e.steps * nstep) for ended, e in zip(out, episodes)]  # type: ignore[misc] - all ended
