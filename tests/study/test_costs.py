"""`omniq bench --cost job|engine|workers|ray` (omniq.study.costs, omniq.study.run.ray_cost): what the
study engine costs, read from a job's record, `Rollout.cpu_seconds` and the engine's `RunSummary`, no
monkeypatching; the former experiments/ scripts physics_cost, study_efficiency, worker_speedup and
ray_overhead."""

from __future__ import annotations

import importlib.util

import pytest

from omniq.cli import main
from omniq.study import costs
from omniq.study.base.jobspec import JobSpec
from omniq.task.env import TaskConfig
from omniq.task.evaluation import TestSet
from omniq.task.training import TrainingConfig

ONE_TARGET = (TestSet("one", ((0.6, 0.0),)),)


def tiny(method: str = "conventional", seed: int = 0, log: bool = False) -> JobSpec:
    """A policy job of seconds: 1 curriculum episode, no continuation, one target."""
    training = TrainingConfig(method=method, seed=seed, max_episodes=1, continuation_episodes=0)
    return JobSpec(method, seed, TaskConfig(), ONE_TARGET, training, None, log)


def test_a_job_cost_splits_the_job_into_mujoco_and_the_rest() -> None:
    cost = costs.job_cost(bare_seconds=0.2, spec=tiny())
    assert cost.physics_steps > 0 and not cost.log
    assert 0 < cost.mj_step_share_of_job < 1  # learning, goal checks: not all of it is MuJoCo
    assert cost.in_job_mj_step_steps_per_s > cost.job_steps_per_s > 0
    assert cost.motion_cost == round(cost.bare_steps_per_s / cost.in_job_mj_step_steps_per_s, 3)
    assert set(cost.as_dict()) >= {"physics_steps", "mj_step_share_of_job", "motion_cost", "bare_drift"}


def test_a_study_cost_is_the_engine_summary_of_a_fresh_store() -> None:
    specs = [tiny(seed=0), tiny(seed=1)]
    cost = costs.study_cost("two", specs, workers=1, bare_seconds=0.2)
    assert (cost.run, cost.workers, cost.computed) == ("two", 1, 2)  # fresh: nothing reused
    assert cost.physics_steps > 0 and cost.wall_time_s > 0 and cost.speedup is None
    physics_bound = cost.physics_steps / cost.bare_steps_per_s / cost.wall_time_s
    # the summary rounds wall_time_s to 0.01 s, the rates to 0.1 and the efficiency to 4 decimals
    rounding = physics_bound * (0.005 / cost.wall_time_s + 0.05 / cost.bare_steps_per_s) + 5e-5
    assert abs(cost.efficiency - physics_bound) <= rounding * 1.001
    again = costs.study_cost("two", specs, workers=1, bare_seconds=0.2)
    assert again.computed == 2 and again.physics_steps == cost.physics_steps  # the store did not stay


def test_the_engine_cost_runs_six_small_jobs() -> None:
    specs = costs.engine_specs()
    assert len(specs) == 6 and {s.label for s in specs} == {"conventional", "fuzzy", "fql"}
    assert {s.training.max_episodes for s in specs} == {15} and len(specs[0].test_sets) == 1


def test_the_cost_options_are_refused_in_one_line(capsys) -> None:
    for argv in (["--cost", "engine", "--workers", "0"], ["--cost", "workers", "--seeds", "11"]):
        with pytest.raises(SystemExit) as exited:
            main(["bench", *argv])
        assert exited.value.code == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.slow
def test_ray_cost_times_a_private_instance(capsys) -> None:
    if importlib.util.find_spec("ray") is None:
        pytest.skip("the ray extra is not installed")
    assert main(["bench", "--cost", "ray", "--workers", "1"]) == 0
    import json

    (line,) = capsys.readouterr().out.splitlines()
    cost = json.loads(line)
    assert cost["cpus"] == 1 and cost["start_up_s"] > 0 and cost["per_task_in_flight_ms"] > 0
