"""Train omniq's own fuzzy agent through the Gymnasium interface and get `omniq train`'s Q table.

The agent only sees what any Gymnasium agent sees: observations, rewards and the
terminated/truncated flags of `omniq/TargetReaching-v1` (one target per episode). The curriculum,
the epsilon schedule and the use of the random generator are those of `omniq.task.trainer.train`
(one generator for everything, drawn from in the same order), so the same seed gives the
bit-identical Q table:

    python experiments/gym_fuzzy_agent.py --method fuzzy --seed 0 --out gym-fuzzy-0
    omniq train --method fuzzy --seed 0 --out cli-fuzzy-0 --no-log
    # gym-fuzzy-0/q_table.npz == cli-fuzzy-0/q_table.npz; `omniq evaluate gym-fuzzy-0` runs it

Needs the gym extra: pip install -e ".[gym]".
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import numpy as np

import omniq.gym  # registers omniq/TargetReaching-v1
from omniq.learning.agents import METHOD_NAMES, make_agent
from omniq.learning.fuzzy import FuzzyPartition
from omniq.task.curriculum import curriculum_targets, random_target
from omniq.task.training import EpisodeRecord, TrainingConfig, TrainingResult, save_policy


def train_through_gym(config: TrainingConfig) -> TrainingResult:
    """`omniq.task.trainer.train`, with every episode run through the Gymnasium env (the config
    validated itself when it was made)."""
    rng = np.random.default_rng(config.seed)  # the only source of randomness: exploration and targets
    partition = config.partition()  # the learner's states (the task's goal always uses the paper's 16)
    agent = make_agent(config.method, partition, config.q, config.blend)
    sweep = curriculum_targets(partition)  # (state, target) for S2..S16
    env = omniq.gym.FuzzyObservation(
        gymnasium.make(omniq.gym.REACHING_ID, task=config.task, model=config.model), partition
    )
    history: list[EpisodeRecord] = []
    start = time.perf_counter()

    def episode(phase: str, state: int, target: tuple[float, float], continuation: int = -1) -> bool:
        """One learning episode on one target (the `continuation`-th of the continuation, which explores
        on its own schedule); whether the robot reached it."""
        epsilon = (
            config.q.epsilon(len(history))
            if continuation < 0
            else config.q.continuation_epsilon(continuation)
        )
        obs, info = env.reset(options={"target": target})
        steps, episode_return, done = 0, 0.0, False
        while not done:
            decision = agent.act(obs["target_distance"][0], obs["target_angle"][0], epsilon, rng)
            assert decision.dominant_state == obs["dominant_state"]  # the wrapper's state is the agent's
            obs, reward, terminated, truncated, info = env.step(decision.command)
            agent.update(decision, reward, obs["target_distance"][0], obs["target_angle"][0], terminated)
            steps, episode_return, done = steps + 1, episode_return + reward, terminated or truncated
        reached = info["targets_reached"] == 1
        history.append(
            EpisodeRecord(
                len(history), phase, state, epsilon, steps, info["sim_time"], episode_return, reached
            )
        )
        return reached

    # The paper's curriculum: each state's target until reached, sweep after sweep, until a sweep
    # reaches every target on the first try (or the episode cap).
    sweeps, converged = 0, False
    while len(history) < config.max_episodes and not converged:
        first_try, complete = True, True
        for state, target in sweep:
            tries, reached = 0, False
            while not reached and len(history) < config.max_episodes:
                tries += 1
                reached = episode("curriculum", state, target)
            first_try &= tries == 1
            if not reached:  # the cap stopped this sweep
                complete = False
                break
        if complete:
            sweeps += 1
            converged = first_try

    # The continuation: random targets around the robot, drawn from the same generator.
    for k in range(config.continuation_episodes):
        episode("continuation", -1, random_target(rng, FuzzyPartition(), config.task), k)
    env.close()
    return TrainingResult(config, agent.q.copy(), history, sweeps, converged, time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="fuzzy", choices=METHOD_NAMES)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=600, help="curriculum episode cap")
    parser.add_argument("--continuation", type=int, default=100, help="random-target episodes")
    parser.add_argument("--out", required=True, help="folder for q_table.npz and policy.json")
    args = parser.parse_args(argv)
    config = TrainingConfig(
        method=args.method,
        seed=args.seed,
        max_episodes=args.episodes,
        continuation_episodes=args.continuation,
    )
    result = train_through_gym(config)
    out = save_policy(result, args.out)
    print(
        f"{args.method} seed {args.seed} through Gymnasium: {result.episodes} episodes, "
        f"{result.sweeps} sweeps (converged {result.converged}), {result.wall_time_s:.1f} s -> {out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
