"""The decisions of many learners at once: their states, epsilon-greedy choices and commands as rows.

`decide_rows` gives, for K learners of one kind (`ConventionalQ`, `FuzzyWeightedQ` or
`FuzzyQLearning`, one partition, action set, blend and exploration rule), the `Decision` each one's
own `act` gives: the same floats, drawing the same numbers from each one's own random stream.
Each rule is one function over arrays:

- `memberships_rows`: `FuzzyPartition.memberships` of every observation (elementwise: the same
  IEEE operations per row as on one);
- `weights_rows`: `state_weights` per row (each row's sum is numpy's sum over that row alone: the
  same pairwise loop as for one (n_states,) array);
- `choose_rows`: `select_actions` over the rows of every learner's acting states (per-row max and
  argmax; each learner's draws are made by its own generator, in the sizes and order it makes
  them alone);
- `blend_rows`: `blend_actions` per learner (the weighted sum of actions is each learner's own
  product, of the arrays `blend_actions` multiplies: no product spans learners).

`update_rows` is `Agent.update` (eq. (1) on the dominant state's action, as `ConventionalQ` and
`FuzzyWeightedQ` learn) of K learners at once: the next dominant states from `memberships_rows`
(its argmax, the index `dominant_state` gives), each learner's best next value the max of its own
row, and each target, TD error and step the same IEEE operations per learner as its own update.

Nothing is reduced across learners, and every learner's values are computed from its own rows only.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, fields

import numpy as np

from omniq.learning.agents import ConventionalQ, FuzzyQLearning, FuzzyWeightedQ, scale_commands
from omniq.learning.base import GOAL_STATE, NO_ACTION, Agent, Decision
from omniq.learning.fuzzy import FuzzyPartition

__all__ = [
    "DecisionRows",
    "decide_arrays",
    "decide_rows",
    "memberships_rows",
    "rows_decidable",
    "rows_updatable",
    "update_rows",
    "weights_rows",
]

_TWO_PI = 2.0 * np.pi
_ROW_KINDS = (ConventionalQ, FuzzyWeightedQ, FuzzyQLearning)
_UPDATE_KINDS = (ConventionalQ, FuzzyWeightedQ)  # eq. (1) on the dominant state: `Agent.update`


@dataclass(frozen=True, eq=False)
class DecisionRows:
    """The decisions of K learners as rows (each array's row k is learner k's `Decision` field):
    what a batch reads of them at once (the commands, the dominant states and actions); `decision(k)`
    is learner k's `Decision` (views of its rows, read-only), `list(rows)` all of them."""

    memberships: np.ndarray  # (K, n_states)
    weights: np.ndarray  # (K, n_states)
    dominant_states: np.ndarray  # (K,) int
    dominant_actions: np.ndarray  # (K,) int
    state_actions: np.ndarray  # (K, n_states) int
    commands: np.ndarray  # (K, 3)

    @classmethod
    def of(cls, decisions: Sequence[Decision]) -> DecisionRows:
        """The rows of `decisions` (of learners of one kind: their arrays of one shape)."""
        return cls(
            np.array([d.memberships for d in decisions]),
            np.array([d.weights for d in decisions]),
            np.array([d.dominant_state for d in decisions], dtype=np.int64),
            np.array([d.dominant_action for d in decisions], dtype=np.int64),
            np.array([d.state_actions for d in decisions]),
            np.array([d.command for d in decisions]),
        )

    def __len__(self) -> int:
        return len(self.dominant_states)

    def __iter__(self) -> Iterator[Decision]:
        return (self.decision(k) for k in range(len(self)))

    def decision(self, k: int) -> Decision:
        """Learner k's `Decision`."""
        return Decision.owned(
            self.memberships[k],
            self.weights[k],
            int(self.dominant_states[k]),
            int(self.dominant_actions[k]),
            self.state_actions[k],
            self.commands[k],
        )

    def take(self, rows: Sequence[int]) -> DecisionRows:
        """The decisions of rows `rows`, in that order."""
        index = np.asarray(rows, dtype=np.int64)
        return DecisionRows(*(getattr(self, f.name)[index] for f in fields(self)))


def rows_decidable(agents: Sequence[Agent]) -> bool:
    """Whether `decide_rows` decides for these learners: one of its kinds, sharing the partition,
    the action set, the blend and the exploration rule."""
    first = agents[0]
    return type(first) in _ROW_KINDS and all(
        type(a) is type(first)
        and a.partition == first.partition
        and a.actions.names == first.actions.names
        and np.array_equal(a.actions.twists, first.actions.twists)
        and a.blend is first.blend
        and a._explore_others == first._explore_others
        for a in agents
    )


