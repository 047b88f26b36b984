"""Learners of many seeds at once: one array of Q tables, each seed's learner acting on its rows.

`StackedAgents` holds N learners of one kind (the same method, partition and action set) whose
parameters are the rows of one C-contiguous array `q` of shape (N, *parameter_shape): learner i's
`q` is the view `q[i]`, so its updates land in the stack and the stack is what a batch saves. Each
learner acts and updates with its own random stream (`rngs[i]`), drawing exactly what it draws
alone: a seed's decisions, its TD errors and its table do not depend on the others in the stack
(every operation touches one learner's contiguous rows; nothing is reduced across learners).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from omniq.learning.base import Agent, Decision
from omniq.learning.rows import DecisionRows, decide_arrays, rows_decidable, rows_updatable, update_rows


class StackedAgents:
    """N learners of one kind over one stacked parameter array."""

    def __init__(self, agents: Sequence[Agent]) -> None:
        if not agents:
            raise ValueError("a stack needs at least one learner")
        shapes = {agent.q.shape for agent in agents}
        kinds = {type(agent) for agent in agents}
        if len(shapes) != 1 or len(kinds) != 1:
            raise ValueError("stacked learners must share their method and parameter shape")
        self.agents = tuple(agents)
        self.q = np.zeros((len(agents), *shapes.pop()))  # C order: each learner's rows contiguous
        for row, agent in zip(self.q, self.agents):
            row[...] = agent.q
            agent.q = row  # a view: the learner's updates are the stack's
        self._rows = rows_decidable(self.agents)
        self._updates = rows_updatable(self.agents)

    def __len__(self) -> int:
        return len(self.agents)

    def act(
        self,
        which: Sequence[int],
        observed: Sequence[tuple[float, float]],
        epsilon: Sequence[float],
        rngs: Sequence[np.random.Generator],
    ) -> list[Decision]:
        """The epsilon-greedy decision of each learner of `which` at its observed (distance, angle):
        for the tabular learners, all at once (`omniq.learning.rows`: the decisions each one's `act`
        gives), else one by one."""
        decisions = self.act_rows(which, observed, epsilon, rngs)
        return decisions if isinstance(decisions, list) else list(decisions)

    def act_rows(
        self,
        which: Sequence[int],
        observed: Sequence[tuple[float, float]],
        epsilon: Sequence[float],
        rngs: Sequence[np.random.Generator],
    ) -> DecisionRows | list[Decision]:
        """`act`'s decisions, as rows for the tabular learners (`omniq.learning.rows.DecisionRows`),
        else as a list."""
        if self._rows and len(which):
            index = list(which)
            return decide_arrays(
                [self.agents[i] for i in index], self.q[index], observed, epsilon, [rngs[i] for i in index]
            )
        return [
            self.agents[i].act(distance, angle, eps, rngs[i])
            for i, (distance, angle), eps in zip(which, observed, epsilon)
        ]

    def update(
        self,
        which: Sequence[int],
        decisions: Sequence[Decision] | DecisionRows,
        rewards: Sequence[float],
        observed: Sequence[tuple[float, float]],
        terminal: Sequence[bool],
    ) -> list[float]:
        """Each learner of `which` learns from its transition; their TD errors (eq. (1)'s learners all
        at once: `omniq.learning.rows.update_rows`, the updates each one's `update` makes)."""
        if self._updates and len(which):
            agents = [self.agents[i] for i in which]
            return update_rows(agents, self.q, which, decisions, rewards, observed, terminal)
        return [
            self.agents[i].update(decision, reward, distance, angle, done)
            for i, decision, reward, (distance, angle), done in zip(
                which, decisions, rewards, observed, terminal
            )
        ]
