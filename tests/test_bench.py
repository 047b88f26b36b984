"""`omniq bench`: its measurements as Markdown and as JSON, and `--cost` (omniq.bench.costs): trainings'
costs read from the counters the code keeps (`Rollout.cpu_seconds`, `Checkpoints.seconds_taken`,
`OmniPhysics.steps_taken`), no monkeypatching."""

from __future__ import annotations

import json

import pytest

from omniq.bench import costs
from omniq.cli import main
from omniq.sim.stepping import Rollout
from omniq.task.checkpoints import Checkpoints
from omniq.task.training import TrainingConfig

CONTROL_PERIOD_STEPS = 125  # physics steps a control step (0.5 s at 4 ms)


def test_budget_cost_tells_the_checkpoints_from_training() -> None:
    config = TrainingConfig(method="conventional", budget_steps=20, checkpoint_every=10, checkpoint_sets=1)
    before = Checkpoints.seconds_taken
    cost = costs.budget_cost(config, study_budget=200, study_every=10, seeds=1, workers=1)
    assert cost.control_steps == 20 and cost.checkpoints == 2
    assert cost.training_physics_steps == 20 * CONTROL_PERIOD_STEPS  # the checkpoints' steps apart
    assert cost.checkpoint_physics_steps > 0 and Checkpoints.seconds_taken > before
    # 10 x the training's steps a job, 20 checkpoints at 4 sets (4 x this one's 1), the evaluation
    per_checkpoint = cost.checkpoint_physics_steps / 2 * 4
    job = 10 * cost.training_physics_steps + 20 * per_checkpoint + costs.EVALUATION_STEPS
    assert cost.study_physics_steps_per_job == round(job) and cost.study_physics_steps == round(5 * job)


def test_mujoco_share_counts_the_rollouts_of_single_and_batched_training(capsys) -> None:
    before = Rollout.cpu_seconds
    assert main(["bench", "--cost", "batch", "--worlds", "2", "--budget", "4"]) == 0
    assert Rollout.cpu_seconds > before
    runs = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["run"] for r in runs] == ["train, 2 seeds one by one", "train_batch, 2 worlds"]
    assert all(
        r["physics_steps"] >= 2 * 4 * CONTROL_PERIOD_STEPS and 0 < r["mujoco_share"] <= 1 for r in runs
    )
    with pytest.raises(SystemExit) as refused:
        main(["bench", "--cost", "batch", "--worlds", "2,0"])
    assert refused.value.code == 2
    assert "--worlds" in capsys.readouterr().err


def test_bench_json_and_markdown_are_the_same_measurements() -> None:
    from omniq.bench import BenchResults, Measurement, report

    def rate(name: str, per_second: float) -> Measurement:
        return Measurement(name, 1.0 / per_second * 1000, 1000, 0.004)

    loop = [rate("bare mj_step", 40_000), rate("bare nstep", 50_000), rate("control step", 32_000)]
    results = BenchResults(
        "x86_64, python 3.11, mujoco 3",
        [rate("shipped", 40_000), rate("other", 20_000)],
        loop,
        [rate("IK", 1e6)],
        [rate("bare physics", 40_000), rate("environment step", 30_000)],
        {"frames_per_s": 25.0, "overhead": 0.1, "bytes_per_sim_minute": 2e6},
        None,
        "GLError: no display",
    )
    text, data = report(results), results.as_dict()
    assert "| other | 20,000 | 80.0 | 0.50 |" in text  # half the shipped model's rate
    assert "control-loop overhead over bare one-call-per-step physics: +25.0%" in text
    assert data["control_loop_overhead"] == pytest.approx(0.25)
    assert data["environment_overhead"] == pytest.approx(40 / 30 - 1)
    assert "replay rendering: not measured (GLError: no display)" in text and data["replay_fps"] is None
    assert json.loads(json.dumps(data))["models"][1]["sim_seconds_per_s"] == pytest.approx(80.0)


def test_training_cost_counts_a_training_and_its_checkpoints_apart() -> None:
    config = TrainingConfig(method="fuzzy", budget_steps=12, checkpoint_every=6, checkpoint_sets=1)
    cost = costs.training_cost("fuzzy", config)
    assert (cost.control_steps, cost.checkpoints) == (12, 2)
    assert cost.training_physics_steps == 12 * CONTROL_PERIOD_STEPS and cost.checkpoint_physics_steps > 0
    assert cost.last_point is not None and cost.last_point["control_steps"] == 12
