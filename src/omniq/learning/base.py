"""What every learner is: the `Agent` interface, the `Decision` one control step makes, and the
epsilon-greedy choice they share (the interface in `omniq.learning.agents`' docstring)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from omniq.learning.actions import DEFAULT_ACTIONS, ActionSet, action_set
from omniq.learning.config import Blend, QLearningConfig
from omniq.learning.fuzzy import GOAL_STATE, FuzzyPartition

__all__ = ["GOAL_STATE", "NO_ACTION", "Agent", "Decision", "best_values", "select_actions"]

NO_ACTION = -1  # state_actions entry of an inactive state or the goal state


@dataclass(frozen=True, eq=False)
class Decision:
    """Everything one control step decided; also what gets logged. Arrays are read-only.

    Attributes:
        memberships: (n_states,) fuzzy memberships of the observed (distance, angle) (the tile-coded
            learner: its active tiles, see `omniq.learning.tiles`).
        weights: (n_states,) state weights the command was blended with (one-hot at the
            crisp state for the conventional learner).
        dominant_state: index of the state with the largest membership.
        dominant_action: action chosen at the dominant state, -1 if it is the goal state.
        state_actions: (n_states,) action per state, -1 where inactive or goal.
        command: (3,) normalised body twist (vx, vy, wz) actually executed, in [-1, 1]^3.
    """

    memberships: np.ndarray
    weights: np.ndarray
    dominant_state: int
    dominant_action: int
    state_actions: np.ndarray
    command: np.ndarray

    def __post_init__(self) -> None:
        for name in ("memberships", "weights", "state_actions", "command"):
            array = np.array(getattr(self, name))  # a private, read-only copy
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @classmethod
    def owned(
        cls,
        memberships: np.ndarray,
        weights: np.ndarray,
        dominant_state: int,
        dominant_action: int,
        state_actions: np.ndarray,
        command: np.ndarray,
    ) -> Decision:
        """A decision over arrays that no one else writes to (a batch's rows, made for it): made
        read-only in place instead of copied."""
        decision = object.__new__(cls)
        for array in (memberships, weights, state_actions, command):
            array.setflags(write=False)
        decision.__dict__.update(
            memberships=memberships,
            weights=weights,
            dominant_state=dominant_state,
            dominant_action=dominant_action,
            state_actions=state_actions,
            command=command,
        )
        return decision

    @classmethod
    def of_command(
        cls,
        partition: FuzzyPartition,
        distance: float,
        angle: float,
        command: np.ndarray,
        action: int = NO_ACTION,
    ) -> Decision:
        """A decision no Q table made (the oracle, a Gymnasium policy): `command` in the fuzzy state of
        (distance, angle) under `partition`, with `action` (a Table IV index, or NO_ACTION) at its dominant
        state, so that a log shows it as it shows the learners'."""
        memberships = partition.memberships(distance, angle)
        dominant = int(np.argmax(memberships))
        state_actions = np.full(partition.n_states, NO_ACTION)
        state_actions[dominant] = action
        weights = partition.weights(distance, angle)
        return cls(memberships, weights, dominant, action, state_actions, command)


def select_actions(
    q_rows: np.ndarray,
    epsilon: np.ndarray | float,
    rng: np.random.Generator | None,
    others: bool = False,
) -> np.ndarray:
    """Epsilon-greedy action per row of q_rows (k, n_actions).

    With an rng: each row explores with its own probability epsilon (a uniformly random
    action, or with `others` one of the n - 1 other than the row's greedy action), else takes
    its argmax with ties broken uniformly at random. Without an rng: plain argmax, ties to
    the first index (epsilon is ignored).
    """
    if rng is None:
        return np.argmax(q_rows, axis=1)
    n_rows, n_actions = q_rows.shape
    ties = q_rows == q_rows.max(axis=1, keepdims=True)
    tie_keys = np.where(ties, rng.random(q_rows.shape), -1.0)
    greedy = np.argmax(tie_keys, axis=1)
    explore = rng.random(n_rows) < epsilon
    if others:  # one draw per row as for "all": a draw among N - 1, shifted past the greedy action
        drawn = rng.integers(n_actions - 1, size=n_rows)
        random_actions = drawn + (drawn >= greedy)
    else:
        random_actions = rng.integers(n_actions, size=n_rows)
    return np.where(explore, random_actions, greedy)


def best_values(q: np.ndarray) -> np.ndarray:
    """max_a Q(s, a) per state, with the goal state worth 0."""
    values = q.max(axis=1)
    values[GOAL_STATE] = 0.0
    return values


class Agent(ABC):
    """A learner over the fuzzified states of `partition` and the actions of `actions` (a count of
    `omniq.learning.actions`), with its parameters `q` at zero to start: the Q table (n_states,
    n_actions) here, another array where a subclass says so (`parameter_shape`)."""

    method: ClassVar[str]

    def __init__(
        self,
        partition: FuzzyPartition | None = None,
        config: QLearningConfig | None = None,
        blend: Blend | str = Blend.FIXED_SPEED,
        actions: int = DEFAULT_ACTIONS,
    ) -> None:
        self.partition = partition if partition is not None else FuzzyPartition()
        self.config = config if config is not None else QLearningConfig()
        self.blend = Blend(blend)
        self.actions: ActionSet = action_set(actions)
        self.q = np.zeros(self.parameter_shape())
        self.updates = 0  # updates learned so far (QLearningConfig.rate)

    def _step_size(self) -> float:
        """The learning rate of this update (QLearningConfig.rate), counting it."""
        rate = self.config.rate(self.updates)
        self.updates += 1
        return rate

    def parameter_shape(self) -> tuple[int, ...]:
        """Shape of the learner's parameters `q`: its Q table (n_states, n_actions)."""
        return (self.partition.n_states, self.actions.n)

    def state_table(self) -> np.ndarray:
        """Action values (n_states, n_actions) per state of `partition`, for the policy table: the Q
        table itself."""
        return self.q

    def act(self, distance: float, angle: float, epsilon: float, rng: np.random.Generator) -> Decision:
        """Decide one control step epsilon-greedily (argmax ties broken at random with rng)."""
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon must lie in [0, 1], got {epsilon}")
        return self._decide(distance, angle, epsilon, rng)

    @property
    def _explore_others(self) -> bool:
        """Whether exploration skips the greedy action (QLearningConfig.explore_among)."""
        return self.config.explore_among == "others"

    def greedy(self, distance: float, angle: float) -> Decision:
        """Decide one control step greedily and deterministically (ties to the first action)."""
        return self._decide(distance, angle, 0.0, None)

    @abstractmethod
    def _decide(
        self, distance: float, angle: float, epsilon: float, rng: np.random.Generator | None
    ) -> Decision:
        """Choose actions and the command; rng None means greedy with first-index ties."""

    def update(
        self,
        decision: Decision,
        reward: float,
        next_distance: float,
        next_angle: float,
        terminal: bool,
    ) -> float:
        """Learn from one transition; returns the TD error.

        By default eq. (1) on Q(s_D, a_D) with s' = the next dominant state (the crisp state for
        the conventional learner; the paper's rule for the fuzzy one); no-op at the goal.
        """
        state, action = decision.dominant_state, decision.dominant_action
        if state == GOAL_STATE or action == NO_ACTION:
            return 0.0
        target = reward
        if not terminal:
            next_state = self.partition.dominant_state(next_distance, next_angle)
            target += self.config.discount * best_values(self.q)[next_state]
        td_error = target - self.q[state, action]
        self.q[state, action] += self._step_size() * td_error
        return float(td_error)
