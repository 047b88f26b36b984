"""The inverse-kinematics layer: body twist (vx, vy, wz) -> wheel angular speeds.

The wheel geometry (positions, axle directions, radius, speed limits) is read from the MJCF. The
map is computed with mink: the chassis is asked to follow the twist with a `FrameTask` while every
wheel and roller joint is frozen, and each wheel's speed is the velocity of its centre, from
MuJoCo's Jacobian, projected on the wheel's rolling direction and divided by its radius. For a
kiwi drive on flat ground that map is linear and does not depend on the pose, so
`WheelIK.matrix` is derived once (three QP solves, one per unit twist) and applied in the
control loop as a 3x3 product; `WheelIK.solve` runs the full QP for any twist and is what the
matrix is checked against.

Two limits keep the commanded motion physical:
- `WheelIK.saturate` scales a twist down uniformly, keeping its direction, so that no wheel
  exceeds its speed limit (clipping wheel speeds one by one would change the direction);
- `TwistRamp` limits the linear and angular acceleration of the commanded twist, which keeps
  the chassis from tipping when the command changes abruptly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from omniq.errors import ConfigError, OmniqError
from omniq.sim.structure import BASE_BODY, WHEEL_ACTUATORS, RobotStructure

Twist = tuple[float, float, float]  # (vx m/s, vy m/s, wz rad/s) as Python floats

ROLLING_RADIUS = "rolling_radius"  # optional <numeric> in the MJCF: calibrated rolling radius


@dataclass(frozen=True)
class WheelGeometry:
    """Where the wheels are, read from the model, in the chassis frame."""

    names: tuple[str, ...]
    positions: np.ndarray  # (n, 3) wheel centres in the chassis frame, m
    axles: np.ndarray  # (n, 3) unit hinge axes in the chassis frame
    radii: np.ndarray  # (n,) rolling radius, m (calibrated value if the model has one)
    speed_limits: np.ndarray  # (n,) largest wheel speed the actuator accepts, rad/s
    joint_dofs: np.ndarray  # (n,) dof index of each wheel hinge
    actuator_ids: np.ndarray  # (n,) actuator index of each wheel

    @property
    def rolling_directions(self) -> np.ndarray:
        """(n, 3) direction in which the chassis moves when the wheel turns forward (axle x z)."""
        d = np.cross(self.axles, np.array([0.0, 0.0, 1.0]))
        return d / np.linalg.norm(d, axis=1, keepdims=True)


def _subtree_bodies(model: mujoco.MjModel, root: int) -> list[int]:
    return [b for b in range(model.nbody) if _is_descendant(model, b, root)]


def _is_descendant(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return root == 0


def colliding_geoms(model: mujoco.MjModel) -> set[int]:
    """The geoms that can make contact: with a contype or conaffinity bit, or in an explicit `<pair>`."""
    flagged = np.flatnonzero((model.geom_contype != 0) | (model.geom_conaffinity != 0))
    return {*flagged.tolist(), *model.pair_geom1.tolist(), *model.pair_geom2.tolist()}


def _rolling_radius(model: mujoco.MjModel, data: mujoco.MjData, wheel_body: int) -> float:
    """Largest distance from the axle reached by a colliding geom of the wheel (rollers)."""
    centre = data.xpos[wheel_body]
    axle = data.xmat[wheel_body].reshape(3, 3)[:, 2]
    colliding = colliding_geoms(model)
    radius = 0.0
    for body in _subtree_bodies(model, wheel_body):
        for geom in range(model.body_geomadr[body], model.body_geomadr[body] + model.body_geomnum[body]):
            if geom not in colliding:
                continue
            if model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_SPHERE:
                raise OmniqError(f"wheel geom {geom} is not a sphere roller; rolling radius unknown")
            offset = data.geom_xpos[geom] - centre
            radial = offset - np.dot(offset, axle) * axle
            radius = max(radius, float(np.linalg.norm(radial)) + float(model.geom_size[geom, 0]))
    if radius == 0.0:
        raise OmniqError(f"wheel body '{model.body(wheel_body).name}' has no colliding rollers")
    return radius


def _effective_rolling_radius(model: mujoco.MjModel) -> float | None:
    """The model's calibrated `rolling_radius` custom numeric, if it has one."""
    try:
        return float(model.numeric(ROLLING_RADIUS).data[0])
    except KeyError:
        return None


