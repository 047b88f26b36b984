"""Training without the curriculum (random-target episodes alone) and the decaying learning rate:
both change what is trained only where asked, and enter a job's key only then."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omniq.errors import ConfigError
from omniq.learning.agents import make_agent
from omniq.learning.config import QLearningConfig
from omniq.task.env import TaskConfig
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig

FAST = TaskConfig(target_time_limit=4.0)
TINY = TrainingConfig(method="conventional", seed=3, max_episodes=4, continuation_episodes=1, task=FAST)


def test_without_a_curriculum_every_episode_is_a_random_target_explored_from_the_start() -> None:
    result = train(replace(TINY, curriculum=False, budget_steps=60))
    assert sum(h.steps for h in result.history) == 60
    assert {h.phase for h in result.history} == {"continuation"} and result.sweeps == 0
    epsilons = [h.epsilon for h in result.history]
    assert epsilons == [TINY.q.epsilon(i) for i in range(len(epsilons))]  # 1.0, 0.99, ...
    assert not np.array_equal(result.q, train(replace(TINY, budget_steps=60)).q)
    np.testing.assert_array_equal(train(replace(TINY, curriculum=False, budget_steps=60)).q, result.q)
    with pytest.raises(ConfigError, match="curriculum"):
        replace(TINY, curriculum="no")


def test_the_learning_rate_decays_as_asked_and_not_by_default() -> None:
    q = QLearningConfig(alpha_decay=0.5)
    assert [q.rate(t) for t in (0, 1, 2)] == [0.1, 0.1 / 1.5, 0.1 / 2.0]
    assert QLearningConfig().rate(10**6) == 0.1
    agent = make_agent("conventional", config=q)
    decision = agent.act(1.0, 0.5, 0.0, np.random.default_rng(0))
    agent.update(decision, -1.0, 1.0, 0.5, True)
    agent.update(decision, -1.0, 1.0, 0.5, True)
    # Q += 0.1 * (-1 - 0) then += (0.1 / 1.5) * (-1 - Q)
    first = -0.1
    assert agent.q[decision.dominant_state, decision.dominant_action] == pytest.approx(
        first + 0.1 / 1.5 * (-1.0 - first)
    )
    for bad in (-0.1, float("inf"), True):
        with pytest.raises(ConfigError, match="alpha_decay"):
            QLearningConfig(alpha_decay=bad)
    decayed = train(replace(TINY, q=q))
    assert not np.array_equal(decayed.q, train(TINY).q)
    assert TrainingConfig.from_dict(decayed.config.to_dict()) == decayed.config


def test_both_enter_a_jobs_key_only_when_not_the_default() -> None:
    from omniq.study.design.study import StudyConfig

    spec = StudyConfig().specs()[0]
    identity = spec.identity()["training"]
    assert "curriculum" not in identity and "alpha_decay" not in identity["q"]
    same = replace(spec, training=replace(spec.training, curriculum=True, q=QLearningConfig(alpha_decay=0.0)))
    assert same.key == spec.key
    random = replace(spec, training=replace(spec.training, curriculum=False))
    decayed = replace(spec, training=replace(spec.training, q=QLearningConfig(alpha_decay=1e-4)))
    assert len({spec.key, random.key, decayed.key}) == 3
    assert decayed.identity()["training"]["q"]["alpha_decay"] == 1e-4
