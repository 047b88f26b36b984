"""The continuation explores on its own schedule: the same rates whatever the curriculum's length."""

import pytest

from omniq.errors import ConfigError
from omniq.learning.config import QLearningConfig
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig


def test_the_continuation_schedule_by_hand() -> None:
    q = QLearningConfig()
    assert q.continuation_epsilon(0) == pytest.approx(0.2)
    assert q.continuation_epsilon(10) == pytest.approx(0.2 * 0.99**10)
    assert q.continuation_epsilon(1000) == q.epsilon_floor
    with pytest.raises(ConfigError, match="continuation_epsilon_start"):
        QLearningConfig(continuation_epsilon_start=1.5)


@pytest.mark.parametrize("curriculum", [2, 5])
def test_continuation_rates_do_not_depend_on_the_curriculum(curriculum: int) -> None:
    result = train(
        TrainingConfig(method="conventional", seed=1, max_episodes=curriculum, continuation_episodes=3)
    )
    phases = [(r.phase, r.epsilon) for r in result.history]
    assert [e for p, e in phases if p == "curriculum"] == [
        QLearningConfig().epsilon(i) for i in range(curriculum)
    ]
    assert [e for p, e in phases if p == "continuation"] == pytest.approx([0.2, 0.2 * 0.99, 0.2 * 0.99**2])
