"""The smooth actuator: a first-order lag on the commanded body twist, `--ramp lag` (the default,
`--ramp bang`, is `omniq.sim.kinematics.TwistRamp`: bang-bang at the acceleration limits).

The lag moves the current twist towards the command by the fraction 1 - exp(-dt / tau) every ramp
period, translation (vx, vy) with `linear_tau` and the yaw rate with `angular_tau`, so a change of
command, however small, is followed smoothly instead of at full acceleration. Once what is left of
the change is below `SNAP` it lands on the command exactly, so `settled` becomes true (the drive's
planner relies on it).

The rule for the time constants (`lag_for`): a unit step (one unit action: `unit_speed` m/s, or
`unit_yaw_rate` rad/s) settles, to within 2 % (4 tau), in the time the bang-bang ramp takes for it:
tau = unit / (4 accel). At the study's defaults (0.5 m/s at 0.5 m/s^2, pi/4 rad/s at 3 rad/s^2):
tau 0.25 s for translation and 0.065 s for the yaw rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from omniq.errors import ConfigError
from omniq.sim.kinematics import Twist, TwistRamp, as_twist

RAMPS = ("bang", "lag")  # TaskConfig.ramp, --ramp
SETTLING_TAUS = 4.0  # a first-order lag is within 2 % of a step after 4 time constants
SNAP = 1e-6  # m/s or rad/s: closer than this to the command, the lag lands on it (13.1 tau after a unit step)


@dataclass
class TwistLag:
    """First-order lag on the commanded body twist (the interface of `TwistRamp`)."""

    linear_tau: float  # s, on vx and vy
    angular_tau: float  # s, on wz

    def __post_init__(self) -> None:
        if not (self.linear_tau > 0 and self.angular_tau > 0):
            raise ConfigError("the lag's time constants must be positive")
        self._current: Twist = (0.0, 0.0, 0.0)

    @property
    def current(self) -> np.ndarray:
        """The lagged twist now (a copy)."""
        return np.array(self._current)

    @property
    def current_floats(self) -> Twist:
        """The lagged twist now, as Python floats."""
        return self._current

    def reset(self) -> None:
        """Back to rest."""
        self._current = (0.0, 0.0, 0.0)

    def advance(self, target: np.ndarray, dt: float) -> np.ndarray:
        """Move the current twist towards `target` over `dt` seconds and return it."""
        return np.array(self.advance_floats(as_twist(target), dt))

    def advance_floats(self, target: Twist, dt: float) -> Twist:
        """`advance` on Python floats."""
        (t0, t1, t2), (c0, c1, c2) = target, self._current
        linear = -math.expm1(-dt / self.linear_tau)
        angular = -math.expm1(-dt / self.angular_tau)
        c0, c1, c2 = c0 + linear * (t0 - c0), c1 + linear * (t1 - c1), c2 + angular * (t2 - c2)
        if math.hypot(t0 - c0, t1 - c1) < SNAP and abs(t2 - c2) < SNAP:
            c0, c1, c2 = t0, t1, t2
        self._current = (c0, c1, c2)
        return self._current

    def settled(self, target: np.ndarray | Twist) -> bool:
        """Whether the current twist equals `target`."""
        return self._current == (target if type(target) is tuple else as_twist(target))


def lag_for(linear_accel: float, angular_accel: float, unit_speed: float, unit_yaw_rate: float) -> TwistLag:
    """The lag whose unit steps settle (4 tau) in the bang-bang ramp's time: tau = unit / (4 accel)."""
    if min(linear_accel, angular_accel, unit_speed, unit_yaw_rate) <= 0:
        raise ConfigError("the lag needs positive accelerations and unit speeds")
    return TwistLag(
        unit_speed / (SETTLING_TAUS * linear_accel), unit_yaw_rate / (SETTLING_TAUS * angular_accel)
    )


def make_ramp(
    kind: str, linear_accel: float, angular_accel: float, unit_speed: float, unit_yaw_rate: float
) -> TwistRamp | TwistLag:
    """The drive's ramp model: "bang" (`TwistRamp`, today's) or "lag" (`lag_for`); ConfigError otherwise."""
    if kind == "bang":
        return TwistRamp(linear_accel, angular_accel)
    if kind == "lag":
        return lag_for(linear_accel, angular_accel, unit_speed, unit_yaw_rate)
    raise ConfigError(f"the ramp must be one of {', '.join(RAMPS)}, got {kind!r}")


class DriveSettings(Protocol):
    """What a ramp is made from (`omniq.task.env.TaskConfig` has it)."""

    ramp: str
    linear_accel: float
    angular_accel: float
    max_speed: float  # a unit linear action, m/s
    max_yaw_rate: float  # a unit angular action, rad/s


def task_ramp(task: DriveSettings) -> TwistRamp | TwistLag:
    """The ramp model of a task (`make_ramp`: the lag's unit steps are the task's unit actions)."""
    return make_ramp(task.ramp, task.linear_accel, task.angular_accel, task.max_speed, task.max_yaw_rate)
