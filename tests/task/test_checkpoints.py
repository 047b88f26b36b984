"""Checkpoints by experience (omniq.task.checkpoints): exactly every K control steps, on a copy of the
greedy policy in its own environments, leaving training bit-identical; curve.json in the policy folder."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from omniq.errors import OmniqError
from omniq.sim.faults import Faults
from omniq.sim.physics import OmniPhysics
from omniq.task.checkpoints import Checkpoints, load_curve
from omniq.task.env import TaskConfig
from omniq.task.evaluation import evaluate
from omniq.task.target_sets import shipped_generated_sets
from omniq.task.trainer import train
from omniq.task.training import CURVE_FILE, CurvePoint, TrainingConfig, load_policy, save_policy

# Short target time limits keep every episode and every checkpoint run a few simulated seconds long.
FAST = TaskConfig(target_time_limit=4.0)
TINY = TrainingConfig(method="fuzzy", seed=5, max_episodes=4, continuation_episodes=1, task=FAST)
NOISY = replace(TINY, task=replace(FAST, faults=Faults(sensor_noise_m=0.02, sensor_noise_deg=2.0)))


@pytest.mark.parametrize("config", [TINY, NOISY], ids=["noiseless", "sensor-noise"])
def test_checkpoints_leave_the_training_bit_identical(config: TrainingConfig) -> None:
    plain = train(config)
    checked = train(replace(config, checkpoint_every=5, checkpoint_sets=1))
    np.testing.assert_array_equal(plain.q, checked.q)
    np.testing.assert_array_equal(plain.curriculum_q, checked.curriculum_q)
    assert plain.history == checked.history  # every episode's steps, return and exploration
    assert np.any(plain.q != 0)
    assert plain.curve is None and len(checked.curve) >= 3
    assert checked.checkpoint_steps > 0


def test_a_point_falls_at_every_multiple_of_k_mid_episode_too() -> None:
    every = 4
    result = train(replace(TINY, checkpoint_every=every, checkpoint_sets=1))
    steps = np.cumsum([h.steps for h in result.history])  # control steps at the end of each episode
    total, period = int(steps[-1]), FAST.control_period
    assert [p.control_steps for p in result.curve] == list(range(every, total + 1, every))
    for point in result.curve:
        episode = point.episode
        before = int(steps[episode - 1]) if episode else 0
        assert before < point.control_steps <= steps[episode]  # in the episode it names
        assert point.sim_seconds == pytest.approx(point.control_steps * period)
        assert 0.0 <= point.score <= 1.0 and 0.0 <= point.success <= 1.0
    assert any(p.control_steps not in steps for p in result.curve)  # some fell mid-episode


def test_the_last_checkpoint_measures_the_policy_training_ended_with() -> None:
    """K = the whole training's control steps: one point, which must be the trained policy's score on
    the validation sets, evaluated apart with the same noise seed; the steps counted are its steps."""
    config = replace(NOISY, max_episodes=6, continuation_episodes=0)
    plain = train(config)
    total = sum(h.steps for h in plain.history)
    checked = train(replace(config, checkpoint_every=total, checkpoint_sets=2))
    [point] = checked.curve
    assert point.control_steps == total and point.episode == len(plain.history) - 1
    agent = checked.config.agent()
    agent.q[:] = plain.q
    before = OmniPhysics.steps_taken
    sets = shipped_generated_sets("validation")[:2]
    results = [evaluate(agent, s, task=config.task, seed=config.seed) for s in sets]
    assert OmniPhysics.steps_taken - before == checked.checkpoint_steps
    assert point.score == pytest.approx(np.mean([r.sct for r in results]), abs=1e-6)
    reached = sum(r.reached for r in results) / sum(r.targets for r in results)
    assert point.success == pytest.approx(reached, abs=1e-6)


def test_curve_json_belongs_to_the_policy_folder(tmp_path) -> None:
    result = train(replace(TINY, checkpoint_every=8, checkpoint_sets=1))
    folder = save_policy(result, tmp_path / "policy")
    points = load_curve(folder)
    assert [p.control_steps for p in points] == [p.control_steps for p in result.curve]
    assert all(isinstance(p, CurvePoint) for p in points)
    raw = json.loads((folder / CURVE_FILE).read_text())
    assert sorted(raw[0]) == ["control_steps", "episode", "score", "sim_seconds", "success"]
    policy = load_policy(folder)
    assert policy.metadata["checkpoint_physics_steps"] == result.checkpoint_steps
    assert policy.config.checkpoint_every == 8
    curriculum = result.curriculum_only()  # the points taken during the curriculum
    curriculum_episodes = sum(h.phase == "curriculum" for h in result.history)
    assert all(p.episode < curriculum_episodes for p in curriculum.curve)
    plain = save_policy(train(TINY), tmp_path / "plain")
    assert not (plain / CURVE_FILE).exists()
    with pytest.raises(OmniqError, match="not found"):
        load_curve(plain)
    (folder / CURVE_FILE).write_text('[{"control_steps": 1.5}]')
    with pytest.raises(OmniqError, match="point 1"):
        load_curve(folder)


def test_checkpoint_settings_are_checked() -> None:
    for bad in ({"checkpoint_every": 0}, {"checkpoint_every": True}, {"checkpoint_sets": 17}):
        with pytest.raises(OmniqError, match="checkpoint"):
            replace(TINY, **bad)
    assert TrainingConfig.from_dict(replace(TINY, checkpoint_every=9).to_dict()).checkpoint_every == 9


def test_checkpoints_enter_a_jobs_identity_only_when_set() -> None:
    from omniq.study.design.study import StudyConfig

    spec = StudyConfig().specs()[0]
    assert "checkpoint_every" not in spec.identity()["training"]
    assert "checkpoint_sets" not in spec.identity()["training"]
    assert "checkpoint_first_set" not in spec.identity()["training"]  # without checkpoints, nothing
    checked = replace(spec, training=replace(spec.training, checkpoint_every=500))
    assert checked.key != spec.key and checked.identity()["training"]["checkpoint_every"] == 500


def test_train_checkpoint_every_writes_curve_json(tmp_path, capsys) -> None:
    from omniq.cli import main

    out = tmp_path / "policy"
    args = ["train", "--method", "conventional", "--episodes", "3", "--continuation", "0", "--no-log"]
    every = ["--checkpoint-every", "20", "--checkpoint-sets", "1"]
    assert main([*args, *every, "--out", str(out), "--quiet"]) == 0
    steps = sum(h["steps"] for h in json.loads((out / "policy.json").read_text())["history"])
    points = load_curve(out)
    assert [p.control_steps for p in points] == list(range(20, steps + 1, 20)) and points
    assert "curve.json" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_info:
        raise SystemExit(main([*args, "--checkpoint-sets", "2", "--out", str(tmp_path / "other")]))
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--checkpoint-sets needs --checkpoint-every" in err


def test_checkpoints_at_listed_steps_fall_there_and_leave_the_training_bit_identical() -> None:
    plain = train(TINY)
    total = sum(h.steps for h in plain.history)
    at = (1, 3, 10, total + 100)  # log-spaced-like; one past the end of training never falls
    checked = train(replace(TINY, checkpoint_at=at, checkpoint_sets=1))
    np.testing.assert_array_equal(plain.q, checked.q)
    assert [p.control_steps for p in checked.curve] == [1, 3, 10]
    every = train(replace(TINY, checkpoint_every=10, checkpoint_sets=1))
    assert every.curve[0] == checked.curve[2]  # the same measurement at the same step
    for bad, message in (
        ({"checkpoint_at": (5, 5)}, "positive and increasing"),
        ({"checkpoint_at": (0,)}, "positive and increasing"),
        ({"checkpoint_at": ()}, "non-empty list"),
        ({"checkpoint_at": (5,), "checkpoint_every": 5}, "exclude each other"),
    ):
        with pytest.raises(OmniqError, match=message):
            replace(TINY, **bad)
    data = replace(TINY, checkpoint_at=at).to_dict()
    assert TrainingConfig.from_dict(json.loads(json.dumps(data))).checkpoint_at == at


def test_train_and_reproduce_take_checkpoint_at(tmp_path, capsys) -> None:
    from omniq.cli import main

    out = tmp_path / "policy"
    args = ["train", "--method", "conventional", "--episodes", "2", "--continuation", "0", "--no-log"]
    assert (
        main([*args, "--checkpoint-at", "5,20", "--checkpoint-sets", "1", "--out", str(out), "--quiet"]) == 0
    )
    assert [p.control_steps for p in load_curve(out)] == [5, 20]
    capsys.readouterr()
    for argv, message in (
        ([*args, "--checkpoint-at", "20,5"], "--checkpoint-at: must be increasing"),
        ([*args, "--checkpoint-at", "5", "--checkpoint-every", "5"], "exclude each other"),
        (["reproduce", "--dry-run", "--checkpoint-at", "x"], "--checkpoint-at: must be increasing"),
    ):
        with pytest.raises(SystemExit) as exit_info:
            raise SystemExit(main([*argv, "--out", str(tmp_path / "other")]))
        assert exit_info.value.code == 2
        err = capsys.readouterr().err.strip()
        assert message in err.splitlines()[-1], err
    assert (
        main(
            ["reproduce", "--dry-run", "--quick", "--checkpoint-at", "500,1000", "--out", str(tmp_path / "s")]
        )
        == 0
    )
    from omniq.study.design.study import StudyConfig

    spec = replace(StudyConfig(), checkpoint_at=(500, 1000)).specs()[0]
    assert spec.training.checkpoint_at == (500, 1000) and spec.identity()["training"]["checkpoint_at"] == [
        500,
        1000,
    ]
    assert "checkpoint_at" not in StudyConfig().specs()[0].identity()["training"]
    # the study's curves score on validation sets 5-8, apart from the 1-4 that omniq tune selects on
    assert (
        spec.training.checkpoint_first_set == 4 and spec.identity()["training"]["checkpoint_first_set"] == 4
    )
    sets = Checkpoints(spec.training).sets
    assert [s.name for s in sets] == [s.name for s in shipped_generated_sets("validation")[4:8]]
    assert StudyConfig(checkpoint_every=10, checkpoint_sets=16).checkpoint_first_set == 0  # all 16
