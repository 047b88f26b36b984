"""The batched engine: a seed's training is bit-identical alone (`train`), as a batch of one, and in
batches of 4 and 16 (with sensor noise and a latency fault); a batched episode gives what the same
dm_control episode gives, observation for observation."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omniq.errors import ConfigError
from omniq.learning.oracle import Oracle
from omniq.sim.batch import BatchRollout, step_worlds
from omniq.sim.faults import Faults
from omniq.task.batch_episodes import BatchWorld
from omniq.task.batch_training import train_batch
from omniq.task.env import TaskConfig, make_env
from omniq.task.episodes import run_episode
from omniq.task.trainer import train
from omniq.task.training import TrainingConfig

FAULTY = TaskConfig(
    target_time_limit=4.0, faults=Faults(sensor_noise_m=0.02, sensor_noise_deg=2.0, latency_s=0.02)
)
# short episodes (at most 9 control steps), the curriculum and random-target continuation episodes
BASE = TrainingConfig(method="fuzzy", max_episodes=3, continuation_episodes=1, task=FAULTY, budget_steps=24)


def _configs(seeds) -> list[TrainingConfig]:
    """Seeds with budgets of different lengths, so that worlds leave the batch at different periods."""
    return [replace(BASE, seed=s, budget_steps=BASE.budget_steps + 3 * (s % 3)) for s in seeds]


def _same(a, b) -> None:
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.curriculum_q, b.curriculum_q)
    assert a.history == b.history  # steps, elapsed times, returns, reached: exactly
    assert (a.curve, a.sweeps, a.converged) == (b.curve, b.sweeps, b.converged)


def test_a_batch_of_one_is_todays_training_with_checkpoints() -> None:
    config = replace(_configs([7])[0], checkpoint_every=12, checkpoint_sets=1)
    [batched] = train_batch([config])
    alone = train(config)
    _same(batched, alone)
    assert [p.control_steps for p in batched.curve] == [12, 24]


def test_checkpoints_measured_together_in_a_batch_are_each_seeds_own() -> None:
    """Three seeds' checkpoints fall at the same periods (their budgets: 27, 24 and 30 control steps)
    and are measured in one lockstep batch: each curve is the one `train` gives alone."""
    configs = [replace(c, checkpoint_every=12, checkpoint_sets=2) for c in _configs([7, 8, 9])]
    batch = train_batch(configs)
    for result, config in zip(batch, configs):
        alone = train(config)
        _same(result, alone)
        assert result.checkpoint_steps == alone.checkpoint_steps > 0
        assert [p.control_steps for p in result.curve] == [12, 24]
    assert len({tuple(r.curve) for r in batch}) > 1  # the seeds' curves differ


def test_a_seed_trains_the_same_alone_and_in_a_batch_of_4() -> None:
    configs = _configs(range(4))
    batch = train_batch(configs)
    for config, result in zip(configs, batch):
        _same(result, train(config))
    assert len({r.q.tobytes() for r in batch}) == 4  # the seeds did learn different tables


@pytest.mark.slow
def test_a_seed_trains_the_same_in_batches_of_1_4_and_16() -> None:
    configs = _configs(range(16))
    sixteen = train_batch(configs)
    four = train_batch(configs[4:8])
    for k, result in enumerate(four):
        _same(result, sixteen[4 + k])
    for k in (0, 9, 15):
        [one] = train_batch([configs[k]])
        _same(one, sixteen[k])


def test_a_batch_refuses_configurations_that_do_not_share_a_task() -> None:
    with pytest.raises(ConfigError, match="share"):
        train_batch([BASE, replace(BASE, task=TaskConfig())])
    with pytest.raises(ConfigError, match="share"):
        train_batch([BASE, replace(BASE, method="conventional")])


def test_a_batched_episode_is_the_dm_control_episode() -> None:
    """Three targets, one reached mid-period and the next shown at once, one missed at its limit;
    sensor noise on: every observation, reward and outcome is the same."""
    task = replace(FAULTY, target_time_limit=3.0)
    targets = [(0.8, 0.3), (1.2, -0.4), (-1.8, 1.8)]  # the last one too far for 3 s
    agent = Oracle()
    env = make_env(targets=targets, task=task, noise_seed=11)
    seen: list[tuple] = []
    original = env.task.observed_polar

    def spy(physics):
        seen.append(original(physics))
        return seen[-1]

    env.task.observed_polar = spy
    episode = run_episode(env, agent)
    rewards = []

    world = BatchWorld(make_env(targets=targets, task=task, noise_seed=11))
    rollout = BatchRollout([world.physics])
    batched = [world.reset()]
    last = False
    while not last:
        world.before_step(agent.greedy(*batched[-1]).command)
        [frames] = step_worlds(rollout, [0], world.n_sub_steps)
        reward, distance, angle, last = world.after_step(frames)
        rewards.append(reward)
        batched.append((distance, angle))
    assert batched == seen
    assert sum(rewards) == episode.episode_return and len(rewards) == episode.steps
    assert [vars(o) for o in world.task.outcomes] == [vars(o) for o in episode.outcomes]
    assert world.task.events == env.task.events
    assert float(world.physics.data.time) == episode.elapsed_s
    reached = [o.reached for o in episode.outcomes]
    assert True in reached and False in reached  # both ways a target ends were exercised


def test_a_batch_worlds_reset_leaves_the_state_dm_controls_reset_leaves() -> None:
    """`BatchWorld.reset` leaves out dm_control's outer reset context: the state a rollout starts from
    (and the observed target, with its draw of sensor noise) is the same."""
    light, full = (make_env(targets=[(0.8, 0.3)], task=FAULTY, noise_seed=4) for _ in range(2))
    for env in (light, full):
        env.task.set_targets([(-0.5, 1.1)], start_pose=(0.3, -0.2, 0.7))
    observed, timestep = BatchWorld(light).reset(), full.reset()
    assert observed == (timestep.observation["target_distance"][0], timestep.observation["target_angle"][0])
    for name in ("time", "qpos", "qvel", "act", "ctrl", "qacc_warmstart", "mocap_pos", "mocap_quat"):
        np.testing.assert_array_equal(getattr(light.physics.data, name), getattr(full.physics.data, name))
