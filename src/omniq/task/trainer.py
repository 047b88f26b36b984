"""Training: the paper's curriculum, then an optional continuation on random targets.

The control flow is `omniq.task.schedule.training_schedule`'s (the batched training follows it too).

The curriculum (Section IV): the robot starts at rest at the origin facing +x; the target is put
at the centre of one of the learner's state cells relative to the robot, and the episode is
repeated until the robot reaches it; then the target moves to the next state. One sweep visits
every state whose cell centre lies outside the goal (for the paper's 16 states: S2..S16) in order.
Training stops after a sweep in which every target was reached on the first try, or at the
episode cap. A continuation on random targets follows (100
episodes by default): the curriculum alone passes policies whose action values barely differ.
With `checkpoint_every`, the greedy policy is measured on validation sets along the way
(`omniq.task.checkpoints`), which changes nothing of what is learned.

With `budget_steps = N`, training is a budget of experience: N control steps in all. The curriculum
runs until it converges, reaches its episode cap or spends the budget, and the continuation then
fills the rest of the budget with random-target episodes (`continuation_episodes` is ignored);
training stops at exactly N control steps, mid-episode where the budget ends (that episode is
truncated, as its time limit would truncate it). The same seed gives the same Q table.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from omniq.inputs import check_callables, check_instance
from omniq.learning.agents import Agent
from omniq.task.checkpoints import Checkpoints
from omniq.task.env import make_env
from omniq.task.episodes import EpisodeResult, StepLog, run_episode
from omniq.task.schedule import EpisodeRequest, run_schedule, training_schedule
from omniq.task.training import EpisodeRecord, TrainingConfig, TrainingResult

__all__ = ["LogFactory", "train"]

LogFactory = Callable[[str, int], StepLog | None]  # (phase, episode) -> logger or None


def train(
    config: TrainingConfig,
    *,
    progress: Callable[[int, int], None] | None = None,
    log_factory: LogFactory | None = None,
) -> TrainingResult:
    """Train one policy; the same config (seed included) gives the identical Q table."""
    check_instance(config, TrainingConfig, "config", "a TrainingConfig")
    check_callables(progress=progress, log_factory=log_factory)
    rng = np.random.default_rng(config.seed)
    agent: Agent = config.agent()
    env = make_env(task=config.task, model=config.model, noise_seed=config.seed)
    history: list[EpisodeRecord] = []
    start = time.perf_counter()
    on_step = None
    if config.has_checkpoints:
        checkpoints = Checkpoints(config)

        def on_step() -> None:
            checkpoints.after_step(agent, history, env)

    def episode(request: EpisodeRequest) -> EpisodeResult:
        env.task.set_targets([request.target])
        log = log_factory(request.phase, request.index) if log_factory else None
        return run_episode(
            env, agent, learn=True, epsilon=request.epsilon, rng=rng, log=log, on_step=on_step,
            max_steps=request.max_steps,
        )  # fmt: skip

    end = run_schedule(training_schedule(config, rng, lambda: agent.q, history, progress), episode)
    wall = time.perf_counter() - start
    result = TrainingResult(
        config, agent.q.copy(), history, end.sweeps, end.converged, wall, end.curriculum_q
    )
    if config.has_checkpoints:
        result.curve, result.checkpoint_steps = checkpoints.curve(), checkpoints.physics_steps
    return result
