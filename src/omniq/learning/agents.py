"""The learners: conventional Q-learning, the paper's fuzzy weighted-action Q, and classic FQL.

All three share one Q table of shape (n_states, n_actions) over the fuzzified states of a
`FuzzyPartition` and an action set (`omniq.learning.actions`: Table IV's six by default), and one
interface (the tile-coded learner of `omniq.learning.tiles` too, over tile weights):

    decision = agent.act(distance, angle, epsilon, rng)   # what to do now
    ... execute decision.command, observe reward and the next (distance, angle) ...
    td_error = agent.update(decision, reward, next_distance, next_angle, terminal)

A `Decision` carries everything `update` needs; agents keep no state between the two calls
besides the Q table. The goal state S1 (index 0) is never updated, is worth 0 wherever it is
bootstrapped and contributes the zero vector to a blended command. Commands are normalised
body twists (vx, vy, wz) in [-1, 1]^3: Table IV with 1 m -> 1 and pi/4 rad -> 1.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from omniq.learning.actions import DEFAULT_ACTIONS, ActionSet, action_set
from omniq.learning.config import BLEND_NAMES, METHOD_NAMES, Blend, Method, QLearningConfig, parse_enum
from omniq.learning.fuzzy import GOAL_STATE, FuzzyPartition, state_weights

__all__ = [
    "ACTIONS",
    "ACTION_NAMES",
    "GOAL_STATE",
    "METHOD_NAMES",
    "Agent",
    "BLEND_NAMES",
    "Blend",
    "ConventionalQ",
    "Decision",
    "FuzzyQLearning",
    "FuzzyWeightedQ",
    "Method",
    "QLearningConfig",
    "blend_actions",
    "decision_names",
    "greedy_table",
    "make_agent",
]

_TABLE_IV = action_set(DEFAULT_ACTIONS)
ACTION_NAMES: tuple[str, ...] = _TABLE_IV.names  # FWD, BWD, LEFT, RIGHT, CW, CCW
ACTIONS: np.ndarray = _TABLE_IV.twists  # (6, 3), read-only
N_ACTIONS = _TABLE_IV.n
NO_ACTION = -1  # state_actions entry of an inactive state or the goal state

# A blended command whose largest component is below this is treated as zero (opposite
# actions cancelled); rescaling it to full speed would amplify rounding noise.
_ZERO_COMMAND = 1e-9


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


def blend_actions(
    weights: np.ndarray, state_actions: np.ndarray, blend: Blend | str, twists: np.ndarray = ACTIONS
) -> np.ndarray:
    """Final action a_F = sum_i w_i twists[a_i] over states with an action, goal excluded (`twists`:
    the learner's action set, Table IV's by default).

    LITERAL returns a_F. FIXED_SPEED ("the speed of the robot was fixed") rescales it to unit
    Euclidean length, the length of every action of Table IV: a pure translation moves at full
    speed in any direction, exactly as fast as one conventional action. MAX_COMPONENT rescales
    it so that max |component| == 1, which drives diagonals up to sqrt(2) times faster than
    any single action. In all three, a command that cancels to (numerically, max |component|
    <= 1e-9) zero is exactly zero.
    """
    weights = np.asarray(weights, dtype=float)
    state_actions = np.asarray(state_actions)
    if weights.shape != state_actions.shape or weights.ndim != 1:
        raise ValueError("weights and state_actions must be 1-D arrays of the same length")
    acting = state_actions >= 0
    acting[GOAL_STATE] = False
    command = weights[acting] @ twists[state_actions[acting]]
    peak = np.max(np.abs(command))
    if peak <= _ZERO_COMMAND:
        return np.zeros(3)
    blend = Blend(blend)
    if blend is Blend.FIXED_SPEED:
        return command / np.linalg.norm(command)
    if blend is Blend.MAX_COMPONENT:
        return command / peak
    return command


def _select_actions(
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


def _best_values(q: np.ndarray) -> np.ndarray:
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
            target += self.config.discount * _best_values(self.q)[next_state]
        td_error = target - self.q[state, action]
        self.q[state, action] += self.config.learning_rate * td_error
        return float(td_error)


class ConventionalQ(Agent):
    """Table I: crisp state = dominant state, one action at full speed, eq. (1) update."""

    method = Method.CONVENTIONAL.value

    def _decide(
        self, distance: float, angle: float, epsilon: float, rng: np.random.Generator | None
    ) -> Decision:
        memberships = self.partition.memberships(distance, angle)
        state = int(np.argmax(memberships))
        weights = np.zeros_like(memberships)
        weights[state] = 1.0
        state_actions = np.full(self.partition.n_states, NO_ACTION)
        if state == GOAL_STATE:
            action, command = NO_ACTION, np.zeros(3)
        else:
            action = int(_select_actions(self.q[[state]], epsilon, rng, self._explore_others)[0])
            state_actions[state] = action
            command = self.actions.twists[action].copy()
        return Decision(memberships, weights, state, action, state_actions, command)


class _FuzzyAgent(Agent):
    """Shared step of the fuzzy learners: per-state actions blended by the state weights."""

    def _decide(
        self, distance: float, angle: float, epsilon: float, rng: np.random.Generator | None
    ) -> Decision:
        memberships = self.partition.memberships(distance, angle)
        weights = state_weights(memberships)
        dominant = int(np.argmax(memberships))
        active = np.flatnonzero(weights > 0.0)
        active = active[active != GOAL_STATE]
        state_actions = np.full(self.partition.n_states, NO_ACTION)
        state_actions[active] = _select_actions(
            self.q[active], self._exploration(active, dominant, epsilon), rng, self._explore_others
        )
        command = blend_actions(weights, state_actions, self.blend, self.actions.twists)
        return Decision(memberships, weights, dominant, int(state_actions[dominant]), state_actions, command)

    @abstractmethod
    def _exploration(self, active: np.ndarray, dominant: int, epsilon: float) -> np.ndarray:
        """Exploration probability of each active state."""


class FuzzyWeightedQ(_FuzzyAgent):
    """Table II: epsilon-greedy a_D at s_D, greedy a_i elsewhere, only Q(s_D, a_D) updated."""

    method = Method.FUZZY.value

    def _exploration(self, active: np.ndarray, dominant: int, epsilon: float) -> np.ndarray:
        return np.where(active == dominant, epsilon, 0.0)


class FuzzyQLearning(_FuzzyAgent):
    """Classic FQL (Glorennec & Jouffe 1997): every active state explores and learns.

    Q(x) = sum_i w_i q[i, a_i], V(x') = sum_i w'_i max_a q[i, a],
    delta = r + gamma V(x') - Q(x), and q[i, a_i] += alpha delta w_i for every active i.
    """

    method = Method.FQL.value

    def _exploration(self, active: np.ndarray, dominant: int, epsilon: float) -> np.ndarray:
        return np.full(len(active), epsilon)

    def update(
        self,
        decision: Decision,
        reward: float,
        next_distance: float,
        next_angle: float,
        terminal: bool,
    ) -> float:
        """FQL update of every active non-goal state in proportion to its weight."""
        acting = np.flatnonzero(decision.state_actions >= 0)
        acting = acting[acting != GOAL_STATE]
        actions = decision.state_actions[acting]
        weights = decision.weights[acting]
        value = float(weights @ self.q[acting, actions])
        target = reward
        if not terminal:
            next_weights = self.partition.weights(next_distance, next_angle)
            target += self.config.discount * float(next_weights @ _best_values(self.q))
        td_error = target - value
        self.q[acting, actions] += self.config.learning_rate * td_error * weights
        return float(td_error)


_AGENTS: MappingProxyType[str, type[Agent]] = MappingProxyType(
    {cls.method: cls for cls in (ConventionalQ, FuzzyWeightedQ, FuzzyQLearning)}
)


def make_agent(
    method: Method | str,
    partition: FuzzyPartition | None = None,
    config: QLearningConfig | None = None,
    blend: Blend | str = Blend.FIXED_SPEED,
    actions: int = DEFAULT_ACTIONS,
) -> Agent:
    """A fresh learner: method "conventional", "fuzzy", "fql" or "tiles", over `actions` actions.

    `blend` applies to the fuzzy learners; the conventional and tile-coded ones execute one action.
    """
    method = parse_enum(Method, method, "method")
    blend = parse_enum(Blend, blend, "blend")
    if method is Method.TILES:  # tiles.py builds on Agent, so it is imported when asked for
        from omniq.learning.tiles import TileCodedQ

        return TileCodedQ(partition, config, blend, actions)
    return _AGENTS[method.value](partition, config, blend, actions)


def greedy_names(greedy_actions: Sequence[int], action_names: tuple[str, ...] = ACTION_NAMES) -> list[str]:
    """Action names of the greedy action index per state, "FIN" for the goal state (Tables V, VI)."""
    names = [action_names[a] for a in greedy_actions]
    names[GOAL_STATE] = "FIN"
    return names


def greedy_table(q: np.ndarray, action_names: tuple[str, ...] = ACTION_NAMES) -> list[str]:
    """Greedy action name per state of a Q table ("FIN" for the goal state), as in Tables V and VI; `q`
    is (n_states, len(action_names)).

    Ties (e.g. a never-visited all-zero row) go to the first action.
    """
    q = np.asarray(q)
    if q.ndim != 2 or q.shape[1] != len(action_names):
        raise ValueError(f"q must have shape (n_states, {len(action_names)}), got {q.shape}")
    return greedy_names(np.argmax(q, axis=1).tolist(), action_names)


def decision_names(
    partition: FuzzyPartition | None = None, actions: int = DEFAULT_ACTIONS
) -> dict[str, list[str]]:
    """Names of the state and action indices a log records (S1.. of `partition`, the actions of the
    set of `actions`), for its metadata: a replay shows them without importing the learners."""
    partition = partition if partition is not None else FuzzyPartition()
    return {
        "state_names": [partition.state_name(i) for i in range(partition.n_states)],
        "action_names": list(action_set(actions).names),
    }
