"""The robot's structure read from its MuJoCo model, once, by name.

omniq needs a chassis body `base` with a free joint, wheel actuators `wheel_1..3` that each
drive a hinge, and a mocap body `target`. `RobotStructure.read` finds them (or says which one
is missing) and hands every other module the indices it needs: the physics' named accessors,
the IK layer's wheel geometry and the episode log's transforms all come from here.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from omniq.errors import OmniqError

BASE_BODY = "base"
TARGET_BODY = "target"
WHEEL_ACTUATORS = ("wheel_1", "wheel_2", "wheel_3")


def _body(model: mujoco.MjModel, name: str) -> int:
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if body < 0:
        raise OmniqError(f"the model has no body named '{name}'")
    return int(body)


@dataclass(frozen=True)
class Wheel:
    """One driven wheel: its actuator, the hinge it drives and the wheel body."""

    name: str  # the actuator's name
    actuator: int
    joint: int
    body: int
    qposadr: int
    dofadr: int


@dataclass(frozen=True)
class RobotStructure:
    """Indices of the parts omniq drives and watches."""

    base_body: int
    base_joint: int  # the free joint of `base`
    base_qposadr: int  # x, y, z, qw, qx, qy, qz start here
    base_dofadr: int  # vx, vy, vz (world), wx, wy, wz (body) start here
    target_body: int | None  # None for a model without a target (log writer only)
    target_mocap: int | None
    wheels: tuple[Wheel, ...]

    @classmethod
    def read(
        cls,
        model: mujoco.MjModel,
        *,
        need_target: bool = True,
        actuators: tuple[str, ...] | None = WHEEL_ACTUATORS,
    ) -> RobotStructure:
        """Find the chassis, the wheels and the target; OmniqError naming the first missing part.

        `actuators` names the wheel actuators in order; None takes every actuator that drives
        a hinge, in model order (how a log writer sees any wheeled model).
        """
        if not model.opt.timestep > 0:  # every step count divides by it
            raise OmniqError(f"the model's timestep must be positive, got {model.opt.timestep:g}")
        if actuators is None:
            actuators = tuple(
                model.actuator(i).name
                for i in range(model.nu)
                if model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
                and model.jnt_type[model.actuator_trnid[i, 0]] == mujoco.mjtJoint.mjJNT_HINGE
            )
        base = _body(model, BASE_BODY)
        joint = int(model.body_jntadr[base])
        if joint < 0 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
            raise OmniqError(f"body '{BASE_BODY}' must have a free joint")
        if model.body_parentid[base] != 0:
            raise OmniqError(f"body '{BASE_BODY}' with a free joint must be a child of the world")
        target_body = target_mocap = None
        found = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TARGET_BODY)
        if found >= 0 and model.body_mocapid[found] >= 0:
            target_body, target_mocap = int(found), int(model.body_mocapid[found])
        elif need_target:
            raise OmniqError(f"the model has no mocap body named '{TARGET_BODY}'")
        return cls(
            base,
            joint,
            int(model.jnt_qposadr[joint]),
            int(model.jnt_dofadr[joint]),
            target_body,
            target_mocap,
            tuple(_wheel(model, name) for name in actuators),
        )


def _wheel(model: mujoco.MjModel, name: str) -> Wheel:
    actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
    if actuator < 0:
        raise OmniqError(f"the model has no wheel actuator named '{name}'")
    if model.actuator_trntype[actuator] != mujoco.mjtTrn.mjTRN_JOINT:
        raise OmniqError(f"actuator '{name}' does not drive a joint")
    joint = int(model.actuator_trnid[actuator, 0])
    if model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_HINGE:
        raise OmniqError(f"actuator '{name}' does not drive a hinge joint")
    return Wheel(
        name,
        int(actuator),
        joint,
        int(model.jnt_bodyid[joint]),
        int(model.jnt_qposadr[joint]),
        int(model.jnt_dofadr[joint]),
    )
