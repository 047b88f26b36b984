"""A training budget in control steps (TrainingConfig.budget_steps): the curriculum until its cap or
the budget, then random-target episodes until exactly the budget; the same seed, the same Q table."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from omniq.errors import OmniqError
from omniq.task.env import TaskConfig
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig

# Short target time limits keep every episode a few control steps long (at most 9).
FAST = TaskConfig(target_time_limit=4.0)
TINY = TrainingConfig(method="fuzzy", seed=5, max_episodes=4, continuation_episodes=1, task=FAST)


def _steps(result) -> int:
    return sum(h.steps for h in result.history)


def test_a_budget_inside_the_curriculum_stops_it_at_exactly_n_steps_mid_episode() -> None:
    plain = train(replace(TINY, max_episodes=50, continuation_episodes=0))
    ends = np.cumsum([h.steps for h in plain.history])
    budget = int(ends[2]) + 3  # three steps into the fourth episode
    assert plain.history[3].steps > 3
    cut = train(replace(TINY, max_episodes=50, budget_steps=budget))
    assert _steps(cut) == budget
    assert [h.phase for h in cut.history] == ["curriculum"] * 4  # no continuation: the budget is spent
    assert cut.history[:3] == plain.history[:3]  # the same training up to the budget
    assert cut.history[3].steps == 3 and not cut.history[3].reached
    np.testing.assert_array_equal(cut.q, cut.curriculum_q)
    np.testing.assert_array_equal(train(replace(cut.config)).q, cut.q)  # same seed, same Q table


def test_a_budget_beyond_the_curriculum_is_filled_with_continuation_episodes() -> None:
    plain = train(TINY)  # the 4-episode curriculum and one continuation episode
    curriculum = sum(h.steps for h in plain.history if h.phase == "curriculum")
    budget = curriculum + 40  # several continuation episodes of at most 9 steps
    result = train(replace(TINY, budget_steps=budget))
    assert _steps(result) == budget
    phases = [h.phase for h in result.history]
    assert phases[:4] == ["curriculum"] * 4 and phases.count("continuation") >= 5  # not the 1 asked
    assert result.history[:5] == plain.history[:5]  # the first continuation episode too
    np.testing.assert_array_equal(result.curriculum_q, plain.curriculum_q)
    again = train(replace(TINY, budget_steps=budget))
    np.testing.assert_array_equal(again.q, result.q)
    assert again.history == result.history
    # the policy at the end of the curriculum: what a budget of the curriculum's own steps trains
    first = result.curriculum_only()
    assert first.config.budget_steps == curriculum
    np.testing.assert_array_equal(train(first.config).q, first.q)


def test_checkpoints_fall_at_every_multiple_of_k_up_to_the_budget() -> None:
    result = train(replace(TINY, budget_steps=60, checkpoint_every=15, checkpoint_sets=1))
    assert [p.control_steps for p in result.curve] == [15, 30, 45, 60]
    assert _steps(result) == 60


def test_budget_steps_is_checked() -> None:
    for bad in (0, -5, True, 2.5, "100"):
        with pytest.raises(OmniqError, match="budget_steps"):
            replace(TINY, budget_steps=bad)
    assert TrainingConfig.from_dict(replace(TINY, budget_steps=90).to_dict()).budget_steps == 90


def test_a_budget_enters_a_jobs_identity_only_when_set() -> None:
    from omniq.study.design.study import StudyConfig

    spec = StudyConfig().specs()[0]
    assert "budget_steps" not in spec.identity()["training"]
    assert replace(spec, training=replace(spec.training, budget_steps=None)).key == spec.key
    budgeted = replace(spec, training=replace(spec.training, budget_steps=5000))
    assert budgeted.key != spec.key and budgeted.identity()["training"]["budget_steps"] == 5000
    assert budgeted.estimated_steps() < spec.estimated_steps()  # 5000 steps is less than a curriculum
    checked = replace(budgeted, training=replace(budgeted.training, checkpoint_every=1000))
    # 5 checkpoints of 4 sets x 7 targets x 14 s at 0.004 s per physics step
    assert checked.estimated_steps() - budgeted.estimated_steps() == 5 * 4 * 7 * 14 / 0.004


def test_train_budget_steps(tmp_path, capsys) -> None:
    from omniq.cli import main

    out = tmp_path / "policy"
    args = ["train", "--method", "conventional", "--episodes", "3", "--no-log", "--quiet"]
    assert main([*args, "--budget-steps", "50", "--out", str(out)]) == 0
    history = json.loads((out / "policy.json").read_text())["history"]
    assert sum(h["steps"] for h in history) == 50
    assert "50 control steps" in capsys.readouterr().out
    for bad in ("0", "1.5", "x"):
        with pytest.raises(SystemExit) as exit_info:
            main([*args, "--budget-steps", bad, "--out", str(tmp_path / "other")])
        assert exit_info.value.code == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "--budget-steps" in err
