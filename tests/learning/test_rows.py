"""The stacked learners decide at once what each one's `act` decides: the same decisions and the
same draws from each one's generator, on random Q tables with ties, random states and epsilons."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from omniq.learning.agents import make_agent
from omniq.learning.batch import StackedAgents
from omniq.learning.config import QLearningConfig
from omniq.learning.fuzzy import FuzzyPartition, crisp_grid
from omniq.learning.rows import memberships_rows, rows_decidable, rows_updatable

DECISION_FIELDS = ("memberships", "weights", "dominant_state", "dominant_action", "state_actions", "command")


def _observations(rng: np.random.Generator, k: int) -> list[tuple[float, float]]:
    """Distances on and between the breakpoints, angles on and between the sets' peaks, near the goal too."""
    distances = rng.choice([0.0, 0.3, 0.6, 0.9, 1.2, 2.0, rng.uniform(0, 2), rng.uniform(0, 0.4)], size=k)
    angles = rng.choice(
        [0.0, -np.pi, np.pi / 4, 7.0, -1e-20, rng.uniform(-9, 9), rng.uniform(-0.5, 0.5)], size=k
    )
    return [(float(d), float(a)) for d, a in zip(distances, angles)]


@pytest.mark.parametrize(
    ("method", "blend", "explore", "actions", "partition"),
    [
        ("conventional", "fixed-speed", "all", 6, None),
        ("conventional", "fixed-speed", "others", 10, crisp_grid(4, 12)),
        ("fuzzy", "fixed-speed", "all", 6, None),
        ("fuzzy", "literal", "others", 18, crisp_grid(3, 1)),
        ("fuzzy", "max-component", "all", 10, None),
        ("fql", "fixed-speed", "all", 6, None),
        ("fql", "literal", "others", 6, FuzzyPartition(distance_breakpoints=(3.0,), n_angle=2)),
    ],
)
def test_stacked_decisions_are_each_learners_own(method, blend, explore, actions, partition) -> None:
    rng = np.random.default_rng(5)
    config = QLearningConfig(explore_among=explore)
    agents = [make_agent(method, partition, config, blend, actions) for _ in range(16)]
    stack = StackedAgents(agents)
    assert rows_decidable(stack.agents)
    loners = copy.deepcopy(stack.agents)
    for step in range(30):
        stack.q[...] = rng.integers(-2, 2, size=stack.q.shape) * 0.5  # few levels: many ties
        for loner, row in zip(loners, stack.q):
            loner.q[...] = row
        which = sorted(rng.choice(16, size=int(rng.integers(1, 17)), replace=False).tolist())
        observed = _observations(rng, len(which))
        epsilon = rng.choice([0.0, 1.0, 0.3, 0.9], size=len(which)).tolist()
        streams = [np.random.default_rng([step, i]) for i in range(16)]
        alone = copy.deepcopy(streams)
        decisions = stack.act(which, observed, epsilon, streams)
        for i, (distance, angle), eps, decision in zip(which, observed, epsilon, decisions):
            expected = loners[i].act(distance, angle, eps, alone[i])
            for name in DECISION_FIELDS:
                np.testing.assert_array_equal(getattr(decision, name), getattr(expected, name), strict=True)
            assert not decision.command.flags.writeable
            assert streams[i].random() == alone[i].random()  # the same draws were made


def test_memberships_rows_are_the_partitions() -> None:
    rng = np.random.default_rng(2)
    partition = crisp_grid(5, 7)
    distances, angles = rng.uniform(0, 2, 500), rng.uniform(-20, 20, 500)
    rows = memberships_rows(partition, distances, angles)
    for d, a, row in zip(distances, angles, rows):
        np.testing.assert_array_equal(row, partition.memberships(d, a))


def test_mixed_learners_decide_one_by_one() -> None:
    agents = [make_agent("fuzzy"), make_agent("fuzzy", blend="literal")]
    assert not rows_decidable(agents)
    assert not rows_decidable([make_agent("tiles")])
    stack = StackedAgents(agents)
    decisions = stack.act([0, 1], [(0.5, 0.2), (0.5, 0.2)], [0.0, 0.0], [np.random.default_rng(0)] * 2)
    assert [d.dominant_state for d in decisions] == [agents[0].greedy(0.5, 0.2).dominant_state] * 2


def test_an_epsilon_outside_0_1_is_refused() -> None:
    stack = StackedAgents([make_agent("conventional")])
    with pytest.raises(ValueError, match="epsilon"):
        stack.act([0], [(0.5, 0.2)], [1.5], [np.random.default_rng(0)])


@pytest.mark.parametrize(
    ("method", "partition", "alpha_decay"),
    [("conventional", None, 0.0), ("conventional", crisp_grid(4, 12), 0.01), ("fuzzy", None, 0.5)],
)
def test_stacked_updates_are_each_learners_own(method, partition, alpha_decay) -> None:
    """Random transitions (from the goal too, terminal or not, next states on the sets' breakpoints
    and peaks): the same TD errors, the same tables and the same update counts as each one alone."""
    rng = np.random.default_rng(8)
    configs = [QLearningConfig(discount=d, alpha_decay=alpha_decay) for d in (0.9, 0.5, 0.99, 0.0)]
    agents = [make_agent(method, partition, configs[i % 4]) for i in range(16)]
    stack = StackedAgents(agents)
    assert rows_updatable(stack.agents) and not rows_updatable([make_agent("fql")])
    stack.q[...] = rng.integers(-4, 4, size=stack.q.shape) * 0.25
    loners = copy.deepcopy(stack.agents)
    for step in range(40):
        which = sorted(rng.choice(16, size=int(rng.integers(1, 17)), replace=False).tolist())
        streams = [np.random.default_rng([step, i]) for i in range(16)]
        decisions = stack.act(which, _observations(rng, len(which)), [0.5] * len(which), streams)
        rewards = rng.uniform(-2, 0, len(which)).tolist()
        observed = _observations(rng, len(which))
        terminal = (rng.random(len(which)) < 0.3).tolist()
        errors = stack.update(which, decisions, rewards, observed, terminal)
        for i, decision, reward, (d, a), done, error in zip(
            which, decisions, rewards, observed, terminal, errors
        ):
            assert error == loners[i].update(decision, reward, d, a, done)
            assert stack.agents[i].updates == loners[i].updates
    for agent, loner in zip(stack.agents, loners):
        np.testing.assert_array_equal(agent.q, loner.q, strict=True)
    assert {a.updates for a in stack.agents} != {0}
