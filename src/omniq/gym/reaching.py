"""``omniq/TargetReaching-v1``: one target per episode, the MDP omniq's learners solve."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from omniq.errors import ConfigError
from omniq.gym.base import OmniqEnv
from omniq.learning.fuzzy import FuzzyPartition
from omniq.task.curriculum import random_target
from omniq.task.env import TaskConfig, checked_pose

Pose = tuple[float, float, float]
# (the env's np_random, the episode's start pose) -> the target's world (x, y), in the arena
TargetDistribution = Callable[[np.random.Generator, Pose], Sequence[float]]
_MAX_REDRAWS = 1000  # draws of one target that may fall outside the arena before it is refused


@dataclass(frozen=True)
class RandomTarget:
    """The study's random-target episodes (`omniq.task.curriculum.random_target`): a target around the
    robot, uniform in distance between the goal's reach and eq. (3)'s D_max (0.5-1.5 m with the
    paper's partition) and uniform in bearing, drawn with the same two numbers in the same order, so
    from the origin facing +x the very targets of the training's continuation for the same stream.
    From another start pose the target is placed around that pose (rotated with its yaw), and drawn
    again while it lies outside the arena."""

    partition: FuzzyPartition
    task: TaskConfig

    def __call__(self, rng: np.random.Generator, start_pose: Pose) -> tuple[float, float]:
        x0, y0, yaw = start_pose
        h = self.task.arena_half_size
        for _ in range(_MAX_REDRAWS):
            dx, dy = random_target(rng, self.partition, self.task)
            if (x0, y0, yaw) == (0.0, 0.0, 0.0):
                x, y = dx, dy  # as the training draws them, to the bit
            else:
                c, s = math.cos(yaw), math.sin(yaw)
                x, y = x0 + c * dx - s * dy, y0 + s * dx + c * dy
            if abs(x) <= h and abs(y) <= h:
                return x, y
        raise ConfigError(
            f"no random target around the start pose {start_pose} lies in the {2 * h:g} m arena"
        )


def _target(value: object, name: str) -> tuple[float, float]:
    """`value` as a target (x, y): two finite numbers; ConfigError naming `name` (the arena is the task's check)."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        array = np.zeros(0)
    if array.shape != (2,) or not np.all(np.isfinite(array)):
        raise ConfigError(f"{name} must be 2 finite numbers (x, y) in metres, got {value!r}"[:200])
    return float(array[0]), float(array[1])


class OneTargetEnv(OmniqEnv):
    """``omniq/TargetReaching-v1``: reach one target from rest; see `omniq.gym`'s docstring.

    Each reset places the robot at rest at ``start_pose`` and draws the target with
    `target_distribution` (default `RandomTarget`, the study's random-target episodes) from the env's
    ``np_random``; ``reset(options={"target": (x, y), "start_pose": (x, y, yaw)})`` sets them for that
    reset only. Takes `make_env`'s keywords except ``targets``, and the render keywords."""

    excluded_options = frozenset({"targets"})

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        target_distribution: TargetDistribution | None = None,
        **options: Any,
    ) -> None:
        if target_distribution is not None and not callable(target_distribution):
            raise TypeError(
                "target_distribution must be a callable (np_random, start_pose) -> (x, y), "
                f"got {target_distribution!r}"[:200]
            )
        super().__init__(render_mode, **options)
        self._pose = self.task.start_pose
        self.target_distribution = target_distribution or RandomTarget(self.task.partition, self.task.config)

    def _excluded_hint(self, unknown: set[str]) -> str:
        if "targets" not in unknown:
            return ""
        return (
            " (v1 has one target per episode: reset(options={'target': (x, y)}) or target_distribution=; "
            "a set as one episode is omniq/TargetSequence-v1)"
        )

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = self._options(options, ("target", "start_pose"))
        pose = checked_pose(options.get("start_pose", self._pose))
        if "target" in options:
            target = _target(options["target"], "reset's target")
        else:
            target = _target(self.target_distribution(self.np_random, pose), "target_distribution's target")
        self.task.set_targets([target], pose)
        obs, info = self._start()
        return obs, {**info, "target_reached": False}

    def end_step(self, timestep, before):
        obs, reward, terminated, truncated, info = super().end_step(timestep, before)
        return obs, reward, terminated, truncated, {**info, "target_reached": terminated}