def memberships_rows(partition: FuzzyPartition, distances: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(K, n_states) `partition.memberships` of each (distance, angle): the product of the distance
    set's and the angle set's memberships."""
    if not (np.isfinite(distances).all() and np.isfinite(angles).all()):
        raise ValueError("distance and angle must be finite")
    return (
        _distance_rows(partition, distances)[:, :, None] * _angle_rows(partition, angles)[:, None, :]
    ).reshape(len(distances), partition.n_states)


def _distance_rows(partition: FuzzyPartition, distances: np.ndarray) -> np.ndarray:
    """(K, n_distance) `distance_memberships`: a left shoulder, triangles, a right shoulder."""
    breakpoints = np.asarray(partition.distance_breakpoints)
    x = distances / partition.robot_radius
    mu = np.zeros((len(x), partition.n_distance))
    low = x <= breakpoints[0]
    high = ~low & (x >= breakpoints[-1])
    mu[low, 0] = 1.0
    mu[high, -1] = 1.0
    inside = np.flatnonzero(~low & ~high)
    if len(inside):
        j = np.searchsorted(breakpoints, x[inside], side="right") - 1
        t = (x[inside] - breakpoints[j]) / (breakpoints[j + 1] - breakpoints[j])
        mu[inside, j] = 1.0 - t
        mu[inside, j + 1] = t
    return mu


def _angle_rows(partition: FuzzyPartition, angles: np.ndarray) -> np.ndarray:
    """(K, n_angle) `angle_memberships`: two neighbouring triangles share each angle."""
    n = partition.n_angle
    position = np.mod(angles, _TWO_PI) / (_TWO_PI / n)
    lower = np.floor(position)
    t = position - lower
    mu = np.zeros((len(angles), n))
    rows, first = np.arange(len(angles)), lower.astype(np.int64) % n
    if n == 1:  # both shares land on the one set, added as `angle_memberships` adds them
        mu[:, 0] = 0.0 + (1.0 - t) + t
        return mu
    mu[rows, first] = 1.0 - t
    mu[rows, (first + 1) % n] = t
    return mu


def weights_rows(memberships: np.ndarray) -> np.ndarray:
    """(K, n_states) `state_weights` of each row of memberships: each row over its own sum."""
    total = memberships.sum(axis=1, keepdims=True)
    if np.any(memberships < 0.0) or not np.all(total > 0.0):
        raise ValueError("memberships must be non-negative with a positive sum")
    return memberships / total


def choose_rows(
    q_rows: np.ndarray,
    epsilon: np.ndarray,
    counts: Sequence[int],
    rngs: Sequence[np.random.Generator],
    others: bool,
) -> np.ndarray:
    """`select_actions` of each learner over its consecutive rows of `q_rows` ((M, n_actions): learner
    k's `counts[k]` rows, in order) with per-row `epsilon`; learner k's draws come from `rngs[k]`,
    as `select_actions` makes them (tie keys, exploration, random actions)."""
    n_rows, n_actions = q_rows.shape
    keys, explore_draws = np.empty((n_rows, n_actions)), np.empty(n_rows)
    drawn = np.empty(n_rows, dtype=np.int64)
    high, start = n_actions - 1 if others else n_actions, 0
    for count, rng in zip(counts, rngs):
        end = start + count
        rng.random(out=keys[start:end])
        rng.random(out=explore_draws[start:end])
        drawn[start:end] = rng.integers(high, size=count)
        start = end
    ties = q_rows == q_rows.max(axis=1, keepdims=True)
    greedy = np.argmax(np.where(ties, keys, -1.0), axis=1)
    random_actions = drawn + (drawn >= greedy) if others else drawn
    return np.where(explore_draws < epsilon, random_actions, greedy)


def blend_rows(
    weights: np.ndarray,
    states: Sequence[np.ndarray],
    actions: Sequence[np.ndarray],
    blend,
    twists: np.ndarray,
) -> np.ndarray:
    """`blend_actions` of each learner, (K, 3): its weights at its acting states `states[k]`
    (increasing, goal excluded) times the twists of its actions there, scaled as `blend` says."""
    sums = [row[acting] @ twists[chosen] for row, acting, chosen in zip(weights, states, actions)]
    return scale_commands(np.array(sums), blend)


def decide_rows(
    agents: Sequence[Agent],
    q: np.ndarray,
    observed: Sequence[tuple[float, float]],
    epsilon: Sequence[float],
    rngs: Sequence[np.random.Generator],
) -> list[Decision]:
    """The decision of each of `agents` (`rows_decidable`; learner k's Q table `q[k]`) at its observed
    (distance, angle), exploring with its epsilon and its generator: what each one's `act` gives."""
    return list(decide_arrays(agents, q, observed, epsilon, rngs))


def decide_arrays(
    agents: Sequence[Agent],
    q: np.ndarray,
    observed: Sequence[tuple[float, float]],
    epsilon: Sequence[float],
    rngs: Sequence[np.random.Generator],
) -> DecisionRows:
    """`decide_rows`'s decisions as rows."""
    eps = np.asarray(epsilon, dtype=float)
    if not np.all((eps >= 0.0) & (eps <= 1.0)):
        raise ValueError(f"epsilon must lie in [0, 1], got {list(epsilon)}")
    first = agents[0]
    points = np.asarray(observed, dtype=float).reshape(-1, 2)
    distances, angles = points[:, 0].copy(), points[:, 1].copy()
    memberships = memberships_rows(first.partition, distances, angles)
    dominant = np.argmax(memberships, axis=1)
    if isinstance(first, ConventionalQ):
        return _conventional(first, q, memberships, dominant, eps, rngs)
    return _fuzzy(first, q, memberships, dominant, eps, rngs)


def _conventional(agent, q, memberships, dominant, eps, rngs) -> DecisionRows:
    """Table I's rule: one action at the crisp (dominant) state, none at the goal."""
    k = len(dominant)
    weights = np.zeros_like(memberships)
    weights[np.arange(k), dominant] = 1.0
    acting = np.flatnonzero(dominant != GOAL_STATE)
    state_actions = np.full((k, agent.partition.n_states), NO_ACTION)
    chosen = choose_rows(
        q[acting, dominant[acting]],
        eps[acting],
        [1] * len(acting),
        [rngs[i] for i in acting],
        agent._explore_others,
    )
    state_actions[acting, dominant[acting]] = chosen
    actions = state_actions[np.arange(k), dominant]
    commands = np.where((actions >= 0)[:, None], agent.actions.twists[actions], 0.0)
    return DecisionRows(memberships, weights, dominant, actions, state_actions, commands)


def _fuzzy(agent, q, memberships, dominant, eps, rngs) -> DecisionRows:
    """Tables II and FQL: an action at every active state but the goal, the commands blended."""
    k = len(dominant)
    weights = weights_rows(memberships)
    active = weights > 0.0
    active[:, GOAL_STATE] = False
    learner, state = np.nonzero(active)  # each learner's acting states in increasing order
    counts = np.bincount(learner, minlength=k)
    row_eps = eps[learner]
    if isinstance(agent, FuzzyWeightedQ):  # only the dominant state explores
        row_eps = np.where(state == dominant[learner], row_eps, 0.0)
    chosen = choose_rows(q[learner, state], row_eps, counts.tolist(), rngs, agent._explore_others)
    state_actions = np.full((k, agent.partition.n_states), NO_ACTION)
    state_actions[learner, state] = chosen
    ends = np.cumsum(counts).tolist()
    spans = [slice(end - count, end) for end, count in zip(ends, counts.tolist())]
    commands = blend_rows(
        weights, [state[s] for s in spans], [chosen[s] for s in spans], agent.blend, agent.actions.twists
    )
    actions = state_actions[np.arange(k), dominant]
    return DecisionRows(memberships, weights, dominant, actions, state_actions, commands)


def rows_updatable(agents: Sequence[Agent]) -> bool:
    """Whether `update_rows` learns for these learners: all of one of its kinds (with `Agent.update`
    as their update), sharing the partition."""
    first = agents[0]
    return (
        type(first) in _UPDATE_KINDS
        and type(first).update is Agent.update
        and all(type(a) is type(first) and a.partition == first.partition for a in agents)
    )


def update_rows(
    agents: Sequence[Agent],
    q: np.ndarray,
    slots: Sequence[int],
    decisions: Sequence[Decision] | DecisionRows,
    rewards: Sequence[float],
    observed: Sequence[tuple[float, float]],
    terminal: Sequence[bool],
) -> list[float]:
    """`Agent.update` of each of `agents` (`rows_updatable`; learner k's parameters `q[slots[k]]`,
    updated in place) from its transition; their TD errors (0 where the learner was at the goal or
    took no action, which learns nothing and counts no update)."""
    if not isinstance(decisions, DecisionRows):
        decisions = DecisionRows.of(decisions)
    states, actions = decisions.dominant_states, decisions.dominant_actions
    td, table = np.zeros(len(agents)), np.asarray(slots, dtype=np.int64)
    learning = np.flatnonzero((states != GOAL_STATE) & (actions != NO_ACTION))
    if not len(learning):
        return td.tolist()
    target = np.asarray(rewards, dtype=float)[learning]
    going = np.flatnonzero(~np.asarray(terminal, dtype=bool)[learning])
    if len(going):
        rows = learning[going]
        points = np.asarray(observed, dtype=float).reshape(-1, 2)[rows]
        memberships = memberships_rows(agents[0].partition, points[:, 0].copy(), points[:, 1].copy())
        following = np.argmax(memberships, axis=1)
        best = q[table[rows], following].max(axis=1)  # each learner's own row: `best_values(q)[next]`
        best[following == GOAL_STATE] = 0.0
        discount = np.array([agents[i].config.discount for i in rows.tolist()])
        target[going] += discount * best
    chosen = (table[learning], states[learning], actions[learning])
    errors = target - q[chosen]
    rates = np.array([agents[i]._step_size() for i in learning.tolist()])  # counting each one's update
    q[chosen] += rates * errors
    td[learning] = errors
    return td.tolist()
