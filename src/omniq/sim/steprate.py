"""The physics bound: how fast bare `mj_step` runs this robot on this machine, right now.

A study's efficiency is its physics steps / (bare steps/s x workers) / wall time; the bare rate is
measured on a representative state (robot moving, rollers in contact), a simulated second per call:
MuJoCo's own cost, as a control loop would see it if the Python around it cost nothing (the
study's jobs step a control period per rollout, so they can come close to it).
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from omniq.sim.backends import Backend
from omniq.sim.physics import OmniPhysics


def moving_robot(model_path: str | None = None) -> OmniPhysics:
    """The robot driving a mixed twist with its ramp settled, on MuJoCo C whatever backend the process
    selected (the bound is C's `mj_step`): a representative state to time."""
    physics = OmniPhysics.load(model_path, backend=Backend())
    physics.place_robot()
    physics.command_twist(np.array([0.3, 0.2, 0.4]))
    physics.step(500)
    OmniPhysics.steps_taken -= 500  # preparation, not work
    return physics


def bare_step_rate(model_path: str | None = None, seconds: float = 2.0) -> float:
    """Bare single-thread `mj_step` calls per second of the robot model, over about `seconds`."""
    physics = moving_robot(model_path)
    model, data = physics.model.ptr, physics.data.ptr
    state = physics.get_state().copy()
    steps, start = 0, time.perf_counter()
    while True:
        mujoco.mj_step(model, data, 250)  # one simulated second in C; restart from the same state
        steps += 250
        physics.set_state(state)
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed
