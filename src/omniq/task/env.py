"""The dm_control task: reach targets shown one after another, and the environment factory.

Observation: the target's distance and angle in the robot frame (what the learners see), the
robot's pose and body twist, and the target's position. Action: a body-velocity command in
[-1, 1]^3, scaled by the robot's fixed top speeds, mapped through the IK layer to wheel speeds
and held for one control period. Reward: the paper's eq. (3) for the target being chased.

A target counts as reached when the dominant fuzzified state of the task's partition is S1
(near and ahead: with the default sets, d < 4r = `goal_radius` and |theta| < 22.5 deg), checked at every
physics frame (every `OmniPhysics.frame_substeps` steps), not only at control steps. The next
target then appears at once; a target not reached within `target_time_limit` is a failure and the next one appears
too. The episode ends (discount 0) when every target has had its turn; dm_control's time limit
truncates it otherwise.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from omniq.angles import wrap_angle
from omniq.errors import ConfigError, OmniqError
from omniq.inputs import SEED, TARGET_TIME_LIMIT, check_instance, check_model
from omniq.learning.fuzzy import FuzzyPartition
from omniq.sim.faults import Faults
from omniq.sim.lag import RAMPS, task_ramp
from omniq.sim.physics import ANGULAR_ACCEL, LINEAR_ACCEL, OmniPhysics
from omniq.task import rules
from omniq.task.legs import LegLimits, LegStart

GOAL_RADIUS = 0.6  # m: where D1 and D2 of the paper's partition cross (4 robot radii)
Polar = tuple[float, float]  # a target's (distance m, angle rad) in the robot frame
NOISE_STREAM = 0x6E6F6973  # the sensor noise's own random stream, apart from the learner's


@dataclass(frozen=True)
class TaskConfig:
    """Everything about the task that is not the learner. Units: s, m, rad."""

    control_period: float = 0.5  # s between actions (a unit action: 0.25 m or pi/8 rad)
    max_speed: float = 0.5  # m/s for a unit linear command ("the speed of the robot was fixed")
    max_yaw_rate: float = np.pi / 4  # rad/s for a unit angular command (Table IV's pi/4 per unit)
    linear_accel: float = LINEAR_ACCEL  # m/s^2: the ramp's limit on the commanded translation
    angular_accel: float = ANGULAR_ACCEL  # rad/s^2: the ramp's limit on the commanded yaw rate
    reward_distance_weight: float = 1.0  # alpha of eq. (3), per metre
    reward_angle_weight: float = 0.5  # beta of eq. (3), per radian
    max_reward_distance: float = 10.0  # D_max of eq. (3), in robot radii
    target_time_limit: float = 20.0  # s a target stays before it counts as a failure
    goal_radius: float = GOAL_RADIUS  # m: a target within it (and within pi/8 of ahead) is reached
    arena_half_size: float = 2.0  # targets must lie in [-h, h]^2 (the 4 m x 4 m arena)
    faults: Faults = field(default_factory=Faults)  # of the simulated robot (omniq.sim.faults)
    ramp: str = "bang"  # the drive's ramp model: "bang" (TwistRamp) or "lag" (omniq.sim.lag)

    def __post_init__(self) -> None:
        if isinstance(self.faults, Mapping):  # read back from JSON
            object.__setattr__(self, "faults", Faults.from_dict(self.faults))
        if self.ramp not in RAMPS:
            raise ConfigError(f"task option ramp must be one of {', '.join(RAMPS)}, got {self.ramp!r}"[:200])
        for name in (
            "control_period",
            "max_speed",
            "max_yaw_rate",
            "linear_accel",
            "angular_accel",
            "target_time_limit",
            "arena_half_size",
            "goal_radius",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"task option {name} must be a number, got {value!r}"[:200])
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"task option {name} must be positive and finite, got {value!r}")
        TARGET_TIME_LIMIT.check(
            self.target_time_limit, "task option target_time_limit"
        )  # as on the command line

    def goal_partition(self) -> FuzzyPartition:
        """The fuzzy sets whose dominant S1 is the goal: the paper's 16 states, with the distance sets
        scaled so that D1 and D2 cross at `goal_radius` (4 r = 0.6 m: the paper's sets unchanged)."""
        if self.goal_radius == GOAL_RADIUS:
            return FuzzyPartition()
        paper = FuzzyPartition()
        scale = self.goal_radius / GOAL_RADIUS
        return FuzzyPartition(
            distance_breakpoints=tuple(b * scale for b in paper.distance_breakpoints),
            max_distance=paper.max_distance * max(1.0, scale),
        )


@dataclass
class TargetOutcome:
    """What happened to one target of an episode (one leg: see `omniq.task.legs`)."""

    position: tuple[float, float]
    appeared_s: float
    reached: bool = False
    ended_s: float | None = None
    start: LegStart | None = None  # the target and the command when it appeared
    path_m: float = 0.0  # the chassis' path during the leg, summed over physics frames

    @property
    def duration_s(self) -> float | None:
        return None if self.ended_s is None else self.ended_s - self.appeared_s


def leg_limits(config: TaskConfig, partition: FuzzyPartition) -> LegLimits:
    """The goal's region (`partition`'s goal: within `config.goal_radius`, within pi / n_angle of
    ahead) and the drive's limits of `config`: what bounds a leg's time (`omniq.task.legs`)."""
    return LegLimits(
        goal_radius=config.goal_radius,
        goal_half_angle=math.pi / partition.n_angle,
        linear_accel=config.linear_accel,
        top_speed=config.max_speed,
        angular_accel=config.angular_accel,
        top_yaw_rate=config.max_yaw_rate,
    )


def eq3_reward(distance: float, angle: float, config: TaskConfig, robot_radius: float) -> float:
    """The paper's eq. (3): -alpha * min(d, Dmax) - beta * |theta|."""
    d_max = config.max_reward_distance * robot_radius
    weights = (config.reward_distance_weight, config.reward_angle_weight)
    return rules.eq3_reward(distance, angle, weights, d_max)


def _finite_array(value: object, shape: tuple[int, ...], name: str, form: str) -> np.ndarray:
    """`value` as a float array of `shape` with finite entries; ConfigError (a ValueError) naming `name`."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        array = None
    if array is None:
        raise ConfigError(f"{name} must be {form}, got {value!r}"[:200])
    if array.shape != shape:
        raise ConfigError(f"{name} must be {form}, got {array.size} in shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ConfigError(f"{name} must be finite, got {value!r}"[:200])
    return array


def checked_action(action: object) -> np.ndarray:
    """A normalised twist command (vx, vy, wz): three finite numbers, never broadcast from fewer."""
    return _finite_array(action, (3,), "action", "3 numbers (vx, vy, wz)")


def checked_targets(targets: object, where: str = "targets") -> tuple[tuple[float, float], ...]:
    """Targets (world x, y in metres): a non-empty list of pairs of finite numbers; ConfigError naming
    `where` otherwise (text is no list of pairs, though numpy would read "12" as one number)."""
    form = "a non-empty list of [x, y] pairs (metres)"
    array = None
    if not isinstance(targets, (str, bytes, Mapping)):
        try:
            array = np.asarray(targets, dtype=float)
        except (TypeError, ValueError, OverflowError):
            array = None
    if array is None or array.ndim != 2 or array.shape[1:] != (2,) or len(array) == 0:
        raise ConfigError(f"{where} must be {form}, got {targets!r}"[:200])
    if not np.all(np.isfinite(array)):
        raise ConfigError(f"{where} must be finite numbers, got {targets!r}"[:200])
    return tuple((float(x), float(y)) for x, y in array)


def checked_pose(start_pose: object) -> tuple[float, float, float]:
    """A start pose (x m, y m, yaw rad): three finite numbers."""
    return tuple(float(v) for v in _finite_array(start_pose, (3,), "start_pose", "3 numbers (x, y, yaw)"))


class TargetReaching(base.Task):
    """Reach each target of a list in turn, starting from rest at a given pose."""

    def __init__(
        self,
        targets: Sequence[Sequence[float]],
        config: TaskConfig | None = None,
        partition: FuzzyPartition | None = None,
        start_pose: Sequence[float] = (0.0, 0.0, 0.0),
        random: np.random.RandomState | int | None = None,
        noise_seed: int = 0,
    ) -> None:
        super().__init__(random=random)
        self._noise = np.random.default_rng([noise_seed, NOISE_STREAM])  # draws only with sensor noise
        self.config = config or TaskConfig()
        self.partition = partition or self.config.goal_partition()
        self.start_pose = checked_pose(start_pose)
        self.set_targets(targets)
        self.outcomes: list[TargetOutcome] = []
        self.events: list[tuple[float, str]] = []
        self._reward = 0.0
        self._reach_key: tuple[int, int] = (-1, -1)  # (frames, target) `_reach` was computed for
        self._reach: list[bool] = []
        self._steps_key, self._steps = -1, []  # frames `_steps` (path per frame) were computed for
        self.last_xy = np.zeros(2)  # the chassis at the latest frame seen (`rules.path_steps` starts there)

    # -- configuration -----------------------------------------------------------------------
    def set_targets(
        self, targets: Sequence[Sequence[float]], start_pose: Sequence[float] | None = None
    ) -> None:
        """The targets of the next episode (world x, y in metres), checked against the arena."""
        array = np.array(checked_targets(targets), dtype=float)
        h = self.config.arena_half_size
        outside = np.flatnonzero(np.any(np.abs(array) > h, axis=1))
        if len(outside):
            x, y = array[outside[0]]
            raise OmniqError(f"target {outside[0] + 1} at ({x:g}, {y:g}) is outside the {2 * h:g} m arena")
        self.targets = array
        if start_pose is not None:
            self.start_pose = checked_pose(start_pose)

    # -- dm_control Task interface ------------------------------------------------------------
    def action_spec(self, physics: OmniPhysics) -> specs.BoundedArray:
        return specs.BoundedArray((3,), np.float64, -1.0, 1.0, name="twist_vx_vy_wz")

    def initialize_episode(self, physics: OmniPhysics) -> None:
        physics.place_robot(*self.start_pose)
        self.last_xy = physics.base_pose()[:2]
        if self._watch_targets not in physics.frame_observers:
            physics.frame_observers.append(self._watch_targets)
        self.outcomes = []
        self.events = [(physics.data.time, "episode start")]
        self._show_target(physics, 0)
        self._reward = self._current_reward(physics)
        super().initialize_episode(physics)

    def before_step(self, action: np.ndarray, physics: OmniPhysics) -> None:
        c = self.config
        physics.command_twist(rules.drive_commands(checked_action(action), c.max_speed, c.max_yaw_rate))

    def after_step(self, physics: OmniPhysics, polar: Polar | None = None) -> None:
        """The step's reward, at the target's true (distance, angle) (`polar`, if known)."""
        self._reward = self._current_reward(physics, polar)

    def _watch_targets(self, physics: OmniPhysics) -> None:
        """Frame observer: a target is reached (or missed) at physics-frame resolution, not only at
        control steps, and the next one appears at once."""
        if self.finished:
            return
        current = self.outcomes[-1]
        current.path_m += self._path_step(physics)
        if self._may_reach(physics) and rules.goal_reached(self.partition, *physics.target_polar()):
            self.end_target(physics, reached=True)
        elif rules.time_up(physics.data.time, current.appeared_s, self.config.target_time_limit):
            self.end_target(physics, reached=False)

    def end_target(self, physics: OmniPhysics, reached: bool) -> None:
        """The current target ends now (`physics` at the frame where it does), reached or missed;
        the next one appears at once."""
        now = physics.data.time
        current = self.outcomes[-1]
        current.reached, current.ended_s = reached, now
        if reached:
            self.events.append((now, f"target {len(self.outcomes)} reached after {current.duration_s:.2f} s"))
        else:
            self.events.append((now, f"target {len(self.outcomes)} missed (time limit)"))
        self._show_target(physics, len(self.outcomes))

    def _may_reach(self, physics: OmniPhysics) -> bool:
        """Whether the goal state can be dominant at this frame: false where the target lies beyond
        the goal's support (`FuzzyPartition.support`, with a margin far above rounding), looked up
        from one vectorised pass over the step's frames per target; the scalar test decides the rest."""
        key = (physics.frames.number, len(self.outcomes))
        if key != self._reach_key:
            self._reach = rules.may_reach(*physics.frames_target_polar(), self.partition).tolist()
            self._reach_key = key
        return self._reach[physics.frame_index]

    def _path_step(self, physics: OmniPhysics) -> float:
        """How far the chassis moved (x, y) from the previous frame to this one, from one vectorised
        pass over the step's frames."""
        frames = physics.frames
        if frames.number != self._steps_key:
            start = physics.structure.base_qposadr
            xy = frames.qpos[:, start : start + 2]
            self._steps = rules.path_steps(self.last_xy, xy).tolist()
            self.last_xy, self._steps_key = xy[-1].copy(), frames.number
        return self._steps[physics.frame_index]

    def get_observation(self, physics: OmniPhysics) -> collections.OrderedDict:
        distance, angle = self.observed_polar(physics)
        obs = collections.OrderedDict()
        obs["target_distance"] = np.array([distance])
        obs["target_angle"] = np.array([angle])
        obs["base_pose"] = physics.base_pose()
        obs["base_twist"] = physics.base_twist()
        obs["target_position"] = physics.target_xy()
        return obs

    def get_reward(self, physics: OmniPhysics) -> float:
        return self._reward

    def get_termination(self, physics: OmniPhysics) -> float | None:
        return 0.0 if self.finished else None

    # -- helpers -------------------------------------------------------------------------------
    def observed_polar(self, physics: OmniPhysics, polar: Polar | None = None) -> Polar:
        """The target's (distance, angle) as the agent sees it: the true one (`polar`, if known) plus
        the faults' sensor noise (Gaussian, from the task's seeded stream; the distance kept >= 0, the
        angle wrapped)."""
        distance, angle = polar or physics.target_polar()
        faults = self.config.faults
        if faults.sensor_noise_m > 0:
            distance = max(0.0, distance + float(self._noise.normal(0.0, faults.sensor_noise_m)))
        if faults.sensor_noise_deg > 0:
            angle = wrap_angle(angle + float(self._noise.normal(0.0, np.radians(faults.sensor_noise_deg))))
        return distance, angle

    @property
    def finished(self) -> bool:
        """Every target has been reached or missed."""
        return len(self.outcomes) == len(self.targets) and self.outcomes[-1].ended_s is not None

    def goal_reached(self) -> bool:
        """Whether the most recent target ended reached."""
        return bool(self.outcomes) and self.outcomes[-1].reached

    def _current_reward(self, physics: OmniPhysics, polar: Polar | None = None) -> float:
        distance, angle = polar or physics.target_polar()
        return eq3_reward(distance, angle, self.config, self.partition.robot_radius)

    def _show_target(self, physics: OmniPhysics, index: int) -> None:
        if index >= len(self.targets):
            return  # the last target stays where it was
        x, y = self.targets[index]
        physics.set_target_xy(np.array([x, y]))
        distance, angle = physics.target_polar()
        vx, vy, wz = physics.frame_twist  # the ramped command at this frame
        start = LegStart(
            distance,
            angle,
            vx * math.cos(angle) + vy * math.sin(angle),
            math.copysign(wz, angle) if angle else 0.0,
        )
        self.outcomes.append(TargetOutcome((float(x), float(y)), physics.data.time, start=start))
        self.events.append((physics.data.time, f"target {index + 1} at ({x:.3f}, {y:.3f})"))


def make_env(
    *,
    targets: Sequence[Sequence[float]] = ((1.0, 0.0),),
    task: TaskConfig | None = None,
    partition: FuzzyPartition | None = None,
    start_pose: Sequence[float] = (0.0, 0.0, 0.0),
    model: str | None = None,
    time_limit: float | None = None,
    noise_seed: int = 0,
) -> control.Environment:
    """A dm_control environment of the omniwheel robot reaching `targets` (world x, y in metres).

    `task` holds the task's settings, `partition` the fuzzy sets whose dominant S1 is the goal,
    `model` the MJCF (default: the shipped robot), `time_limit` the whole episode's limit
    (default: every target's time limit plus one control period), `noise_seed` the seed of the sensor
    noise of `task.faults`; the model-changing faults of `task.faults` are compiled into the physics.
    """
    check_env_arguments(task, partition, model, noise_seed)
    checked_targets(targets)
    if time_limit is not None and (
        isinstance(time_limit, bool)
        or not isinstance(time_limit, (int, float))
        or not 0 < time_limit < math.inf
    ):
        raise ConfigError(
            f"time_limit must be a positive finite number of seconds (or None), got {time_limit!r}"
        )
    task = task or TaskConfig()
    physics = OmniPhysics.load(model, faults=task.faults)
    check_task(task, physics)
    physics.ramp = task_ramp(task)
    goal = partition or task.goal_partition()
    reaching = TargetReaching(targets, task, goal, start_pose, noise_seed=noise_seed)
    limit = time_limit or task.target_time_limit * len(reaching.targets) + task.control_period
    return control.Environment(physics, reaching, time_limit=limit, control_timestep=task.control_period)


def check_env_arguments(task: object, partition: object, model: object, noise_seed: object) -> None:
    """TypeError or ConfigError, naming the argument and what it accepts, for a `make_env` argument
    of the wrong kind (checked where it enters, not deep inside the simulator)."""
    if task is not None:
        check_instance(task, TaskConfig, "task", "a TaskConfig or None")
    if partition is not None:
        check_instance(partition, FuzzyPartition, "partition", "a FuzzyPartition or None")
    check_model(model)
    SEED.check(noise_seed, "noise_seed")


def check_task(task: TaskConfig, physics: OmniPhysics) -> None:
    """OmniqError for a task that `physics` (loaded with `task.faults`) cannot run: a control period
    that is not a whole number of physics steps, a ramp or goal the simulator refuses."""
    steps = round(task.control_period / physics.model.opt.timestep)
    if abs(steps * physics.model.opt.timestep - task.control_period) > 1e-9:
        raise OmniqError("the control period must be a whole number of physics steps")
    task_ramp(task)
    task.goal_partition()
