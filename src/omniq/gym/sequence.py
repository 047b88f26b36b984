"""Target sets as one episode: ``omniq/TargetSequence-v1`` (honest rewards, for evaluation) and the
deprecated ``omniq/TargetReaching-v0``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from omniq.angles import wrap_angle
from omniq.gym.base import OmniqEnv
from omniq.task.env import eq3_reward


class TargetReachingEnv(OmniqEnv):
    """``omniq/TargetReaching-v0`` (deprecated: use ``omniq/TargetReaching-v1``): a whole target set
    as one episode, the next target shown inside the step that reaches one, and that step's reward
    computed on the new target, so reaching an intermediate target is punished. Kept as it was for a
    deprecation period. ``reset(options={"targets": ..., "start_pose": ...})`` sets the targets (and
    start pose) of this and later episodes."""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = self._options(options, ("targets", "start_pose"))
        if "targets" in options or "start_pose" in options:
            self.task.set_targets(options.get("targets", self.task.targets), options.get("start_pose"))
        return self._start()


def _polar(pose: np.ndarray, target: tuple[float, float]) -> tuple[float, float]:
    """(distance, angle) of world point `target` from the chassis at `pose` (x, y, yaw), as the
    physics' `target_polar` computes it for the target on show."""
    x, y, yaw = (float(v) for v in pose)
    dx, dy = target[0] - x, target[1] - y
    return math.hypot(dx, dy), wrap_angle(math.atan2(dy, dx) - yaw)


class TargetSequenceEnv(OmniqEnv):
    """``omniq/TargetSequence-v1``: a target set as one episode, for evaluating a policy on sets.

    The targets are shown one after another as in the study's test protocol (each until reached or
    missed after ``target_time_limit``). Each step's reward is eq. (3) on the target that was chased
    during that step, and the step that reaches a target reports ``info["target_reached"] = True``
    (the next target is then on show in the observation). A learner should treat that step as
    terminal (no bootstrapping through it), as omniq's learners treat a reached target; or train on
    ``omniq/TargetReaching-v1``, one target per episode. ``terminated``/``truncated`` are those of the
    whole set (v0's). ``reset(options={"targets": ..., "start_pose": ...})`` sets them for that reset
    only; the default is the constructor's ``targets`` and ``start_pose``.
    """

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        super().__init__(render_mode, **options)
        self._targets, self._pose = self.task.targets.copy(), self.task.start_pose

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = self._options(options, ("targets", "start_pose"))
        self.task.set_targets(options.get("targets", self._targets), options.get("start_pose", self._pose))
        obs, info = self._start()
        return obs, {**info, "target_reached": False}

    def begin_step(self) -> tuple[int, tuple[float, float], bool]:
        """The number of targets shown, the one chased and whether it was reached, before the step."""
        super().begin_step()
        shown = len(self.task.outcomes)
        return shown, self.task.targets[shown - 1].tolist(), self.task.outcomes[-1].reached

    def end_step(self, timestep, before):
        shown, chased, reached_before = before
        obs, reward, terminated, truncated, info = super().end_step(timestep, before)
        reached = self.task.outcomes[shown - 1].reached and not reached_before
        if len(self.task.outcomes) > shown:  # the next target appeared during the step: score the chased one
            distance, angle = _polar(self.physics.base_pose(), chased)
            reward = eq3_reward(distance, angle, self.task.config, self.task.partition.robot_radius)
        return obs, float(reward), terminated, truncated, {**info, "target_reached": reached}
