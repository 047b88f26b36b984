"""One episode: an agent (or the oracle) acting in the environment, learning or not, logged or not.

Training and evaluation both run episodes through `run_episode`, so what is learned and what is
measured go through the very same loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from dm_control.rl import control

from omniq.errors import reason_of
from omniq.learning.agents import Agent, Decision
from omniq.task.env import TargetOutcome, TargetReaching
from omniq.task.policies import ObservationPolicy


class Controller(Protocol):
    """Anything that turns (distance, angle) into a Decision: agents and the oracle."""

    def greedy(self, distance: float, angle: float) -> Decision: ...


class StepLog(Protocol):
    """What an episode logger provides (see `omniq.logs.EpisodeRecorder`)."""

    def attach(self, env: control.Environment) -> None: ...
    def before_step(self, env: control.Environment, decision: Decision, step: int) -> None: ...
    def after_step(self, env: control.Environment, reward: float) -> None: ...
    def events(self, events: list[tuple[float, str]]) -> None: ...
    def detach(self, env: control.Environment, cut_short: str | None = None) -> None: ...


@dataclass(frozen=True)
class EpisodeResult:
    """What one episode did."""

    steps: int
    elapsed_s: float  # simulated time until the episode ended
    episode_return: float
    outcomes: tuple[TargetOutcome, ...]
    terminal: bool  # ended because every target had its turn (not truncated)

    @property
    def reached(self) -> int:
        return sum(o.reached for o in self.outcomes)


def _observe(timestep) -> tuple[float, float]:
    obs = timestep.observation
    return float(obs["target_distance"][0]), float(obs["target_angle"][0])


def run_episode(
    env: control.Environment,
    controller: Agent | Controller | ObservationPolicy,
    *,
    learn: bool = False,
    epsilon: float = 0.0,
    rng: np.random.Generator | None = None,
    log: StepLog | None = None,
    on_step: Callable[[], None] | None = None,
    max_steps: int | None = None,
) -> EpisodeResult:
    """Run one episode. With `learn`, the agent acts epsilon-greedily and updates after each step;
    `on_step` is called after every control step, once the agent has learned from it. `max_steps`
    truncates the episode after that many control steps (as its time limit would: not terminal)."""
    if learn and (rng is None or not isinstance(controller, Agent)):
        raise ValueError("learning needs an Agent and an rng")
    task: TargetReaching = env.task
    timestep = env.reset()
    if log is not None:
        log.attach(env)
        log.events(task.events)
    distance, angle = _observe(timestep)
    steps, total = 0, 0.0
    try:
        while not timestep.last() and (max_steps is None or steps < max_steps):
            if learn:
                decision = controller.act(distance, angle, epsilon, rng)
            elif isinstance(controller, ObservationPolicy):  # decides from the whole observation
                decision = controller.decide(timestep.observation, step=steps + 1)
            else:
                decision = controller.greedy(distance, angle)
            seen_events = len(task.events)
            steps += 1
            if log is not None:
                log.before_step(env, decision, steps)
            timestep = env.step(decision.command)
            next_distance, next_angle = _observe(timestep)
            reward = float(timestep.reward)
            total += reward
            if learn:
                terminal = timestep.last() and task.goal_reached()  # a missed target only truncates
                controller.update(decision, reward, next_distance, next_angle, terminal)
            if log is not None:
                log.after_step(env, reward)
                log.events(task.events[seen_events:])
            distance, angle = next_distance, next_angle
            if on_step is not None:
                on_step()
    except BaseException as exc:  # the log says why the episode ended early, then the error goes on
        if log is not None:
            log.detach(env, cut_short=reason_of(exc))
        raise
    if log is not None:
        log.detach(env)
    return EpisodeResult(
        steps=steps,
        elapsed_s=float(env.physics.data.time),
        episode_return=total,
        outcomes=tuple(task.outcomes),
        terminal=task.finished,
    )
