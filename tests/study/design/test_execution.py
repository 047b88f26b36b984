"""Learning apart from execution: the default study's two evaluation-only variants run the trained
tables of conventional and fuzzy by the other's execution rule, from the same policy jobs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omniq.errors import ConfigError
from omniq.learning.agents import ACTIONS, GOAL_STATE, blend_actions, state_weights
from omniq.study.design.study import EXECUTION, MAIN, POWERED, POWERED_SEEDS, StudyConfig
from omniq.task.training import Policy, TrainingConfig


def test_the_default_study_is_the_powered_set_with_the_cross_execution_jobs_reading_the_learners() -> None:
    config = StudyConfig()
    assert [v.name for v in config.variants] == [
        "conventional",
        "fuzzy",
        "fql",
        "conventional-exec-blend",
        "fuzzy-exec-crisp",
    ]
    specs = config.specs()
    assert len(specs) == 5 * POWERED_SEEDS + 1 and specs[-1].kind == "oracle"
    policies = {(s.label, s.seed): s for s in specs if s.kind == "policy"}
    crossed = [s for s in specs if s.kind == "evaluation"]
    assert len(crossed) == 2 * POWERED_SEEDS
    for spec in crossed:
        learner = {"conventional-exec-blend": "conventional", "fuzzy-exec-crisp": "fuzzy"}[spec.label]
        assert spec.policy.key == policies[(learner, spec.seed)].key  # no new training: its tables
        assert spec.execution == {"conventional": "fuzzy", "fuzzy": "conventional"}[learner]
        assert spec.identity()["execution"] == spec.execution
    assert "execution" not in specs[0].identity()  # every other job keeps its key
    plain = replace(crossed[0], execution=None)
    assert plain.key != crossed[0].key


def test_the_command_lines_help_says_the_powered_count() -> None:
    from omniq.cli.study import POWERED_SEEDS as HELP_SEEDS  # (the cli does not import the study at start-up)

    assert HELP_SEEDS == POWERED_SEEDS


def test_a_cross_execution_variant_without_its_learner_is_refused() -> None:
    with pytest.raises(ConfigError, match="runs the tables of 'fuzzy', which the study does not train"):
        StudyConfig(variants=(MAIN[0], EXECUTION[1]))
    assert StudyConfig.quick().variants == POWERED and StudyConfig.quick().seeds == 3


def test_tables_run_by_the_other_rule_blend_or_take_the_dominant_state() -> None:
    rng = np.random.default_rng(4)
    q = rng.normal(size=(16, 6))
    distance, angle = 0.9, 0.3  # between two rings and two sectors: several active states
    conventional = Policy(TrainingConfig(method="conventional"), q, {})
    blended = conventional.agent(method="fuzzy").greedy(distance, angle)
    weights = state_weights(blended.memberships)
    active = np.flatnonzero(weights > 0)
    active = active[active != GOAL_STATE]
    assert active.size > 1
    greedy = np.full(16, -1)
    greedy[active] = np.argmax(q[active], axis=1)
    assert np.allclose(blended.command, blend_actions(weights, greedy, "fixed-speed"))
    fuzzy = Policy(TrainingConfig(method="fuzzy"), q, {})
    crisp = fuzzy.agent(method="conventional").greedy(distance, angle)
    assert np.allclose(crisp.command, ACTIONS[np.argmax(q[crisp.dominant_state])])
    assert not np.allclose(crisp.command, blended.command)
