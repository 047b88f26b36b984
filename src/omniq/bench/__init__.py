"""Speed measurements, apart from the tests: `omniq bench` prints them, BENCHMARKS.md records them.

Every ratio is measured in one run on one machine: bare `mj_step` of the robot model against
the full control step (ramp + IK + actuators + the physics substeps of one control period).
"""

from __future__ import annotations

import platform
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from omniq.sim.physics import OmniPhysics
from omniq.sim.stepping import Rollout, plan_steps
from omniq.sim.steprate import moving_robot

CONTROL_PERIOD = 0.5  # s, the task's control period


@dataclass(frozen=True)
class Measurement:
    """One timed quantity: the best of several repeats (least disturbed by the machine)."""

    name: str
    seconds: float  # best repeat
    count: int  # physics steps (or items) per repeat
    timestep: float = 0.0  # s of simulated time per physics step, where it is known

    @property
    def per_second(self) -> float:
        return self.count / self.seconds

    @property
    def sim_seconds_per_s(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.per_second * self.timestep


def fastest_of(repeats: int, work: Callable[[], None]) -> float:
    """Wall time of the fastest of `repeats` calls of `work`."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return min(times)


def bench_control_loop(
    model_path: str | None = None, periods: int = 40, repeats: int = 5
) -> list[Measurement]:
    """Bare mj_step vs the full control step, each over `periods` control periods."""
    physics = moving_robot(model_path)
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
        Measurement("bare mj_step, one call per step", fastest_of(repeats, bare_single), total),
        Measurement("bare mj_step, nstep per call", fastest_of(repeats, bare_batched), total),
        Measurement("control step (ramp + IK + actuators + physics)", fastest_of(repeats, control), total),
    ]


def study_controls(periods: int = 16, seed: int = 1) -> np.ndarray:
    """Wheel controls, one per physics step, of the shipped robot driving a random Table IV action
    every control period through the ramp and the IK: a study's kind of motion, to time models on."""
    actions = np.array(
        [[0.5, 0, 0], [-0.5, 0, 0], [0, 0.5, 0], [0, -0.5, 0], [0, 0, np.pi / 4], [0, 0, -np.pi / 4]]
    )
    physics = OmniPhysics.load()
    physics.place_robot()
    substeps = int(round(CONTROL_PERIOD / physics.model.opt.timestep))
    rng = np.random.default_rng(seed)
    rollout = Rollout(physics.model.ptr, physics.data.ptr)
    controls = []
    for _ in range(periods):
        physics.command_twist(actions[rng.integers(len(actions))])
        controls.append(plan_steps(physics, substeps).ctrl)  # what `step` would roll out
        rollout.run(controls[-1])
    return np.concatenate(controls)


def bench_models(
    paths: Sequence[str | None], controls: np.ndarray | None = None, rounds: int = 7
) -> list[Measurement]:
    """Each model (None: the shipped one) stepping the same control sequence from rest, in interleaved
    rounds (model after model, round after round: the machine's drift hits every model alike), each
    the best of `rounds`. One rollout per run: MuJoCo's own cost, without Python per step."""
    controls = study_controls() if controls is None else controls
    runs = []
    for path in paths:
        physics = OmniPhysics.load(path)
        physics.place_robot()
        runs.append((physics, physics.get_state().copy(), Rollout(physics.model.ptr, physics.data.ptr)))
    best = [float("inf")] * len(runs)
    for _ in range(rounds):
        for i, (physics, state, rollout) in enumerate(runs):
            physics.set_state(state)
            start = time.perf_counter()
            rollout.run(controls)
            best[i] = min(best[i], time.perf_counter() - start)
    return [
        Measurement(Path(p.xml_path).name, seconds, len(controls), p.model.opt.timestep)
        for (p, _, _), seconds in zip(runs, best)
    ]


def bench_environment(
    model_path: str | None = None, periods: int = 30, repeats: int = 5
) -> list[Measurement]:
    """A whole dm_control environment step (ramp + IK + physics + a goal check every physics frame +
    observation + reward) against the same number of bare one-call-per-step mj_steps."""
    from omniq.task.env import make_env

    env = make_env(targets=[(1.9, 1.9)], model=model_path)  # never reached by the commands below
    model, data = env.physics.model.ptr, env.physics.data.ptr
    substeps = int(round(CONTROL_PERIOD / model.opt.timestep))
    commands = np.random.default_rng(2).uniform(-1, 1, size=(periods, 3)) * [0.2, 0.2, 1.0]
    env_times, bare_times = [], []
    for _ in range(repeats):
        env.reset()
        start = time.perf_counter()
        for command in commands:
            if env.step(command).last():
                raise RuntimeError("the benchmark episode ended early")
        env_times.append(time.perf_counter() - start)
        start = time.perf_counter()
        for _ in range(periods * substeps):
            mujoco.mj_step(model, data)
        bare_times.append(time.perf_counter() - start)
    total = periods * substeps
    return [
        Measurement("bare mj_step, one call per step (same run)", min(bare_times), total),
        Measurement(
            "environment step (task, goal check per frame, observation, reward)", min(env_times), total
        ),
    ]


def bench_logging(model_path: str | None = None, periods: int = 120, repeats: int = 3) -> dict[str, float]:
    """The control loop with and without the MCAP logger; log bytes per simulated minute."""
    from omniq.logs import EpisodeLogWriter, StepRecord

    physics = moving_robot(model_path)
    substeps = int(round(CONTROL_PERIOD / physics.model.opt.timestep))
    state = physics.get_state().copy()
    commands = np.random.default_rng(1).uniform(-1, 1, size=(periods, 3)) * [0.5, 0.5, np.pi / 4]
    xml = physics.model_xml()
    n_states = 16

    def loop(writer: EpisodeLogWriter | None) -> None:
        physics.set_state(state)
        physics.ramp.reset()
        observer = (lambda p: writer.frame(p.data.ptr)) if writer else None
        if observer:
            physics.frame_observers.append(observer)
        for step, command in enumerate(commands):
            physics.command_twist(command)
            physics.step(substeps)
            if writer:
                writer.step(
                    StepRecord(
                        time=physics.data.time,
                        episode=0,
                        step=step,
                        qpos=physics.data.qpos.copy(),
                        qvel=physics.data.qvel.copy(),
                        wheel_command=physics.wheel_commands(),
                        twist_command=physics.twist_command,
                        distance=1.0,
                        angle=0.5,
                        base_pose=physics.base_pose(),
                        target=physics.target_xy(),
                        memberships=np.full(n_states, 1 / n_states),
                        weights=np.full(n_states, 1 / n_states),
                        dominant_state=1,
                        dominant_action=0,
                        reward=-1.0,
                    )
                )
        if observer:
            physics.frame_observers.remove(observer)

    def logged() -> None:
        with EpisodeLogWriter(Path(folder) / "bench.mcap", physics.model.ptr, xml, {"bench": True}) as writer:
            loop(writer)

    with tempfile.TemporaryDirectory() as folder:
        # a frame observer that does nothing: the loop cost of observing alone
        physics.frame_observers.append(lambda p: None)
        plain = fastest_of(repeats, lambda: loop(None))
        physics.frame_observers.clear()
        with_log = fastest_of(repeats, logged)
        size = (Path(folder) / "bench.mcap").stat().st_size
    minutes = periods * CONTROL_PERIOD / 60.0
    return {
        "control_loop_s": plain,
        "logged_s": with_log,
        "overhead": with_log / plain - 1.0,
        "bytes_per_sim_minute": size / minutes,
        "frames_per_s": 1.0 / physics.frame_period,
    }


def bench_replay(width: int = 640, height: int = 480, frames: int = 150) -> float:
    """Replay rendering speed (frames/s) with the replay's render settings."""
    from omniq.logs.replay import FrameRenderer

    physics = moving_robot(None)
    with FrameRenderer(physics.model.ptr, width, height) as renderer:
        renderer.render(physics.data.ptr)  # GL context warm-up

        def render() -> None:
            for _ in range(frames):
                physics.step(8)
                renderer.render(physics.data.ptr)

        return frames / fastest_of(2, render)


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
        Measurement("IK: one mink QP solve", fastest_of(repeats, solve), count),
        Measurement("IK: precomputed map + saturation", fastest_of(repeats, matrix), count),
    ]


