"""The simulated robot: loading the MJCF, named accessors, and twist-driven stepping.

`OmniPhysics` is a dm_control `Physics` whose `step` drives the wheels from a body-twist command:
every `ramp_period` seconds it advances the acceleration ramp, maps the ramped twist
through the IK layer to wheel speeds and writes them to the wheel actuators; every
`frame_period` seconds it tells its frame observers (the task's goal check, the episode logger)
that a new physics frame exists. Everything above this
module speaks in body twists; only this module and `kinematics` know about wheels.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco

from omniq.errors import OmniqError
from omniq.kinematics import BASE_BODY, TwistRamp, WheelIK

TARGET_BODY = "target"
DEFAULT_MODEL = Path(__file__).resolve().parents[2] / "models" / "omni_robot.xml"

FrameObserver = Callable[["OmniPhysics"], None]


def model_path(path: str | os.PathLike[str] | None = None) -> Path:
    """The robot model to load: `path`, else $OMNIQ_MODEL, else the repository's models/omni_robot.xml."""
    chosen = Path(path or os.environ.get("OMNIQ_MODEL") or DEFAULT_MODEL)
    if not chosen.is_file():
        raise OmniqError(f"model file not found: {chosen}")
    return chosen


def yaw_of_quaternion(quat: np.ndarray) -> float:
    """Heading (rotation about world z) of a (w, x, y, z) quaternion."""
    w, x, y, z = quat
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def wrap_angle(angle: float) -> float:
    """`angle` wrapped to [-pi, pi)."""
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


class OmniPhysics(dm_mujoco.Physics):
    """Physics of the omniwheel robot, with named accessors and a body-twist drive."""

    ramp_period: float = 0.016  # s between ramp/IK updates (finer is smoother on the rollers)
    frame_period: float = 0.032  # s between frames: goal checks and logged states (31 Hz)

    @classmethod
    def load(cls, path: str | os.PathLike[str] | None = None) -> "OmniPhysics":
        """Load the robot model and set up its drive; OmniqError if the model is unusable."""
        chosen = model_path(path)
        try:
            physics = cls.from_xml_path(str(chosen))
        except ValueError as exc:
            raise OmniqError(f"cannot load model {chosen}: {str(exc).splitlines()[0]}") from exc
        physics.xml_path = chosen
        physics.setup_drive()
        return physics

    def setup_drive(self, linear_accel: float = 0.5, angular_accel: float = 3.0) -> None:
        """Create the IK layer, the acceleration ramp and an empty observer list."""
        self.ik = WheelIK(self.model.ptr)
        self.ramp = TwistRamp(linear_accel, angular_accel)
        self.twist_command = np.zeros(3)
        self.frame_observers: list[FrameObserver] = []
        dt = self.model.opt.timestep
        self.ramp_substeps = max(1, round(self.ramp_period / dt))
        self.frame_substeps = max(self.ramp_substeps, round(self.frame_period / dt))
        self._since_frame = 0
        self._base = self.model.ptr.body(BASE_BODY).id
        self._target = int(self.model.ptr.body(TARGET_BODY).mocapid[0])
        self._wheel_actuators = self.ik.geometry.actuator_ids

    # -- commands -----------------------------------------------------------------------------
    def command_twist(self, twist: np.ndarray) -> np.ndarray:
        """Set the body twist to follow (m/s, m/s, rad/s); returns it after wheel-limit scaling."""
        self.twist_command = self.ik.saturate(twist)
        return self.twist_command

    def stop_drive(self) -> None:
        """Zero command and ramp state, wheels commanded to rest (for resets)."""
        self.twist_command = np.zeros(3)
        self.ramp.reset()
        self.data.ctrl[self._wheel_actuators] = 0.0
        self._since_frame = 0

    def step(self, nstep: int = 1) -> None:
        """Advance `nstep` physics steps, following the twist command through ramp and IK."""
        model, data = self.model.ptr, self.data.ptr
        dt = self.model.opt.timestep
        remaining = nstep
        with self.check_invalid_state():
            while remaining > 0:
                chunk = min(self.ramp_substeps, remaining, self.frame_substeps - self._since_frame)
                if not self.ramp.settled(self.twist_command):
                    twist = self.ramp.advance(self.twist_command, chunk * dt)
                    data.ctrl[self._wheel_actuators] = self.ik.wheel_speeds(twist)
                elif not self.frame_observers:  # settled and nobody watching: the rest in one call
                    chunk = remaining
                mujoco.mj_step(model, data, chunk)
                remaining -= chunk
                self._since_frame += chunk
                if self._since_frame >= self.frame_substeps:
                    self._since_frame = 0
                    for observer in self.frame_observers:
                        observer(self)

    # -- named accessors ----------------------------------------------------------------------
    def base_pose(self) -> np.ndarray:
        """(x, y, yaw) of the chassis in the world."""
        pos = self.data.qpos[0:3]
        return np.array([pos[0], pos[1], yaw_of_quaternion(self.data.qpos[3:7])])

    def base_twist(self) -> np.ndarray:
        """Measured (vx, vy, wz) of the chassis in its own frame."""
        yaw = yaw_of_quaternion(self.data.qpos[3:7])
        c, s = np.cos(yaw), np.sin(yaw)
        vx_w, vy_w = self.data.qvel[0], self.data.qvel[1]
        rot = self.data.xmat[self._base].reshape(3, 3)
        wz = float((rot @ self.data.qvel[3:6])[2])  # free-joint angular velocity is in the body frame
        return np.array([c * vx_w + s * vy_w, -s * vx_w + c * vy_w, wz])

    def tilt_deg(self) -> float:
        """Angle between the chassis' up axis and the world's, degrees."""
        w, x, y, z = self.data.qpos[3:7]
        up_z = 1.0 - 2.0 * (x * x + y * y)
        return float(np.degrees(np.arccos(np.clip(up_z, -1.0, 1.0))))

    def wheel_commands(self) -> np.ndarray:
        """Wheel speeds currently sent to the actuators, rad/s."""
        return self.data.ctrl[self._wheel_actuators].copy()

    def target_xy(self) -> np.ndarray:
        """Target position in the world."""
        return self.data.mocap_pos[self._target, :2].copy()

    def set_target_xy(self, xy: np.ndarray) -> None:
        """Move the target marker."""
        self.data.mocap_pos[self._target, :2] = xy

    def target_polar(self) -> tuple[float, float]:
        """(distance, angle) of the target in the robot frame; angle counter-clockwise from forward."""
        x, y, yaw = self.base_pose()
        dx, dy = self.target_xy() - np.array([x, y])
        return float(np.hypot(dx, dy)), wrap_angle(np.arctan2(dy, dx) - yaw)

    def place_robot(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> None:
        """Put the robot at rest at (x, y) facing `yaw`, on the floor."""
        with self.reset_context():
            self.data.qpos[:] = self.model.qpos0
            self.data.qpos[0:2] = (x, y)
            self.data.qpos[3:7] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
            self.data.qvel[:] = 0.0
        self.stop_drive()
