"""What a training runs, episode by episode: the curriculum's sweeps, then the continuation (with
`TrainingConfig.curriculum` False, the random-target episodes alone, explored as a curriculum is).

`training_schedule` is the training's control flow as a generator: it yields the next episode to
run (`EpisodeRequest`) and is sent what that episode did (`EpisodeResult`); it keeps the history, the
budget and the sweeps, and draws the continuation's random targets from the training's own stream
between episodes (the order `train` always drew them in). A single-world
training (`train`) and the batched one (`omniq.task.batch_training`) drive the same generator, so
both follow exactly the same schedule.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass

import numpy as np

from omniq.task.curriculum import curriculum_targets, random_target
from omniq.task.episodes import EpisodeResult
from omniq.task.training import EpisodeRecord, TrainingConfig


@dataclass(frozen=True)
class EpisodeRequest:
    """The next training episode: which one, at what target, how greedy, for at most how long."""

    index: int  # 0-based, over the whole training
    phase: str
    state: int
    target: tuple[float, float]
    epsilon: float
    max_steps: int | None  # what is left of the budget (None: no budget)


@dataclass(frozen=True)
class ScheduleEnd:
    """How the schedule ended."""

    sweeps: int
    converged: bool  # a sweep reached every target on the first try
    curriculum_q: np.ndarray  # the parameters at the end of the curriculum


Schedule = Generator[EpisodeRequest, EpisodeResult, ScheduleEnd]


def training_schedule(
    config: TrainingConfig,
    rng: np.random.Generator,
    parameters: Callable[[], np.ndarray],
    history: list[EpisodeRecord],
    progress: Callable[[int, int], None] | None = None,
) -> Schedule:
    """The episodes of a training of `config` (see `omniq.task.training`), appended to `history` as
    they finish; `parameters` gives the learner's parameters (copied at the end of the curriculum),
    `progress` is told (episodes done, episodes at most) after each episode."""
    sweep = curriculum_targets(config.partition(), config.task)
    budget = config.budget_steps
    total = config.max_episodes + (config.continuation_episodes if budget is None else 0)
    used = 0  # control steps of training so far

    def spent() -> bool:
        return budget is not None and used >= budget

    def episode(phase: str, state: int, target: tuple[float, float], continuation: int = -1):
        nonlocal used
        index = len(history)
        epsilon = config.q.epsilon(index) if continuation < 0 else config.q.continuation_epsilon(continuation)
        left = None if budget is None else budget - used
        result = yield EpisodeRequest(index, phase, state, target, epsilon, left)
        used += result.steps
        history.append(
            EpisodeRecord(
                index, phase, state, epsilon, result.steps, result.elapsed_s, result.episode_return,
                result.reached == 1,
            )
        )  # fmt: skip
        if progress:
            progress(len(history), total)
        return result

    sweeps, converged = 0, False
    while config.curriculum and len(history) < config.max_episodes and not converged and not spent():
        first_try, complete = True, True
        for state, target in sweep:
            tries, reached = 0, False
            while not reached and len(history) < config.max_episodes and not spent():
                tries += 1
                reached = bool((yield from episode("curriculum", state, target)).reached)
            first_try &= tries == 1
            if not reached:  # the cap (or the budget) stopped this sweep
                complete = False
                break
        if complete:
            sweeps += 1
            converged = first_try
    curriculum_q = parameters().copy()
    k = 0  # exploration on its own schedule (QLearningConfig); from the start without a curriculum
    while (k < config.continuation_episodes) if budget is None else not spent():
        target = random_target(rng, config.task.goal_partition(), config.task)
        yield from episode("continuation", -1, target, k if config.curriculum else -1)
        k += 1
    return ScheduleEnd(sweeps, converged, curriculum_q)


def run_schedule(schedule: Schedule, run: Callable[[EpisodeRequest], EpisodeResult]) -> ScheduleEnd:
    """Drive `schedule` to its end, running each episode it asks for with `run`."""
    try:
        request = next(schedule)
        while True:
            request = schedule.send(run(request))
    except StopIteration as stop:
        return stop.value