def _model_table(models: Sequence[Measurement]) -> list[str]:
    """The shipped model's rate on a study's motion and, with another model, that model's beside it."""
    lines = [
        "| model: a study's motion, one rollout (interleaved best-of rounds) | steps/s | sim s per wall s "
        "| ratio to shipped |",
        "|---|---:|---:|---:|",
    ]
    for m in models:
        ratio = m.sim_seconds_per_s / models[0].sim_seconds_per_s
        lines.append(f"| {m.name} | {m.per_second:,.0f} | {m.sim_seconds_per_s:.1f} | {ratio:.2f} |")
    return lines


def _rate(m: Measurement) -> dict[str, object]:
    return {"name": m.name, "per_second": m.per_second, "seconds": m.seconds, "count": m.count}


@dataclass(frozen=True)
class BenchResults:
    """Every measurement of `omniq bench`, from one run on one machine."""

    machine: str
    models: list[Measurement]  # the shipped model first
    loop: list[Measurement]  # bare one-call-per-step, bare nstep, the full control step, ...
    ik: list[Measurement]
    environment: list[Measurement]  # bare physics, the environment's step
    logging: dict[str, float]
    replay_fps: float | None  # None: not measured (no GL), `replay_error` says why
    replay_error: str = ""

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form (`omniq bench --json`): rates in steps (or calls) per second."""
        return {
            "machine": self.machine,
            "models": [{**_rate(m), "sim_seconds_per_s": m.sim_seconds_per_s} for m in self.models],
            "loop": [_rate(m) for m in self.loop],
            "control_loop_overhead": self.loop[2].seconds / self.loop[0].seconds - 1,
            "control_loop_overhead_nstep": self.loop[2].seconds / self.loop[1].seconds - 1,
            "ik": [_rate(m) for m in self.ik],
            "environment": [_rate(m) for m in self.environment],
            "environment_overhead": self.environment[1].seconds / self.environment[0].seconds - 1,
            "logging": dict(self.logging),
            "replay_fps": self.replay_fps,
            "replay_error": self.replay_error,
        }


def measure(model_path: str | None = None) -> BenchResults:
    """Run every benchmark (the shipped model's, and `model_path`'s beside it where given)."""
    machine = (
        f"{platform.machine()} {platform.processor() or ''}, python {platform.python_version()}, "
        f"mujoco {mujoco.__version__}"
    )
    models = bench_models([None] if model_path is None else [None, model_path])
    loop, ik = bench_control_loop(model_path), bench_ik(model_path)
    environment, logging = bench_environment(model_path), bench_logging(model_path)
    try:
        fps, error = bench_replay(), ""
    except Exception as exc:  # no GL available: report it rather than fail the other figures
        fps, error = None, f"{type(exc).__name__}: {exc}"
    return BenchResults(machine, models, loop, ik, environment, logging, fps, error)


def report(results: BenchResults) -> str:
    """The benchmarks as Markdown (for BENCHMARKS.md)."""
    loop, bare = results.loop, results.loop[0]
    lines = [f"machine: {results.machine}", "", *_model_table(results.models), ""]
    lines += ["| measurement | steps/s | us per step |", "|---|---:|---:|"]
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
    for m in results.ik:
        lines.append(f"| {m.name} | {1e6 / m.per_second:.1f} |")
    bare_env, environment = results.environment
    lines += [
        "",
        "| measurement | steps/s | us per step |",
        "|---|---:|---:|",
        f"| {bare_env.name} | {bare_env.per_second:,.0f} | {1e6 / bare_env.per_second:.1f} |",
        f"| {environment.name} | {environment.per_second:,.0f} | {1e6 / environment.per_second:.1f} |",
        "",
        f"environment-step overhead over bare physics: {environment.seconds / bare_env.seconds - 1:+.1%}",
    ]
    logging = results.logging
    lines += [
        "",
        f"MCAP logging ({logging['frames_per_s']:.2f} Hz physics frames + /tf, control-rate /state): "
        f"{logging['overhead']:+.1%} over the same control loop without logging; "
        f"{logging['bytes_per_sim_minute'] / 1e6:.2f} MB per simulated minute",
    ]
    if results.replay_fps is not None:
        lines.append(
            f"replay rendering 640x480 (shadows, reflections, multisampling off): {results.replay_fps:.0f} frames/s"
        )
    else:
        lines.append(f"replay rendering: not measured ({results.replay_error})")
    return "\n".join(lines)
