"""The simulated robot: a dm_control `Physics` with named accessors and twist-driven stepping.

`OmniPhysics.step` drives the wheels from a body-twist command: every `ramp_period` seconds it
advances the acceleration ramp, maps the ramped twist through the IK layer to wheel speeds and
writes them to the wheel actuators; every `frame_period` seconds it tells its frame observers
(the task's goal check, the episode logger) that a new physics frame exists. Everything above
this module speaks in body twists; only this module and `kinematics` know about wheels.
"""

from __future__ import annotations

import copy
import hashlib
import logging
import os
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import index
from dm_control.rl import control

from omniq.angles import wrap_angle, yaw_of_quaternion
from omniq.errors import OmniqError, PhysicsFailure
from omniq.sim.backends import Backend, selected
from omniq.sim.faults import CommandDelay, Faults, faulted_model
from omniq.sim.kinematics import TwistRamp, WheelIK
from omniq.sim.model import model_path
from omniq.sim.sanity import check_model, check_sane, diverged_at, suspect_frames
from omniq.sim.stepping import Frames, Rollout, StepPlan, plan_steps
from omniq.sim.structure import RobotStructure

FrameObserver = Callable[["OmniPhysics"], None]

LINEAR_ACCEL = 0.5  # m/s^2: the ramp's limit on the commanded translation
ANGULAR_ACCEL = 3.0  # rad/s^2: the ramp's limit on the commanded yaw rate


_COMPILED: dict[tuple, tuple[mujoco.MjModel, str | None, dict]] = {}  # see `_compiled`
_COMPILED_KEPT = 8


def _compiled(path: Path, faults: Faults) -> tuple[mujoco.MjModel, str | None, dict]:
    """A copy of the model compiled from `path` with the model-changing `faults`, its MJCF text
    where the faults changed it, and the compiled model's shared slots (its `WheelIK`, once a load
    built it). Each file (its path and text) and set of model-changing faults is compiled once per
    process (about 0.2 s, which a job's episodes and checkpoints paid tens of times); every load gets
    its own copy. Files the MJCF includes are not part of the key. ValueError where MuJoCo's compiler
    refuses the model."""
    text = hashlib.blake2b(path.read_bytes(), digest_size=16).hexdigest()
    key = (str(path.resolve()), text, faults if faults.changes_model else None)
    if key not in _COMPILED:
        if faults.changes_model:
            compiled, xml = faulted_model(path, faults)
        else:
            compiled, xml = mujoco.MjModel.from_xml_path(str(path)), None
        if len(_COMPILED) >= _COMPILED_KEPT:
            _COMPILED.pop(next(iter(_COMPILED)))
        _COMPILED[key] = (compiled, xml, {})
    compiled, xml, shared = _COMPILED[key]
    return copy.copy(compiled), xml, shared


def polar_of(free_qpos: list[float], tx: float, ty: float) -> tuple[float, float]:
    """(distance, angle) of the target at (tx, ty) in the frame of a robot whose free joint's qpos
    (x, y, z, w, qx, qy, qz) is `free_qpos` (Python floats): `OmniPhysics.target_polar`'s arithmetic,
    for a frame's state read from its row as well as from the data."""
    x, y, _, w, qx, qy, qz = free_qpos
    yaw = yaw_of_quaternion((w, qx, qy, qz))
    dx, dy = tx - x, ty - y
    return float(np.hypot(dx, dy)), wrap_angle(float(np.arctan2(dy, dx)) - yaw)


