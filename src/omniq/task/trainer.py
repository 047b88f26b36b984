"""Training: the paper's curriculum, then an optional continuation on random targets.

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

from omniq.learning.agents import Agent
from omniq.task.checkpoints import Checkpoints
from omniq.task.curriculum import curriculum_targets, random_target
from omniq.task.env import make_env
from omniq.task.episodes import EpisodeResult, StepLog, run_episode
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
    rng = np.random.default_rng(config.seed)
    partition = config.partition()
    agent: Agent = config.agent()
    sweep = curriculum_targets(partition, config.task)
    env = make_env(task=config.task, model=config.model, noise_seed=config.seed)
    history: list[EpisodeRecord] = []
    start = time.perf_counter()
    budget = config.budget_steps
    total = config.max_episodes + (config.continuation_episodes if budget is None else 0)
    used = 0  # control steps of training so far

    def spent() -> bool:
        return budget is not None and used >= budget

    on_step = None
    if config.checkpoint_every is not None:
        checkpoints = Checkpoints(config)

        def on_step() -> None:
            checkpoints.after_step(agent, history, env)

    def episode(phase: str, state: int, target: tuple[float, float], continuation: int = -1) -> EpisodeResult:
        nonlocal used
        index = len(history)
        epsilon = config.q.epsilon(index) if continuation < 0 else config.q.continuation_epsilon(continuation)
        env.task.set_targets([target])
        log = log_factory(phase, index) if log_factory else None
        left = None if budget is None else budget - used
        result = run_episode(
            env, agent, learn=True, epsilon=epsilon, rng=rng, log=log, on_step=on_step, max_steps=left
        )
        used += result.steps
        history.append(
            EpisodeRecord(
                index,
                phase,
                state,
                epsilon,
                result.steps,
                result.elapsed_s,
                result.episode_return,
                result.reached == 1,
            )
        )
        if progress:
            progress(len(history), total)
        return result

    sweeps, converged = 0, False
    while len(history) < config.max_episodes and not converged and not spent():
        first_try, complete = True, True
        for state, target in sweep:
            tries, reached = 0, False
            while not reached and len(history) < config.max_episodes and not spent():
                tries += 1
                reached = bool(episode("curriculum", state, target).reached)
            first_try &= tries == 1
            if not reached:  # the cap (or the budget) stopped this sweep
                complete = False
                break
        if complete:
            sweeps += 1
            converged = first_try
    curriculum_q = agent.q.copy()
    k = 0  # exploration on its own schedule (QLearningConfig)
    while (k < config.continuation_episodes) if budget is None else not spent():
        episode("continuation", -1, random_target(rng, config.task.goal_partition(), config.task), k)
        k += 1
    wall = time.perf_counter() - start
    result = TrainingResult(config, agent.q.copy(), history, sweeps, converged, wall, curriculum_q)
    if config.checkpoint_every is not None:
        result.curve, result.checkpoint_steps = checkpoints.curve(), checkpoints.physics_steps
    return result