def wheel_geometry(model: mujoco.MjModel, actuators: tuple[str, ...] = WHEEL_ACTUATORS) -> WheelGeometry:
    """Read the wheel layout from the model (at qpos0); OmniqError if the wheels are missing."""
    structure = RobotStructure.read(model, need_target=False, actuators=actuators)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    base_pos = data.xpos[structure.base_body]
    base_rot = data.xmat[structure.base_body].reshape(3, 3)
    rolling_radius = _effective_rolling_radius(model)
    positions, axles, radii, limits = [], [], [], []
    for wheel in structure.wheels:
        positions.append(base_rot.T @ (data.xanchor[wheel.joint] - base_pos))
        axles.append(base_rot.T @ data.xaxis[wheel.joint])
        radii.append(rolling_radius if rolling_radius else _rolling_radius(model, data, wheel.body))
        low, high = model.actuator_ctrlrange[wheel.actuator]
        limits.append(min(abs(low), abs(high)) if model.actuator_ctrllimited[wheel.actuator] else np.inf)
    return WheelGeometry(
        names=tuple(actuators),
        positions=np.array(positions),
        axles=np.array(axles),
        radii=np.array(radii),
        speed_limits=np.array(limits, dtype=float),
        joint_dofs=np.array([wheel.dofadr for wheel in structure.wheels]),
        actuator_ids=np.array([wheel.actuator for wheel in structure.wheels]),
    )


class WheelIK:
    """Body twist (vx, vy, wz; m/s, m/s, rad/s in the chassis frame) -> wheel speeds (rad/s)."""

    def __init__(self, model: mujoco.MjModel, actuators: tuple[str, ...] = WHEEL_ACTUATORS) -> None:
        self.geometry = wheel_geometry(model, actuators)
        self._model = model
        self._configuration = mink.Configuration(model)
        self._base_task = mink.FrameTask(BASE_BODY, "body", position_cost=1.0, orientation_cost=1.0)
        free_dofs = self._free_joint_dofs(model)
        frozen = [dof for dof in range(model.nv) if dof not in free_dofs]
        self._freeze = mink.DofFreezingTask(model, dof_indices=frozen)
        self._wheel_bodies = [int(model.jnt_bodyid[model.dof_jntid[d]]) for d in self.geometry.joint_dofs]
        self.matrix = np.column_stack([self.solve(unit) for unit in np.eye(3)])

    @staticmethod
    def _free_joint_dofs(model: mujoco.MjModel) -> set[int]:
        start = RobotStructure.read(model, need_target=False).base_dofadr
        return set(range(start, start + 6))

    def solve(self, twist: np.ndarray, dt: float = 0.01) -> np.ndarray:
        """Wheel speeds for `twist` from one mink QP at the model's reference pose."""
        vx, vy, wz = np.asarray(twist, dtype=float)
        configuration = self._configuration
        configuration.update(self._model.qpos0)
        now = configuration.get_transform_frame_to_world(BASE_BODY, "body")
        step = mink.SE3.exp(np.array([vx, vy, 0.0, 0.0, 0.0, wz]) * dt)
        self._base_task.set_target(now @ step)
        velocity = mink.solve_ik(
            configuration, [self._base_task], dt, "daqp", damping=1e-10, constraints=[self._freeze]
        )
        return self._wheel_speeds_from_velocity(configuration, velocity)

    def _wheel_speeds_from_velocity(
        self, configuration: mink.Configuration, velocity: np.ndarray
    ) -> np.ndarray:
        model, data = configuration.model, configuration.data
        base = model.body(BASE_BODY).id
        base_rot = data.xmat[base].reshape(3, 3)
        jacobian = np.zeros((3, model.nv))
        speeds = np.empty(len(self._wheel_bodies))
        for i, body in enumerate(self._wheel_bodies):
            mujoco.mj_jacBody(model, data, jacobian, None, body)
            centre_velocity = base_rot.T @ (jacobian @ velocity)
            speeds[i] = centre_velocity @ self.geometry.rolling_directions[i] / self.geometry.radii[i]
        return speeds

    def wheel_speeds(self, twist: np.ndarray | Twist) -> np.ndarray:
        """Wheel speeds for `twist` (the precomputed linear map), without saturation."""
        return self.matrix @ np.asarray(twist, dtype=float)

    def saturate(self, twist: np.ndarray) -> np.ndarray:
        """`twist` scaled down uniformly so that no wheel exceeds its speed limit."""
        twist = np.asarray(twist, dtype=float)
        ratio = np.max(np.abs(self.wheel_speeds(twist)) / self.geometry.speed_limits)
        return twist / ratio if ratio > 1.0 else twist


