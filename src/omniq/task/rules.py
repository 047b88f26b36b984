"""The task's rules, each one named function over arrays of frames (a leading world axis broadcasts).

These are the specification of what the task checks at every physics frame, shared by the dm_control
task (`omniq.task.env.TargetReaching`, one frame at a time) and the batched episodes
(`omniq.task.batch_episodes`, a world's frames of one control period at once):

- `path_steps`: how far the chassis moved from frame to frame (a leg's path length sums them);
- `may_reach`: where the goal state could be dominant at all (a cheap vectorised rule-out);
- `goal_reached`: the goal check proper, a target counts as reached when the dominant state is S1;
- `time_up`: a target's time limit, checked at frames;
- `eq3_reward`: the paper's eq. (3), the reward of a control step;
- `drive_commands`: the twist commands of normalised actions (clipped, scaled by the top speeds).

All arithmetic is elementwise or along the frame axis (in order), so a world's values do not depend
on how many frames or worlds are computed beside it.
"""

from __future__ import annotations

import numpy as np

from omniq.learning.fuzzy import GOAL_STATE, FuzzyPartition

TIME_EPSILON = 1e-9  # s: a target's time is up this close to its limit (the frame clock's rounding)
REACH_MARGIN = 1e-9  # m and rad beyond the goal's support still looked at by `goal_reached`


def path_steps(last_xy: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(frames,) distance the chassis moved to each frame of `xy` (frames, 2) from the one before,
    the first from `last_xy` (the previous period's last frame)."""
    moves = np.diff(np.vstack([last_xy, xy]), axis=0)
    return np.hypot(moves[:, 0], moves[:, 1])


def frames_polar(
    xy: np.ndarray, quat: np.ndarray, target: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """(distance, angle) of `target` in the robot frame at each frame, from the chassis' (x, y) (frames,
    2) and quaternion (frames, 4: w, x, y, z): numpy's arithmetic on the rows, equal to the scalar
    `OmniPhysics.target_polar` to rounding (what `may_reach` needs, never what decides)."""
    w, qx, qy, qz = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    yaw = np.arctan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    dx, dy = target[0] - xy[:, 0], target[1] - xy[:, 1]
    angle = (np.arctan2(dy, dx) - yaw + np.pi) % (2.0 * np.pi) - np.pi
    return np.hypot(dx, dy), angle


def may_reach(distance: np.ndarray, angle: np.ndarray, partition: FuzzyPartition) -> np.ndarray:
    """Whether the goal state can be dominant at each frame: false where the target lies beyond the
    goal's support (`FuzzyPartition.support`, with `REACH_MARGIN`); `goal_reached` decides the rest."""
    far, wide = partition.support(GOAL_STATE)
    return (distance <= far + REACH_MARGIN) & (np.abs(angle) <= wide + REACH_MARGIN)


def goal_reached(partition: FuzzyPartition, distance: float, angle: float) -> bool:
    """The goal check: the target at (distance, angle) in the robot frame is reached when the
    dominant fuzzified state of `partition` is the goal S1 (near and ahead)."""
    return partition.dominant_state(distance, angle) == GOAL_STATE


def time_up(now: np.ndarray | float, appeared: float, limit: float) -> np.ndarray | bool:
    """Whether a target shown at `appeared` has had its `limit` seconds at time(s) `now`."""
    return now - appeared >= limit - TIME_EPSILON


def eq3_reward(distance: float, angle: float, weights: tuple[float, float], d_max: float) -> float:
    """The paper's eq. (3): -alpha * min(d, D_max) - beta * |theta|, `weights` = (alpha, beta)."""
    alpha, beta = weights
    return -alpha * min(distance, d_max) - beta * abs(angle)


def drive_commands(actions: np.ndarray, max_speed: float, max_yaw_rate: float) -> np.ndarray:
    """The twist commands (m/s, m/s, rad/s) of normalised actions (..., 3): each clipped to [-1, 1]
    and scaled by the top speeds, elementwise (a batch's rows are each world's own)."""
    return np.clip(actions, -1.0, 1.0) * np.array([max_speed, max_speed, max_yaw_rate])