class OmniPhysics(dm_mujoco.Physics):
    """Physics of the omniwheel robot, with named accessors and a body-twist drive."""

    ramp_period: float = 0.016  # s between ramp/IK updates (finer is smoother on the rollers)
    frame_period: float = 0.032  # s between frames: goal checks and logged states (31 Hz)
    xml_path: Path | None = None  # the MJCF file this physics was loaded from
    faulted_xml: str | None = None  # the MJCF text of the model with its faults, where they change it
    faults: Faults = Faults()  # what the loaded model and the drive carry (see omniq.sim.faults)
    steps_taken: int = 0  # physics steps taken through `step` by every instance in this process
    frame_batches: int = 0  # `step` calls that had frames, by every instance in this process
    frames: Frames | None = None  # the frames of the latest `step` call; observers read `frame_index`
    frame_index: int = 0  # which of `frames` the observers are being told of
    backend: Backend = Backend()  # what steps it: MuJoCo C, or MuJoCo Warp (omniq.sim.backends)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str] | None = None,
        faults: Faults | None = None,
        backend: Backend | None = None,
    ) -> OmniPhysics:
        """Load the robot model (see `model_path`) with `faults` (default none), stepped by `backend`
        (default: the process's, `omniq.sim.backends.selected`); OmniqError if the model is unusable."""
        chosen = model_path(path)
        faults = faults or Faults()
        try:
            model, xml, shared = _compiled(chosen, faults)
        except ValueError as exc:
            reason = " ".join(line.strip() for line in str(exc).splitlines() if line.strip())
            raise OmniqError(f"cannot load model {chosen}: {reason}") from exc
        physics = cls.from_model(dm_mujoco.wrapper.MjModel(model))
        # one IK a compiled model: the same map from the same kinematics (three QP solves, about 6 ms,
        # which a batch of short trainings paid for each robot); it is read-only in the control loop
        if "ik" in shared:
            physics.ik = shared["ik"]
        else:
            shared["ik"] = physics.ik
        physics.faulted_xml = xml
        check_model(physics.model.opt.gravity, chosen)
        physics.xml_path = chosen
        physics.faults = faults
        physics.delay = CommandDelay(round(faults.latency_s / physics.model.opt.timestep))
        physics.use_backend(backend or selected())
        return physics

    def use_backend(self, backend: Backend) -> None:
        """Step this robot on `backend` from now on (MuJoCo Warp: the model with the Newton solver, in
        float32, on the backend's device; see omniq.sim.warp_backend)."""
        if backend != self.backend:
            self.backend = backend
            self._build_rollout()

    def _build_rollout(self) -> None:
        """The stepper of this robot's data on its backend."""
        if self.backend.is_c:
            self._rollout = Rollout(self.model.ptr, self.data.ptr)
        else:
            from omniq.sim.warp_backend import WarpWorld

            self._rollout = WarpWorld(self.model.ptr, self.data.ptr, self.backend.device)

    def _reload_from_data(self, data) -> None:
        """dm_control's construction hook (`dm_mujoco.Physics._reload_from_data`, without building
        its named indexers: `named` builds them when first read, since they cost about 5 ms a robot,
        which a batch of short trainings paid for each one, and omniq reads none); after the model is
        bound, build the drive around it (the IK when first read: `ik`)."""
        if not isinstance(data, dm_mujoco.wrapper.MjData):
            raise TypeError(f"Expected wrapper.MjData. Got: {type(data)}.")
        self._data = data
        self._warnings = self.data.warning.number  # what dm_control's step checks read
        self._warnings_before = np.empty_like(self._warnings)
        self._new_warnings = np.empty(dtype=bool, shape=(len(self._warnings),))
        with self._contexts_lock:
            if self._contexts:
                self._free_rendering_contexts()
        try:
            self.after_reset()
        except control.PhysicsError as exc:
            logging.warning(exc)
        self._named = None
        model = self.model.ptr
        self.structure = RobotStructure.read(model)
        start = self.structure.base_qposadr  # views the accessors read (the data's, for its life)
        self._free_view = data.qpos[start : start + 7]
        self._target_view = data.mocap_pos[self.structure.target_mocap, :2]
        self._ik: WheelIK | None = None
        self.ramp = TwistRamp(LINEAR_ACCEL, ANGULAR_ACCEL)
        self.twist_command = np.zeros(3)  # the latest decision; the ramp follows `delay.applied`
        self.delay = CommandDelay(round(self.faults.latency_s / model.opt.timestep))
        self.frame_observers: list[FrameObserver] = []
        dt = model.opt.timestep
        self.ramp_substeps = max(1, round(self.ramp_period / dt))
        self.frame_substeps = max(self.ramp_substeps, round(self.frame_period / dt))
        self.since_frame = 0  # physics steps since the last frame
        self.wheel_actuators = np.array([wheel.actuator for wheel in self.structure.wheels])  # the IK's
        self.frame_twist, self.frame_settled = (0.0, 0.0, 0.0), True  # the ramp at the latest frame
        self._build_rollout()

    @property
    def named(self) -> dm_mujoco.engine.NamedIndexStructs:
        """dm_control's named indexing of the model and data, built when first read."""
        if self._named is None:
            axes = index.make_axis_indexers(self.model)
            self._named = dm_mujoco.engine.NamedIndexStructs(
                model=index.struct_indexer(self.model, "mjmodel", axes),
                data=index.struct_indexer(self.data, "mjdata", axes),
            )
        return self._named

    @property
    def ik(self) -> WheelIK:
        """The wheel IK of this robot's model (built when first read)."""
        if self._ik is None:
            self._ik = WheelIK(self.model.ptr)
        return self._ik

    @ik.setter
    def ik(self, ik: WheelIK) -> None:
        self._ik = ik

    def model_xml(self) -> str:
        """The MJCF text of the model this physics simulates: its file's, or with the model-changing
        faults applied (a payload, another friction, a weak wheel)."""
        if self.faulted_xml is not None:
            return self.faulted_xml
        if self.xml_path is None:
            raise OmniqError("this physics was not loaded from a file: no MJCF text to give")
        return Path(self.xml_path).read_text()

    # -- commands -----------------------------------------------------------------------------
    def command_twist(self, twist: np.ndarray) -> np.ndarray:
        """Set the body twist to follow (m/s, m/s, rad/s); returns it after wheel-limit scaling."""
        self.twist_command = self.ik.saturate(twist)
        self.delay.push(self.twist_command)
        return self.twist_command

    def stop_drive(self) -> None:
        """Zero command and ramp state, wheels commanded to rest (for resets)."""
        self.twist_command = np.zeros(3)
        self.ramp.reset()
        self.delay.reset()
        self.data.ctrl[self.wheel_actuators] = 0.0
        self.since_frame = 0
        self.frame_twist, self.frame_settled = (0.0, 0.0, 0.0), True

    def step(self, nstep: int = 1) -> None:
        """Advance `nstep` physics steps, following the twist command through ramp and IK, in one
        rollout; then, frame by frame, check the state (`check_sane`) and tell the frame observers.
        PhysicsFailure, with the time, when it fails."""
        plan = plan_steps(self, nstep)
        OmniPhysics.steps_taken += nstep
        started = float(self.data.time)
        states = np.empty((0, 1))
        try:
            with self.check_invalid_state():
                states = self._rollout.run(plan.ctrl)
        except control.PhysicsError as exc:
            reason = str(exc).strip().splitlines()[0].rstrip(".")
            raise PhysicsFailure(diverged_at(states[:, 0], started), f"MuJoCo: {reason}") from None
        if plan.frame_steps:
            self._observe_frames(states, plan)

    def _observe_frames(self, states: np.ndarray, plan: StepPlan) -> None:
        """Each frame of `plan` in turn: its time, qpos and qvel put into the data, the state checked,
        the observers told (they read the state, which is exact; quantities MuJoCo derives from it,
        such as `xpos`, stay those of the last step). The last step's state is put back after."""
        data, rollout = self.data, self._rollout
        rows = states[np.asarray(plan.frame_steps) - 1]
        OmniPhysics.frame_batches += 1
        self.frames = Frames(
            OmniPhysics.frame_batches, rows[:, 0], rows[:, rollout.qpos], rows[:, rollout.qvel]
        )
        suspect = suspect_frames(self, self.frames.qpos, self.frames.qvel)
        qpos, qvel = data.qpos, data.qvel
        try:
            for k, frame in enumerate(rows):
                data.time = frame[0]
                qpos[:] = frame[rollout.qpos]
                qvel[:] = frame[rollout.qvel]
                self.frame_index = k
                self.frame_twist, self.frame_settled = plan.frame_twists[k], plan.frame_settled[k]
                if suspect[k]:
                    check_sane(self)
                for observer in self.frame_observers:
                    observer(self)
        finally:
            last = states[-1]
            data.time = last[0]
            qpos[:] = last[rollout.qpos]
            qvel[:] = last[rollout.qvel]

    # -- named accessors ----------------------------------------------------------------------
    def _free_qpos(self) -> np.ndarray:
        return self._free_view

    def _planar_pose(self) -> tuple[float, float, float]:
        """(x, y, yaw) as Python floats (the same values as numpy's float64 arithmetic gives)."""
        x, y, _, w, qx, qy, qz = self._free_qpos().tolist()
        return x, y, yaw_of_quaternion((w, qx, qy, qz))

    def base_pose(self) -> np.ndarray:
        """(x, y, yaw) of the chassis in the world (from the free joint's qpos)."""
        return np.array(self._planar_pose())

    def base_twist(self) -> np.ndarray:
        """Measured (vx, vy, wz) of the chassis in its own frame (from the state alone: qpos, qvel)."""
        qw, qx, qy, qz = self._free_qpos()[3:7].tolist()
        start = self.structure.base_dofadr
        vx_w, vy_w, _, w0, w1, w2 = self.data.qvel[start : start + 6].tolist()
        yaw = yaw_of_quaternion((qw, qx, qy, qz))
        c, s = np.cos(yaw), np.sin(yaw)
        # the free joint's angular velocity is in the body frame: its world z is the rotation's last row
        world_z_row = (2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy))
        wz = world_z_row[0] * w0 + world_z_row[1] * w1 + world_z_row[2] * w2
        return np.array([c * vx_w + s * vy_w, -s * vx_w + c * vy_w, wz])

    def tilt_deg(self) -> float:
        """Angle between the chassis' up axis and the world's, degrees."""
        w, x, y, z = self._free_qpos()[3:7]
        up_z = 1.0 - 2.0 * (x * x + y * y)
        return float(np.degrees(np.arccos(np.clip(up_z, -1.0, 1.0))))

    def wheel_commands(self) -> np.ndarray:
        """Wheel speeds currently sent to the actuators, rad/s."""
        return self.data.ctrl[self.wheel_actuators].copy()

    def target_xy(self) -> np.ndarray:
        """Target position in the world."""
        return self.data.mocap_pos[self.structure.target_mocap, :2].copy()

    def set_target_xy(self, xy: np.ndarray) -> None:
        """Move the target marker."""
        self.data.mocap_pos[self.structure.target_mocap, :2] = xy

    def target_polar(self) -> tuple[float, float]:
        """(distance, angle) of the target in the robot frame; angle counter-clockwise from forward."""
        tx, ty = self._target_view.tolist()
        return polar_of(self._free_view.tolist(), tx, ty)

    def frames_target_polar(self) -> tuple[np.ndarray, np.ndarray]:
        """`target_polar` at every frame of `frames` at once (numpy's arithmetic on the rows, equal to
        the scalar one to rounding), for tests that can rule frames out cheaply."""
        start = self.structure.base_qposadr
        qpos = self.frames.qpos
        w, qx, qy, qz = (qpos[:, start + i] for i in range(3, 7))
        yaw = np.arctan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        tx, ty = self.data.mocap_pos[self.structure.target_mocap, :2].tolist()
        dx, dy = tx - qpos[:, start], ty - qpos[:, start + 1]
        angle = (np.arctan2(dy, dx) - yaw + np.pi) % (2.0 * np.pi) - np.pi
        return np.hypot(dx, dy), angle

    def place_robot(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> None:
        """Put the robot at rest at (x, y) facing `yaw`, on the floor: dm_control's reset context
        (the data reset, the pose set, a forward pass), without the forward pass of the reset state
        that its `reset` makes (the pass of the placed state recomputes everything it computed)."""
        mujoco.mj_resetData(self.model.ptr, self.data.ptr)
        self.data.qpos[:] = self.model.qpos0
        start = self.structure.base_qposadr
        self.data.qpos[start : start + 2] = (x, y)
        self.data.qpos[start + 3 : start + 7] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
        self.data.qvel[:] = 0.0
        self.after_reset()
        self.stop_drive()
