"""Worlds stepped together (`omniq.sim.batch.step_worlds`): each world's frames and state are those
of stepping it alone, and one world's failure is its own."""

from __future__ import annotations

import numpy as np
import pytest

from omniq.errors import PhysicsFailure
from omniq.sim.batch import BatchRollout, step_worlds
from omniq.sim.faults import Faults
from omniq.sim.physics import OmniPhysics

COMMANDS = [(0.4, 0.0, 0.5), (0.0, -0.3, 0.0), (0.2, 0.2, -0.8)]


def _worlds(n: int) -> list[OmniPhysics]:
    worlds = [OmniPhysics.load(faults=Faults(latency_s=0.02)) for _ in range(n)]
    for k, world in enumerate(worlds):
        world.place_robot(0.1 * k, 0.0, 0.3 * k)
    return worlds


@pytest.mark.parametrize("threads", [1, 2])
def test_each_world_steps_as_it_steps_alone(threads) -> None:
    batch, alone = _worlds(3), _worlds(3)
    rollout = BatchRollout(batch, threads=threads)
    for period in range(3):
        for k in range(3):
            command = np.array(COMMANDS[(k + period) % 3])
            batch[k].command_twist(command)
            alone[k].command_twist(command)
        frames = step_worlds(rollout, [0, 1, 2], 125)
        for k in range(3):
            alone[k].step(125)
            np.testing.assert_array_equal(frames[k].qpos, alone[k].frames.qpos)
            np.testing.assert_array_equal(frames[k].time, alone[k].frames.time)
            np.testing.assert_array_equal(batch[k].data.qpos, alone[k].data.qpos)
            np.testing.assert_array_equal(batch[k].data.qacc_warmstart, alone[k].data.qacc_warmstart)
            assert batch[k].since_frame == alone[k].since_frame
            assert batch[k].frame_twist == alone[k].frame_twist
    rollout.close()


def test_a_world_that_tips_over_fails_alone() -> None:
    worlds = _worlds(2)
    worlds[1].data.qpos[3:7] = (np.cos(0.5), np.sin(0.5), 0.0, 0.0)  # 57 degrees of roll
    frames = step_worlds(BatchRollout(worlds), [0, 1], 125)
    assert isinstance(frames[1], PhysicsFailure) and "tilted" in str(frames[1])
    assert len(frames[0]) == 15 and np.isfinite(frames[0].qpos).all()


@pytest.mark.parametrize("threads", [1, 2])
def test_a_world_whose_simulation_diverges_fails_alone_as_it_does_alone(threads) -> None:
    """MuJoCo's warnings end the diverging world's step with the failure its own step raises; the
    world beside it steps on as it steps alone."""
    worlds, alone = _worlds(3), _worlds(3)
    for group in (worlds, alone):
        group[1].data.qvel[:] = 1e20  # MuJoCo resets the state, with a warning
    rollout = BatchRollout(worlds, threads)
    frames = step_worlds(rollout, [0, 1, 2], 125)
    rollout.close()
    with pytest.raises(PhysicsFailure) as raised:
        alone[1].step(125)
    assert isinstance(frames[1], PhysicsFailure) and "MuJoCo: Physics state is invalid" in str(frames[1])
    assert str(frames[1]) == str(raised.value)
    for k in (0, 2):
        alone[k].step(125)
        assert not isinstance(frames[k], PhysicsFailure) and worlds[k].data.time == alone[k].data.time
        assert np.array_equal(worlds[k].data.qpos, alone[k].data.qpos)
