"""The smooth actuator (`--ramp lag`, omniq.sim.lag): a first-order lag whose unit step settles in the
bang-bang ramp's time; it drives differently from the default, trains the same alone and batched,
and enters a job's key only when chosen."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from omniq.cli import main
from omniq.errors import ConfigError
from omniq.sim.kinematics import TwistRamp
from omniq.sim.lag import SNAP, TwistLag, lag_for, make_ramp
from omniq.task.batch_training import train_batch
from omniq.task.env import TaskConfig, task_ramp
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig


def test_a_unit_step_settles_in_the_bang_ramps_time() -> None:
    task = TaskConfig()
    bang, lag = TwistRamp(task.linear_accel, task.angular_accel), task_ramp(replace(task, ramp="lag"))
    assert isinstance(lag, TwistLag) and lag.linear_tau == pytest.approx(0.25)
    unit, dt = (task.max_speed, 0.0, 0.0), 0.004
    bang_time = task.max_speed / task.linear_accel  # 1 s
    for _ in range(round(bang_time / dt)):
        bang.advance_floats(unit, dt)
        lag.advance_floats(unit, dt)
    assert bang.settled(unit)
    assert lag.current_floats[0] == pytest.approx(task.max_speed * (1 - math.exp(-4)))  # within 2 %
    assert abs(lag.current_floats[0] - task.max_speed) < 0.02 * task.max_speed
    # a small change is followed gradually, not at full acceleration
    small = (task.max_speed * 0.9, 0.0, 0.0)
    before = lag.current_floats[0]
    step = lag.advance_floats(small, dt)[0] - before
    assert abs(step) < task.linear_accel * dt
    for _ in range(5000):
        lag.advance_floats(small, dt)
    assert lag.settled(small)  # it lands on the command once within SNAP
    assert SNAP < 1e-3
    with pytest.raises(ConfigError, match="ramp"):
        make_ramp("smooth", 0.5, 3.0, 0.5, 0.785)
    with pytest.raises(ConfigError, match="ramp"):
        TaskConfig(ramp="smooth")
    assert lag_for(0.5, 3.0, 0.5, math.pi / 4).angular_tau == pytest.approx(math.pi / 4 / 12)


def test_drive_ramp_lag_drives_differently_from_the_default(capsys) -> None:
    runs = {}
    for ramp in ("bang", "lag"):
        assert main(["drive", "--vx", "0.3", "--seconds", "1", "--ramp", ramp, "--no-log", "--json"]) == 0
        runs[ramp] = json.loads(capsys.readouterr().out)
    assert runs["bang"]["commanded_displacement"]["x"] != pytest.approx(
        runs["lag"]["commanded_displacement"]["x"]
    )
    assert runs["bang"]["displacement"]["x"] != pytest.approx(runs["lag"]["displacement"]["x"], abs=1e-3)
    with pytest.raises(SystemExit) as exit_info:
        main(["drive", "--vx", "0.3", "--ramp", "smooth"])
    assert exit_info.value.code == 2


def test_the_lag_trains_the_same_alone_and_batched_and_not_as_the_bang() -> None:
    task = TaskConfig(target_time_limit=4.0, ramp="lag")
    configs = [
        TrainingConfig(method="fuzzy", seed=s, max_episodes=3, task=task, budget_steps=24 + s) for s in (0, 1)
    ]
    batched = train_batch(configs)
    for config, result in zip(configs, batched):
        alone = train(config)
        np.testing.assert_array_equal(alone.q, result.q)
        assert alone.history == result.history
    bang = train(replace(configs[0], task=replace(task, ramp="bang")))
    assert [h.steps for h in bang.history] != [h.steps for h in batched[0].history] or not np.array_equal(
        bang.q, batched[0].q
    )


def test_the_ramp_enters_a_jobs_key_only_when_not_the_default() -> None:
    from omniq.study.design.study import StudyConfig

    spec = StudyConfig().specs()[0]
    assert "ramp" not in spec.identity()["task"] and "ramp" not in spec.identity()["training"]["task"]
    lag = replace(
        spec,
        task=replace(spec.task, ramp="lag"),
        training=replace(spec.training, task=replace(spec.task, ramp="lag")),
    )
    assert lag.key != spec.key and lag.identity()["task"]["ramp"] == "lag"
    assert replace(spec, task=replace(spec.task, ramp="bang")).key == spec.key


def test_the_actuator_sweep_compares_both_ramps_at_15_seeds_a_method() -> None:
    from pathlib import Path

    from omniq.study.design.sweep import load_sweep

    spec = load_sweep(Path(__file__).parents[2] / "experiments" / "sweeps" / "actuator_smoothness.json")
    ramps = {}
    for cell in spec.cells():
        jobs, _ = spec.cell_specs(cell)
        ramps[cell.label] = {s.task.ramp for specs in jobs.values() for s in specs}
        assert set(jobs) == {"conventional", "fuzzy"} and all(len(s) == 15 for s in jobs.values())
    assert sorted(ramps.values(), key=str) == [{"bang"}, {"lag"}]
