"""The drive plans of a batch (omniq.sim.planning): each world's plan and drive state are those of
its own `plan_steps`, bit for bit, over many periods of random commands, resets and latencies."""

from __future__ import annotations

import copy
from types import SimpleNamespace

import numpy as np
import pytest

from omniq.sim.faults import CommandDelay
from omniq.sim.lag import lag_for
from omniq.sim.physics import OmniPhysics
from omniq.sim.planning import chunk_schedule, plan_worlds
from omniq.sim.stepping import plan_steps


def _drives(physics: OmniPhysics, delays: list[int], ramp) -> list[SimpleNamespace]:
    """Drives of one model (what planning reads of a world), each with its own ctrl and delay."""
    return [
        SimpleNamespace(
            model=physics.model,
            data=SimpleNamespace(ctrl=np.zeros(physics.model.nu)),
            ramp=copy.deepcopy(ramp),
            delay=CommandDelay(steps),
            ik=physics.ik,
            twist_command=np.zeros(3),
            wheel_actuators=physics.wheel_actuators,
            frame_substeps=physics.frame_substeps,
            ramp_substeps=physics.ramp_substeps,
            since_frame=0,
        )
        for steps in delays
    ]


def _same_drive(a: SimpleNamespace, b: SimpleNamespace) -> None:
    assert a.since_frame == b.since_frame and a.ramp.current_floats == b.ramp.current_floats
    assert a.delay.steps_to_release() == b.delay.steps_to_release() and a.delay.idle == b.delay.idle
    assert np.array_equal(a.delay.applied, b.delay.applied)


@pytest.mark.parametrize("ramp", ["bang", "lag"])
def test_a_batchs_plans_are_each_worlds_own(ramp: str) -> None:
    physics = OmniPhysics.load()
    model = physics.ramp if ramp == "bang" else lag_for(0.5, 3.0, 0.5, np.pi / 4)
    delays = [0, 0, 5, 5, 3, 40, 130, 0]  # no latency; 20 ms; 12 ms; longer than a period
    batch, alone = _drives(physics, delays, model), _drives(physics, delays, model)
    rng = np.random.default_rng(11)
    seen = {"frames": 0, "moved": 0, "settled": 0}
    for _ in range(120):
        nstep = int(rng.choice([125, 125, 1, 7, 33, 250]))
        which = sorted(rng.choice(len(delays), size=int(rng.integers(1, len(delays) + 1)), replace=False))
        for i in which:
            roll, drawn = rng.random(), rng.uniform(-0.5, 0.5, 3)
            for drive in (batch[i], alone[i]):
                if roll < 0.08:  # a reset, as `stop_drive`
                    drive.ramp.reset(), drive.delay.reset()
                    drive.twist_command, drive.since_frame, drive.data.ctrl[:] = np.zeros(3), 0, 0.0
                if roll < 0.8:  # a new decision (else the command is kept: the ramp settles)
                    twist = np.array([0.5, -0.25, 0.0]) if roll < 0.4 else drawn
                    drive.twist_command = drive.ik.saturate(twist)
                    drive.delay.push(drive.twist_command)
        plans = plan_worlds([batch[i] for i in which], nstep)
        for i, plan in zip(which, plans):
            expected = plan_steps(alone[i], nstep)
            np.testing.assert_array_equal(plan.ctrl, expected.ctrl, strict=True)
            assert plan.frame_steps == expected.frame_steps
            assert plan.frame_twists == expected.frame_twists
            assert plan.frame_settled == expected.frame_settled
            _same_drive(batch[i], alone[i])
            for drive in (batch[i], alone[i]):
                drive.data.ctrl[:] = plan.ctrl[-1]
            seen["frames"] += len(plan.frame_steps)
            seen["moved"] += not np.array_equal(plan.ctrl[0], plan.ctrl[-1])
            seen["settled"] += sum(plan.frame_settled)
    assert min(seen.values()) > 50  # ramps moved, settled and were seen at many frames


def test_the_chunks_end_at_frames_releases_and_ramp_periods() -> None:
    schedule = chunk_schedule(20, 8, 4, 5, (2, 9))
    assert schedule.lengths == (2, 1, 4, 2, 2, 4, 4, 1)
    assert schedule.starts.tolist() == [0, 2, 3, 7, 9, 11, 15, 19]
    assert schedule.frames.tolist() == [1, 4, 6] and schedule.frame_steps == (3, 11, 19)
    assert schedule.releases == (0, 3) and schedule.since_frame == 1
