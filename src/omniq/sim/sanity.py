"""Physics sanity: what the simulation must keep true for omniq's numbers to mean anything.

`check_model` runs once at load (gravity must point down); `check_sane` runs at every physics
frame (`OmniPhysics.step`) and costs a few numpy operations: the state must be finite, the
chassis within `MAX_TILT_DEG` of upright and no more than `MAX_LIFT_M` above the height the
model starts it at (its resting height: the shipped robot rests 1 mm below its start, 0.0395 m).
Each raises `PhysicsFailure` with the simulated time and one line saying what went wrong.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from omniq.errors import OmniqError, PhysicsFailure
from omniq.sim.structure import RobotStructure

MAX_TILT_DEG = 30.0  # chassis tilt past this: it has tipped over (a healthy drive stays under 1 deg)
MAX_LIFT_M = 0.1  # chassis this far above its start height: it has left the floor
_MIN_UP_Z = float(np.cos(np.radians(MAX_TILT_DEG)))  # the chassis' up axis' world z at MAX_TILT_DEG
_GRAVITY_TOLERANCE_DEG = 1.0


class CheckedPhysics(Protocol):
    """What the checks read of an `OmniPhysics`: its model, its data and where the chassis sits in them."""

    model: Any  # the (dm_control-wrapped) mujoco.MjModel
    data: Any  # the (dm_control-wrapped) mujoco.MjData
    structure: RobotStructure


def check_model(gravity: np.ndarray, source: object) -> None:
    """OmniqError unless `gravity` (the model's opt.gravity) points down, within 1 degree."""
    g = np.asarray(gravity, dtype=float)
    norm = float(np.linalg.norm(g))
    if not np.all(np.isfinite(g)) or norm == 0 or -g[2] < norm * np.cos(np.radians(_GRAVITY_TOLERANCE_DEG)):
        shown = " ".join(f"{v:g}" for v in g)
        raise OmniqError(f"model {source}: gravity ({shown}) m/s^2 does not point down (-z)")


def check_sane(physics: CheckedPhysics) -> None:
    """PhysicsFailure if the state is non-finite, the chassis has tipped past `MAX_TILT_DEG` or has
    risen `MAX_LIFT_M` above its start height."""
    data = physics.data
    qpos, qvel = data.qpos, data.qvel
    if not math.isfinite(qpos @ qpos + qvel @ qvel):  # a NaN or infinity somewhere (or a huge value)
        bad = int(np.count_nonzero(~np.isfinite(qpos)) + np.count_nonzero(~np.isfinite(qvel)))
        if bad:
            raise PhysicsFailure(data.time, f"{bad} non-finite values (NaN or inf) in the state")
    start = physics.structure.base_qposadr
    z, _, qx, qy, _ = qpos[start + 2 : start + 7].tolist()
    rest = float(physics.model.qpos0[start + 2])
    if z > rest + MAX_LIFT_M:
        raise PhysicsFailure(
            data.time, f"the robot left the floor (chassis {z - rest:.2f} m above its start)"
        )
    up_z = 1.0 - 2.0 * (qx * qx + qy * qy)  # MuJoCo keeps the free joint's quaternion normalised
    if up_z < _MIN_UP_Z:
        tilt = math.degrees(math.acos(min(1.0, max(-1.0, up_z))))
        raise PhysicsFailure(data.time, f"chassis tilted {tilt:.0f} deg (more than {MAX_TILT_DEG:g})")


def suspect_frames(physics: CheckedPhysics, qpos: np.ndarray, qvel: np.ndarray) -> list[bool]:
    """For frames of `physics` given as rows of `qpos` and `qvel`: whether `check_sane` could fail
    there (the same tests as it makes, on every row at once; it decides on those that are suspect)."""
    start = physics.structure.base_qposadr
    rest = float(physics.model.qpos0[start + 2])
    with np.errstate(over="ignore", invalid="ignore"):  # a huge or non-finite state is what we look for
        squares = np.einsum("ij,ij->i", qpos, qpos) + np.einsum("ij,ij->i", qvel, qvel)
        qx, qy = qpos[:, start + 4], qpos[:, start + 5]
        up_z = 1.0 - 2.0 * (qx * qx + qy * qy)
        suspect = ~(squares < 1e300) | (qpos[:, start + 2] > rest + MAX_LIFT_M) | ~(up_z >= _MIN_UP_Z)
    return suspect.tolist()


def diverged_at(times: np.ndarray, started: float) -> float:
    """When a stretch of steps whose states have these `times` diverged: MuJoCo resets a diverging
    state, time included, so it is the last time before the clock went back (`started` if at once)."""
    back = np.flatnonzero(np.diff(times) < 0)
    if len(back):
        return float(times[back[0]])
    return started if len(times) == 0 or times[0] < started else float(times[-1])