@dataclass
class TwistRamp:
    """Acceleration limit on the commanded body twist (direction of the change is kept)."""

    linear_accel: float = 0.5  # m/s^2, on the norm of (vx, vy)
    angular_accel: float = 3.0  # rad/s^2, on wz

    def __post_init__(self) -> None:
        if self.linear_accel <= 0 or self.angular_accel <= 0:
            raise ConfigError("acceleration limits must be positive")
        self._current: Twist = (0.0, 0.0, 0.0)

    @property
    def current(self) -> np.ndarray:
        """The ramped twist now (a copy)."""
        return np.array(self._current)

    def reset(self) -> None:
        """Back to rest."""
        self._current = (0.0, 0.0, 0.0)

    def advance(self, target: np.ndarray, dt: float) -> np.ndarray:
        """Move the current twist towards `target` over `dt` seconds and return it."""
        return np.array(self.advance_floats(as_twist(target), dt))

    def advance_floats(self, target: Twist, dt: float) -> Twist:
        """`advance` on Python floats: the same IEEE operations as numpy's on these 3-vectors, without
        the array overhead (the control loop's form)."""
        (t0, t1, t2), (c0, c1, c2) = target, self._current
        d0, d1, d2 = t0 - c0, t1 - c1, t2 - c2
        linear = float(np.hypot(d0, d1))
        angular = abs(d2)
        scale = 1.0
        if linear > self.linear_accel * dt:
            scale = min(scale, self.linear_accel * dt / linear)
        if angular > self.angular_accel * dt:
            scale = min(scale, self.angular_accel * dt / angular)
        self._current = (c0 + scale * d0, c1 + scale * d1, c2 + scale * d2)
        return self._current

    def settled(self, target: np.ndarray | Twist) -> bool:
        """Whether the current twist equals `target` (element by element, as `np.array_equal`)."""
        return self._current == (target if type(target) is tuple else as_twist(target))

    @property
    def current_floats(self) -> Twist:
        """The ramped twist now, as Python floats."""
        return self._current

    @current_floats.setter
    def current_floats(self, twist: Twist) -> None:
        """Where a planner that walked this ramp's arithmetic elsewhere left it (`omniq.sim.planning`)."""
        self._current = twist


def saturate_rows(twists: np.ndarray, speeds: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """`WheelIK.saturate` of each row of `twists` (K, 3), given the row's wheel speeds `speeds` (K, n:
    each its own `wheel_speeds` product) and its wheels' speed limits (K, n): a row whose fastest wheel
    exceeds its limit is divided by that ratio, the others are as they are. Elementwise, and the ratio
    is the max along each row's own wheels (exact): each row's floats are those `saturate` gives."""
    ratio = (np.abs(speeds) / limits).max(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ratio > 1.0, twists / ratio, twists)


def as_twist(twist: np.ndarray | Sequence[float]) -> Twist:
    """A twist as a tuple of three Python floats."""
    vx, vy, wz = np.asarray(twist, dtype=float).tolist()
    return vx, vy, wz
