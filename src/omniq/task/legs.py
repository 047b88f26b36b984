"""Scores of one target leg that count failures: success, SPL and SCT.

A leg runs from the moment a target appears until it is reached or its time limit passes. Its
score compares what the robot did with a reference measured from where the leg actually began:

- SPL (success weighted by path length; Anderson et al. 2018): S l / max(p, l), with p the path
  the chassis travelled during the leg and l = max(0, d0 - goal radius), d0 the target's distance
  when it appeared: the shortest path into the goal's distance.
- SCT (success weighted by completion time; Yokoyama et al. 2021): S t* / max(t, t*), with t the
  leg's duration and t* a lower bound on the time to reach the goal state from the leg's start:
  t* = max(t_lin, t_rot). t_lin is the time to cover l starting at v_u, the component towards the
  target of the ramped twist commanded when it appeared, accelerating at the ramp's linear limit a up
  to the top speed V (`reach_time`); t_rot the same for max(0, |theta0| - half the goal's angle set)
  with the yaw rate's component towards the target, the ramp's angular limit and the top yaw rate.

Both are in [0, 1]; a missed leg scores 0; a leg that needs neither translation nor rotation scores
S. A controller faster than the top speed (a blend whose components add up) saturates at 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def reach_time(distance: float, start_speed: float, accel: float, top_speed: float) -> float:
    """Least time to cover `distance` starting at `start_speed` (towards it; at most `top_speed`),
    accelerating at `accel` up to `top_speed`."""
    if distance <= 0.0:
        return 0.0
    v = min(start_speed, top_speed)
    ramp_distance = (top_speed * top_speed - v * v) / (2.0 * accel)
    if distance <= ramp_distance:
        return (-v + math.sqrt(v * v + 2.0 * accel * distance)) / accel
    return (top_speed - v) / accel + (distance - ramp_distance) / top_speed


@dataclass(frozen=True)
class LegStart:
    """Where a leg began: the target as the robot saw it and the ramped command of that moment."""

    distance: float  # m, d0
    angle: float  # rad, theta0 in the robot frame (counter-clockwise from ahead)
    speed_towards: float  # m/s, the commanded translation's component towards the target
    yaw_rate_towards: float  # rad/s, the commanded yaw rate's component turning towards the target


@dataclass(frozen=True)
class LegLimits:
    """What bounds how fast a leg can be done: the goal's region and the drive's limits."""

    goal_radius: float  # m
    goal_half_angle: float  # rad: half the goal's angle set
    linear_accel: float  # m/s^2
    top_speed: float  # m/s
    angular_accel: float  # rad/s^2
    top_yaw_rate: float  # rad/s

    def shortest_path(self, start: LegStart) -> float:
        """l: the distance to cover into the goal's radius."""
        return max(0.0, start.distance - self.goal_radius)

    def least_time(self, start: LegStart) -> float:
        """t*: a lower bound on the time to reach the goal state from `start`."""
        linear = reach_time(self.shortest_path(start), start.speed_towards, self.linear_accel, self.top_speed)
        turn = max(0.0, abs(start.angle) - self.goal_half_angle)
        angular = reach_time(turn, start.yaw_rate_towards, self.angular_accel, self.top_yaw_rate)
        return max(linear, angular)


def spl(success: bool, shortest: float, path: float) -> float:
    """S l / max(p, l); S where l = 0."""
    if not success:
        return 0.0
    return 1.0 if shortest <= 0.0 else shortest / max(path, shortest)


def sct(success: bool, least: float, taken: float) -> float:
    """S t* / max(t, t*); S where t* = 0."""
    if not success:
        return 0.0
    return 1.0 if least <= 0.0 else least / max(taken, least)
