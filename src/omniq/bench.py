"""Speed measurements, apart from the tests: `omniq bench` prints them, BENCHMARKS.md records them.

Every ratio is measured in one run on one machine: bare `mj_step` of the robot model against
the full control step (ramp + IK + actuators + the physics substeps of one control period).
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from omniq.robot import OmniPhysics

CONTROL_PERIOD = 0.5  # s, the task's control period


@dataclass(frozen=True)
class Measurement:
    """One timed quantity: the best of several repeats (least disturbed by the machine)."""

    name: str
    seconds: float  # best repeat
    count: int  # physics steps (or items) per repeat

    @property
    def per_second(self) -> float:
        return self.count / self.seconds


def best_of(repeats: int, work: Callable[[], None]) -> float:
    """Wall time of the fastest of `repeats` calls of `work`."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return min(times)


def _moving_robot(model_path: str | None) -> OmniPhysics:
    physics = OmniPhysics.load(model_path)
    physics.place_robot()
    physics.command_twist(np.array([0.3, 0.2, 0.4]))
    physics.step(500)  # ramp settled, rollers in contact: a representative state
    return physics


def bench_control_loop(model_path: str | None = None, periods: int = 40, repeats: int = 5) -> list[Measurement]:
    """Bare mj_step vs the full control step, each over `periods` control periods."""
    physics = _moving_robot(model_path)
    model, data = physics.model.ptr, physics.data.ptr
    substeps = int(round(CONTROL_PERIOD / model.opt.timestep))
    total = periods * substeps
    state = physics.get_state().copy()

    def bare_single() -> None:
        physics.set_state(state)
        for _ in range(total):
            mujoco.mj_step(model, data)

    def bare_batched() -> None:
        physics.set_state(state)
        mujoco.mj_step(model, data, total)

    commands = np.random.default_rng(0).uniform(-1, 1, size=(periods, 3)) * [0.5, 0.5, np.pi / 4]

    def control() -> None:
        physics.set_state(state)
        physics.ramp.reset()
        for command in commands:  # a new command every period: the ramp is always working
            physics.command_twist(command)
            physics.step(substeps)

    return [
        Measurement("bare mj_step, one call per step", best_of(repeats, bare_single), total),
        Measurement("bare mj_step, nstep per call", best_of(repeats, bare_batched), total),
        Measurement("control step (ramp + IK + actuators + physics)", best_of(repeats, control), total),
    ]


def bench_ik(model_path: str | None = None, repeats: int = 5, count: int = 200) -> list[Measurement]:
    """Cost of one mink QP solve against the precomputed linear map."""
    physics = OmniPhysics.load(model_path)
    twist = np.array([0.3, -0.2, 0.5])

    def solve() -> None:
        for _ in range(count):
            physics.ik.solve(twist)

    def matrix() -> None:
        for _ in range(count):
            physics.ik.saturate(twist)
            physics.ik.wheel_speeds(twist)

    return [
        Measurement("IK: one mink QP solve", best_of(repeats, solve), count),
        Measurement("IK: precomputed map + saturation", best_of(repeats, matrix), count),
    ]


def report(model_path: str | None = None) -> str:
    """Run the benchmarks and format them as Markdown."""
    loop = bench_control_loop(model_path)
    ik = bench_ik(model_path)
    bare = loop[0]
    lines = [
        f"machine: {platform.machine()} {platform.processor() or ''}, python {platform.python_version()},"
        f" mujoco {mujoco.__version__}",
        "",
        "| measurement | steps/s | us per step |",
        "|---|---:|---:|",
    ]
    for m in loop:
        lines.append(f"| {m.name} | {m.per_second:,.0f} | {1e6 / m.per_second:.1f} |")
    control = loop[2]
    lines += [
        "",
        f"control-loop overhead over bare one-call-per-step physics: {control.seconds / bare.seconds - 1:+.1%}",
        f"control-loop overhead over bare nstep physics: {control.seconds / loop[1].seconds - 1:+.1%}",
        "",
        "| IK | us per call |",
        "|---|---:|",
    ]
    for m in ik:
        lines.append(f"| {m.name} | {1e6 / m.per_second:.1f} |")
    return "\n".join(lines)
