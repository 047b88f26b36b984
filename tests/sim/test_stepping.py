"""Stepping in one call (omniq.sim.stepping): a rollout leaves the state `mj_step` would, and the
plan's shortcut for a settled drive gives the plan that walking the schedule gives."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from omniq.sim.faults import Faults
from omniq.sim.physics import OmniPhysics
from omniq.sim.stepping import Rollout, plan_steps


def test_chained_rollouts_leave_the_state_of_mj_step_exactly() -> None:
    physics = OmniPhysics.load()
    physics.place_robot()
    model, data = physics.model.ptr, physics.data.ptr
    twin = mujoco.MjData(model)
    mujoco.mj_copyData(twin, model, data)
    rollout = Rollout(model, data)
    rng = np.random.default_rng(4)
    for _ in range(12):
        ctrl = np.tile(rng.uniform(-20, 20, model.nu), (int(rng.integers(1, 60)), 1))
        states = rollout.run(ctrl)
        for row in ctrl:
            twin.ctrl[:] = row
            mujoco.mj_step(model, twin)
        assert np.array_equal(states[-1, rollout.qpos], twin.qpos)
        assert np.array_equal(data.qpos, twin.qpos) and np.array_equal(data.qvel, twin.qvel)
        assert np.array_equal(data.qacc_warmstart, twin.qacc_warmstart) and data.time == twin.time
    assert np.linalg.norm(data.qpos[:2]) > 0.05  # the robot did move


@pytest.mark.parametrize("latency_s", [0.0, 0.012])
def test_the_settled_shortcut_plans_what_walking_plans(latency_s: float) -> None:
    faults = Faults(latency_s=latency_s)
    fast, walked = OmniPhysics.load(faults=faults), OmniPhysics.load(faults=faults)
    rng = np.random.default_rng(7)
    shortcuts = 0
    for _ in range(300):
        twist = rng.choice([-0.5, 0.0, 0.25, 0.5], 3) if rng.random() < 0.7 else fast.twist_command
        nstep = int(rng.choice([1, 3, 8, 50, 125, 250]))
        for physics in (fast, walked):
            physics.command_twist(np.array(twist))
        a = plan_steps(fast, nstep)
        b = plan_steps(walked, nstep, shortcut=False)
        assert np.array_equal(a.ctrl, b.ctrl)
        assert (a.frame_steps, a.frame_twists, a.frame_settled) == (
            b.frame_steps,
            b.frame_twists,
            b.frame_settled,
        )
        assert (
            fast.since_frame == walked.since_frame and fast.ramp.current_floats == walked.ramp.current_floats
        )
        assert fast.delay.steps_to_release() == walked.delay.steps_to_release()
        assert np.array_equal(fast.delay.applied, walked.delay.applied)
        shortcuts += fast.ramp.settled(fast.twist_command) and len(a.frame_steps) > 1
        for physics, plan in ((fast, a), (walked, b)):
            physics.data.ctrl[:] = plan.ctrl[-1]
    assert shortcuts > 30  # the shortcut was taken, over many frames
