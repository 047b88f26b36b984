"""Where the training's targets are: one curriculum sweep (the learner's cell centres) and a random
target for the continuation episodes."""

from __future__ import annotations

import numpy as np

from omniq.learning.fuzzy import GOAL_STATE, FuzzyPartition
from omniq.task.env import TaskConfig


def curriculum_targets(
    partition: FuzzyPartition, task: TaskConfig | None = None
) -> list[tuple[int, tuple[float, float]]]:
    """(state, target x y) of one sweep: the learner's cell centres, in state order, except those
    the task already counts as reached (S1 of its goal partition dominant)."""
    goal = (task or TaskConfig()).goal_partition()
    sweep = []
    for state in range(partition.n_states):
        distance, angle = partition.cell_centre(state)
        if goal.dominant_state(distance, angle) != GOAL_STATE:
            sweep.append((state, (distance * np.cos(angle), distance * np.sin(angle))))
    return sweep


def random_target(
    rng: np.random.Generator, partition: FuzzyPartition, config: TaskConfig
) -> tuple[float, float]:
    """A target anywhere around the robot (at the origin, facing +x) between the goal region and D_max,
    where eq. (3)'s distance term still tells nearer from farther."""
    d_max = config.max_reward_distance * partition.robot_radius
    near = partition.robot_radius * float(np.mean(partition.distance_breakpoints[:2]))  # D1 = D2 = 0.5
    distance = rng.uniform(near, d_max)
    angle = rng.uniform(-np.pi, np.pi)
    return float(distance * np.cos(angle)), float(distance * np.sin(angle))
