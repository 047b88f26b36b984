"""Stepping many physics steps in one call: the controls planned up front, one `mujoco.rollout` over them.

Between two decisions the drive is deterministic: the acceleration ramp advances every ramp period
towards the applied command, the latency queue releases its commands at known steps, and the IK
maps each ramped twist to wheel speeds. `plan_steps` walks that schedule once, in the order the
step-by-step loop did (so every control value is the same float), and records where the physics
frames fall. `Rollout.run` then steps the whole stretch in C, chained through the warm start, which
leaves the state bit-identical to `mj_step` called chunk by chunk (a test checks it), and returns
every step's state, from which the frames are read.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import mujoco
import numpy as np
from mujoco import _rollout

from omniq.sim.faults import CommandDelay
from omniq.sim.kinematics import Twist, TwistRamp, WheelIK, as_twist

STATE_SPEC = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)  # time, qpos, qvel, act, mocap, ... (no warm start)
CONTROL_SPEC = int(mujoco.mjtState.mjSTATE_CTRL)


class DrivenPhysics(Protocol):
    """What planning reads of an `OmniPhysics` (its drive, its model and data), and `since_frame`, which
    it advances."""

    model: Any  # the (dm_control-wrapped) mujoco.MjModel
    data: Any  # the (dm_control-wrapped) mujoco.MjData
    ramp: TwistRamp
    delay: CommandDelay
    ik: WheelIK
    twist_command: np.ndarray  # the latest decision
    wheel_actuators: np.ndarray  # (n,) the wheel actuators' indices into ctrl
    frame_substeps: int
    ramp_substeps: int
    since_frame: int  # physics steps since the last frame


@dataclass(frozen=True)
class StepPlan:
    """The controls of the coming steps and where their physics frames fall."""

    ctrl: np.ndarray  # (nstep, nu): the actuator controls of every step
    frame_steps: tuple[int, ...]  # after how many of the steps each frame falls (1-based)
    frame_twists: tuple[Twist, ...]  # the ramped twist in force at each frame
    frame_settled: tuple[bool, ...]  # whether the ramp had reached the latest decision at each frame


@dataclass(frozen=True)
class Frames:
    """The physics frames of one `OmniPhysics.step` call, as rows: what observers may read at once."""

    number: int  # counts the calls that had frames, in this process
    time: np.ndarray  # (k,)
    qpos: np.ndarray  # (k, nq)
    qvel: np.ndarray  # (k, nv)


def plan_steps(physics: DrivenPhysics, nstep: int, *, shortcut: bool = True) -> StepPlan:
    """Advance the ramp, the latency queue and the frame clock of `physics` over `nstep` steps, as
    stepping them would, and return the controls and frames of those steps.

    The schedule is walked in Python floats (the ramp's own arithmetic); the IK then maps every
    ramped twist to wheel speeds in one matrix product. With `shortcut` (the default), once the ramp
    has reached a command that no queued command will replace, the remaining frames are laid out at
    once: the same plan as walking them (`shortcut=False`, which tests compare against)."""
    ramp, delay = physics.ramp, physics.delay
    timestep, frame_substeps, ramp_substeps = (
        physics.model.opt.timestep,
        physics.frame_substeps,
        physics.ramp_substeps,
    )
    commanded = as_twist(physics.twist_command)
    applied = as_twist(delay.applied)
    twists: list[Twist] = []  # the ramped twist of every ramp update
    updates: list[int] = []  # the step each update starts at
    frame_steps: list[int] = []
    frame_twists: list[Twist] = []
    frame_settled: list[bool] = []
    done, since_frame = 0, physics.since_frame
    while done < nstep:
        settled = ramp.settled(applied)
        if settled and shortcut and delay.idle:  # nothing changes any more: frames every frame period
            steps = range(done + frame_substeps - since_frame, nstep + 1, frame_substeps)
            frame_steps += steps
            frame_twists += [ramp.current_floats] * len(steps)
            frame_settled += [ramp.settled(commanded)] * len(steps)
            delay.advance(nstep - done)
            since_frame = (since_frame + nstep - done) % frame_substeps
            break
        # up to the next frame or released command; a ramping drive also stops every ramp period
        release = delay.steps_to_release()
        chunk = min(nstep - done, frame_substeps - since_frame, release)
        if not settled:
            chunk = min(chunk, ramp_substeps)
            twists.append(ramp.advance_floats(applied, chunk * timestep))
            updates.append(done)
        delay.advance(chunk)
        if chunk >= release:
            applied = as_twist(delay.applied)
        done += chunk
        since_frame += chunk
        if since_frame >= frame_substeps:
            since_frame = 0
            frame_steps.append(done)
            frame_twists.append(ramp.current_floats)
            frame_settled.append(ramp.settled(commanded))
    physics.since_frame = since_frame
    return StepPlan(
        plan_controls(physics, nstep, updates, twists),
        tuple(frame_steps),
        tuple(frame_twists),
        tuple(frame_settled),
    )


def plan_controls(
    physics: DrivenPhysics,
    nstep: int,
    updates: Sequence[int] | np.ndarray,
    twists: Sequence[Twist] | np.ndarray,
) -> np.ndarray:
    """(nstep, nu) controls: the data's until the first update, then each update's wheel speeds (the
    twists as an (updates, 3) array or list: one product with the IK matrix)."""
    ctrl = np.empty((nstep, physics.model.nu))
    ctrl[:] = physics.data.ctrl
    if len(twists):
        ramp_controls(ctrl, physics, updates, twists)
    return ctrl


def ramp_controls(
    ctrl: np.ndarray,
    physics: DrivenPhysics,
    updates: Sequence[int] | np.ndarray,
    twists: Sequence[Twist] | np.ndarray,
) -> None:
    """Write into `ctrl` ((nstep, nu), the data's controls before) each ramp update's wheel speeds from
    its step on (at least one update; the twists as an (updates, 3) array or list: one product with
    the IK matrix)."""
    speeds = np.asarray(twists) @ physics.ik.matrix.T  # (updates, wheels)
    ends = np.empty(len(updates), dtype=np.int64)
    ends[:-1], ends[-1] = updates[1:], len(ctrl)
    ctrl[updates[0] :, physics.wheel_actuators] = np.repeat(speeds, ends - updates, axis=0)


class Rollout:
    """`mujoco.rollout` of one model and data on the calling thread, its buffers kept between calls.
    `cpu_seconds` counts the thread CPU time spent inside MuJoCo's rollouts by every instance in this
    process, on whichever thread ran them (what `omniq bench --cost batch` reads: MuJoCo's share of a
    training)."""

    cpu_seconds: ClassVar[float] = 0.0
    _counting: ClassVar[threading.Lock] = threading.Lock()  # a batch's worlds may step on several threads

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self._models, self._datas = [model], [data]
        self._size = mujoco.mj_stateSize(model, STATE_SPEC)
        self._initial = np.empty((1, self._size))
        self._warmstart = np.empty((1, model.nv))
        self._initial_row, self._warmstart_row = self._initial[0], self._warmstart[0]  # the one rollout's
        self._states = np.empty((1, 0, self._size))
        self._sensors = np.empty((1, 0, model.nsensordata))
        self._runner = _rollout.Rollout(nthread=0)  # no thread pool: one worker, one core
        self.qpos = slice(1, 1 + model.nq)  # where time, qpos and qvel sit in a state row
        self.qvel = slice(1 + model.nq, 1 + model.nq + model.nv)
        # views of the data's arrays that `begin` and `end` read and write (they stay the data's)
        self._data_warmstart, self._mocap_views = data.qacc_warmstart, (data.mocap_pos, data.mocap_quat)
        self._mocap = tuple(np.empty_like(view) for view in self._mocap_views)  # kept over a rollout
        self._spent = 0.0

    def run(self, ctrl: np.ndarray) -> np.ndarray:
        """Step `len(ctrl)` steps from the data's state and warm start with these controls; the data is
        left as `mj_step` would leave it. Returns every step's state, (nstep, state size): column 0 the
        time, then `qpos` and `qvel` (the slices of the same names)."""
        states = self.begin(len(ctrl))
        try:
            self.step(ctrl)
        finally:
            self.end()
        return states

    def begin(self, nstep: int) -> np.ndarray:
        """Take the data's state and warm start as the start of a rollout of `nstep` steps (`step`
        runs it, `end` closes it); returns the (nstep, state size) rows its states will fill."""
        model, data = self._models[0], self._datas[0]
        if self._states.shape[1] < nstep:
            self._states = np.empty((1, nstep, self._size))
            self._sensors = np.empty((1, nstep, model.nsensordata))
        mujoco.mj_getState(model, data, self._initial_row, STATE_SPEC)
        self._warmstart_row[:] = self._data_warmstart
        for saved, view in zip(self._mocap, self._mocap_views):
            saved[:] = view  # not in the state
        self._spent = 0.0
        return self._states[0, :nstep]

    @property
    def started(self) -> float:
        """The simulated time the latest rollout started from (its initial state's)."""
        return float(self._initial[0, 0])

    def step(self, ctrl: np.ndarray) -> None:
        """The rollout `begin` started, through these controls: MuJoCo's C call alone, timed."""
        call, arguments = self.call(ctrl)
        start = time.thread_time()
        try:
            call(*arguments)
        finally:
            self._spent = time.thread_time() - start

    def call(self, ctrl: np.ndarray) -> tuple[Any, tuple]:
        """MuJoCo's C call of the rollout `begin` started, through these controls, and its arguments:
        for a batch that times its worlds' calls together (`count` what they took)."""
        nstep = len(ctrl)
        return self._runner.rollout, (
            self._models, self._datas, nstep, CONTROL_SPEC, self._initial, self._warmstart,
            ctrl[None], self._states[:, :nstep], self._sensors[:, :nstep], None,
        )  # fmt: skip

    def end(self) -> None:
        """Count the rollout's CPU time and put the mocap bodies back (the rollout starts from a reset
        data: they are at the model's)."""
        Rollout.count(self.finish())

    def finish(self) -> float:
        """`end` without the counting: the mocap bodies put back; the rollout's CPU time, to `count`."""
        for view, saved in zip(self._mocap_views, self._mocap):
            view[:] = saved
        return self._spent

    @staticmethod
    def count(seconds: float) -> None:
        """Add `seconds` of MuJoCo's thread CPU time to `cpu_seconds`."""
        with Rollout._counting:
            Rollout.cpu_seconds += seconds
