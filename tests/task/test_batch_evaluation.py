"""Batched evaluation: N (policy, test set) runs in lockstep give, run for run, field for field, what
each gives alone through the dm_control episode (`run_episode`) and through `evaluate` (a batch of
one), with sensor noise and faults on; a world that fails leaves the batch alone."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omniq.errors import PhysicsFailure
from omniq.learning.base import NO_ACTION
from omniq.learning.oracle import Oracle
from omniq.sim.faults import Faults
from omniq.sim.physics import OmniPhysics
from omniq.task.env import TaskConfig, make_env
from omniq.task.episodes import run_episode
from omniq.task.evaluation import SetRun, evaluate, evaluate_batch, set_result
from omniq.task.evaluation import TestSet as Targets  # (not a test class)
from omniq.task.policies import ObservationPolicy
from omniq.task.training import TrainingConfig

FAULTY = TaskConfig(
    target_time_limit=3.0,
    faults=Faults(sensor_noise_m=0.02, sensor_noise_deg=2.0, latency_s=0.02, payload_kg=0.5),
)
SETS = (
    Targets("near", ((0.8, 0.3), (1.2, -0.4))),
    Targets("far", ((-1.8, 1.8), (0.5, 0.5))),  # the first one too far for 3 s: a miss
    Targets("one", ((1.0, 0.0),)),
)


def _observing_oracle() -> ObservationPolicy:
    """The oracle as a policy of the whole observation (as a Gymnasium policy is run), with a bias of
    its own on the pose, so that it reads more than the target's distance and angle."""
    oracle = Oracle()

    def policy(obs) -> np.ndarray:
        command = oracle.greedy(obs["target_distance"][0], obs["target_angle"][0]).command
        return command * (0.9 + 0.05 * np.tanh(obs["base_pose"][0]))

    return ObservationPolicy(policy, lambda obs: obs, lambda command: (command, NO_ACTION))


def _policies() -> list:
    """The oracle, greedy tabular policies of one shape with different tables, an observation policy."""
    agents = []
    for seed in range(2):
        agent = TrainingConfig(method="fuzzy", seed=seed).agent()
        agent.q[:] = np.random.default_rng(seed).normal(size=agent.q.shape)
        agents.append(agent)
    return [Oracle(), *agents, _observing_oracle()]


def _runs(n: int) -> list[SetRun]:
    policies = _policies()
    return [SetRun(policies[k % len(policies)], SETS[k % len(SETS)], seed=10 + k) for k in range(n)]


def _alone(run: SetRun, task: TaskConfig):
    """The run through the dm_control episode, as `evaluate` ran it before batches."""
    env = make_env(targets=run.test_set.targets, task=task, noise_seed=run.seed)
    return set_result(run.test_set, task, run_episode(env, run.controller))


@pytest.mark.parametrize("n", [1, 3, 5])
def test_a_batch_of_n_evaluations_is_each_one_alone(n: int) -> None:
    runs = _runs(n)
    before = OmniPhysics.steps_taken
    batch, steps = zip(*evaluate_batch(runs, task=FAULTY))
    assert sum(steps) == OmniPhysics.steps_taken - before
    for run, result, own in zip(runs, batch, steps):
        before = OmniPhysics.steps_taken
        assert result == _alone(run, FAULTY)  # every field, exactly (SetResult is a frozen dataclass)
        assert own == OmniPhysics.steps_taken - before  # the physics steps it takes alone
    if n == 1:  # `evaluate` is the batch of one
        assert batch[0] == evaluate(runs[0].controller, runs[0].test_set, task=FAULTY, seed=runs[0].seed)
    if n >= 3:
        assert any(r.missed for r in batch) and any(r.reached for r in batch)  # both ends
        assert len(set(batch)) >= 3  # the runs did differ


def test_the_noise_seed_is_each_runs_own() -> None:
    policy = _policies()[-1]
    (a, _), (b, _) = evaluate_batch(
        [SetRun(policy, SETS[0], seed=1), SetRun(policy, SETS[0], seed=2)], task=FAULTY
    )
    assert a == evaluate(policy, SETS[0], task=FAULTY, seed=1)
    assert a.per_target_s != b.per_target_s  # another noise stream, another path


def test_a_failing_world_leaves_the_batch_alone(monkeypatch) -> None:
    """A world whose physics fails (here: its data made non-finite after the first period) returns its
    PhysicsFailure; the others end as they end alone; `evaluate` raises it."""
    runs = _runs(3)
    import omniq.task.batch_evaluation as module

    original = module.step_worlds
    calls = []

    def poisoned(rollout, which, nstep):
        calls.append(1)
        if len(calls) == 2 and 1 in which:
            rollout.worlds[1].data.qvel[:] = np.nan
        return original(rollout, which, nstep)

    monkeypatch.setattr(module, "step_worlds", poisoned)
    batch = [result for result, _ in evaluate_batch(runs, task=FAULTY)]
    monkeypatch.undo()
    assert isinstance(batch[1], PhysicsFailure)
    assert batch[0] == _alone(runs[0], FAULTY) and batch[2] == _alone(runs[2], FAULTY)


def test_progress_counts_each_runs_ended_targets() -> None:
    heard: dict[int, list[int]] = {}
    runs = _runs(2)
    results = evaluate_batch(
        runs,
        task=replace(FAULTY, target_time_limit=2.0),
        progress=lambda i, n: heard.setdefault(i, []).append(n),
    )
    for i, (result, _) in enumerate(results):
        assert heard[i] == sorted(heard[i]) and heard[i][-1] == result.targets
