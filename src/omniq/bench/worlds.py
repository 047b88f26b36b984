"""World-steps per second of a batch of robots on one backend (`omniq bench --backend B --worlds N`).

N robots of the model, each driving one of the study's Table IV actions (world i the action i mod 6),
step in one batch (`omniq.sim.batch.batch_rollout`: on MuJoCo Warp one lockstep batch on the device)
a control period at a time through `step_worlds`, the call the batched task makes. The first period
is timed apart: on Warp it loads (and, with an empty kernel cache, compiles) the kernels. The rate
counts every world's physics steps: N x steps / wall seconds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from omniq.sim.backends import Backend
from omniq.sim.batch import batch_rollout, step_worlds
from omniq.sim.physics import OmniPhysics

CONTROL_PERIOD = 0.5  # s, the task's control period
_ACTIONS = np.array(
    [[0.5, 0, 0], [-0.5, 0, 0], [0, 0.5, 0], [0, -0.5, 0], [0, 0, np.pi / 4], [0, 0, -np.pi / 4]]
)


@dataclass(frozen=True)
class WorldRate:
    """How fast one batch of worlds stepped."""

    backend: str  # e.g. "c" or "warp (cuda)"
    worlds: int
    steps: int  # physics steps of each world, timed
    seconds: float  # wall time of those steps
    first_period_s: float  # wall time of the first control period (Warp: loading the kernels)

    @property
    def world_steps_per_s(self) -> float:
        """Physics steps of all the worlds per wall-clock second."""
        return self.worlds * self.steps / self.seconds

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {
            "backend": self.backend,
            "worlds": self.worlds,
            "steps": self.steps,
            "seconds": self.seconds,
            "world_steps_per_s": self.world_steps_per_s,
            "first_period_s": self.first_period_s,
        }

    def line(self) -> str:
        """One line of text."""
        return (
            f"{self.backend}: {self.worlds} world{'s' * (self.worlds != 1)} x {self.steps} steps in {self.seconds:.2f} s: "
            f"{self.world_steps_per_s:,.0f} world-steps/s (first period {self.first_period_s:.1f} s)"
        )


def world_rate(backend: Backend, worlds: int, periods: int = 2, model_path: str | None = None) -> WorldRate:
    """Time `periods` control periods of `worlds` robots on `backend`, after a first one."""
    robots = [OmniPhysics.load(model_path, backend=backend) for _ in range(worlds)]
    for i, robot in enumerate(robots):
        robot.place_robot()
        robot.command_twist(_ACTIONS[i % len(_ACTIONS)])
    substeps = int(round(CONTROL_PERIOD / robots[0].model.opt.timestep))
    rollout = batch_rollout(robots)
    which = list(range(worlds))
    try:
        start = time.perf_counter()
        step_worlds(rollout, which, substeps)
        first = time.perf_counter() - start
        start = time.perf_counter()
        for _ in range(periods):
            step_worlds(rollout, which, substeps)
        seconds = time.perf_counter() - start
    finally:
        rollout.close()
    OmniPhysics.steps_taken -= (periods + 1) * substeps * worlds  # measurement, not work
    return WorldRate(backend.describe(), worlds, periods * substeps, seconds, first)
