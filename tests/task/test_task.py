"""The dm_control task: dm_env conformance, reward, goal, target sequencing, bad input."""

import dm_env
import numpy as np
import pytest
from dm_control.rl import control

from omniq.errors import OmniqError
from omniq.learning.oracle import Oracle
from omniq.task.env import TaskConfig, eq3_reward, make_env
from omniq.task.episodes import run_episode


def test_make_env_conforms_to_dm_env() -> None:
    env = make_env(targets=[(1.0, 0.5)])
    assert isinstance(env, control.Environment)
    spec = env.action_spec()
    assert spec.shape == (3,) and np.all(spec.minimum == -1) and np.all(spec.maximum == 1)
    first = env.reset()
    assert first.step_type == dm_env.StepType.FIRST
    for name, value in first.observation.items():
        assert env.observation_spec()[name].shape == value.shape
    distance, angle = first.observation["target_distance"][0], first.observation["target_angle"][0]
    assert distance == pytest.approx(np.hypot(1.0, 0.5), abs=1e-3)
    assert angle == pytest.approx(np.arctan2(0.5, 1.0), abs=1e-3)
    step = env.step(np.array([1.0, 0.0, 0.0]))
    assert step.step_type == dm_env.StepType.MID
    assert env.physics.data.time == pytest.approx(TaskConfig().control_period)  # one period of substeps
    assert step.reward == pytest.approx(
        eq3_reward(
            step.observation["target_distance"][0], step.observation["target_angle"][0], TaskConfig(), 0.15
        )
    )


def test_reward_is_eq3() -> None:
    config = TaskConfig()
    assert eq3_reward(1.0, -0.4, config, 0.15) == pytest.approx(-1.0 - 0.5 * 0.4)
    assert eq3_reward(5.0, 0.0, config, 0.15) == pytest.approx(-1.5)  # min(d, Dmax = 10 r)


def test_goal_terminates_and_time_limit_reports_a_miss() -> None:
    env = make_env(targets=[(0.8, 0.0)])
    result = run_episode(env, Oracle())
    assert result.terminal and result.reached == 1
    distance, angle = env.physics.target_polar()
    assert distance < 0.6 and abs(angle) < np.radians(22.5)  # S1 dominant: near and ahead
    still = make_env(targets=[(1.0, 1.0)], task=TaskConfig(target_time_limit=2.0))

    class Idle(Oracle):
        def greedy(self, distance, angle):
            decision = super().greedy(distance, angle)
            object.__setattr__(decision, "command", np.zeros(3))
            return decision

    missed = run_episode(still, Idle())
    assert missed.reached == 0 and missed.outcomes[0].duration_s == pytest.approx(
        2.0, abs=0.04
    )  # frame resolution


def test_targets_appear_one_after_another() -> None:
    env = make_env(targets=[(1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])
    result = run_episode(env, Oracle())
    assert result.reached == 3
    appeared = [o.appeared_s for o in result.outcomes]
    ended = [o.ended_s for o in result.outcomes]
    assert appeared[1] == pytest.approx(ended[0]) and appeared[2] == pytest.approx(ended[1])
    np.testing.assert_allclose(env.physics.target_xy(), (0.0, 1.0))


@pytest.mark.parametrize(
    "targets, message",
    [
        ([(3.0, 0.0)], "outside"),
        ([], "non-empty"),
        ([(np.nan, 0.0)], "finite"),
    ],
)
def test_bad_targets_are_refused(targets, message) -> None:
    with pytest.raises(OmniqError, match=message):
        make_env(targets=targets)


def test_unknown_option_is_refused() -> None:
    with pytest.raises(TypeError, match="speed"):
        make_env(speed=3)


def test_the_ramp_accelerations_are_task_parameters() -> None:
    from omniq.errors import ConfigError
    from omniq.sim.physics import ANGULAR_ACCEL, LINEAR_ACCEL

    default = make_env().physics.ramp
    assert (default.linear_accel, default.angular_accel) == (LINEAR_ACCEL, ANGULAR_ACCEL) == (0.5, 3.0)
    ramp = make_env(task=TaskConfig(linear_accel=1.0, angular_accel=2.0)).physics.ramp
    assert (ramp.linear_accel, ramp.angular_accel) == (1.0, 2.0)
    with pytest.raises(ConfigError, match="linear_accel"):
        TaskConfig(linear_accel=0.0)
