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

from abc import abstractmethod
from collections.abc import Sequence
from types import MappingProxyType

import numpy as np

from omniq.learning.actions import DEFAULT_ACTIONS, action_set
from omniq.learning.base import GOAL_STATE, NO_ACTION, Agent, Decision, best_values, select_actions
from omniq.learning.config import BLEND_NAMES, METHOD_NAMES, Blend, Method, QLearningConfig, parse_enum
from omniq.learning.fuzzy import FuzzyPartition, state_weights
from omniq.learning.tiles import TileCodedQ

__all__ = [
    "ACTIONS",
    "ACTION_NAMES",
    "GOAL_STATE",
    "METHOD_NAMES",
    "NO_ACTION",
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
    "scale_command",
    "scale_commands",
]

_TABLE_IV = action_set(DEFAULT_ACTIONS)
ACTION_NAMES: tuple[str, ...] = _TABLE_IV.names  # FWD, BWD, LEFT, RIGHT, CW, CCW
ACTIONS: np.ndarray = _TABLE_IV.twists  # (6, 3), read-only
N_ACTIONS = _TABLE_IV.n

# A blended command whose largest component is below this is treated as zero (opposite
# actions cancelled); rescaling it to full speed would amplify rounding noise.
_ZERO_COMMAND = 1e-9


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
    return scale_command(weights[acting] @ twists[state_actions[acting]], blend)


def scale_command(command: np.ndarray, blend: Blend | str) -> np.ndarray:
    """The weighted sum of actions `command` (3,) as `blend` executes it (`blend_actions`)."""
    return scale_commands(command[None], blend)[0]


def scale_commands(commands: np.ndarray, blend: Blend | str) -> np.ndarray:
    """`blend_actions`'s scaling of each row of `commands` (K, 3), a weighted sum of actions: to unit
    length (FIXED_SPEED; each row's length is the square root of its own dot product, as
    `np.linalg.norm` takes it), to a largest component of 1 (MAX_COMPONENT), or as it is (LITERAL);
    a row that cancels to (max |component| <= 1e-9) zero is exactly zero."""
    peak = np.abs(commands).max(axis=1, keepdims=True)
    blend = Blend(blend)
    with np.errstate(divide="ignore", invalid="ignore"):
        if blend is Blend.FIXED_SPEED:
            scaled = commands / np.sqrt([[row.dot(row)] for row in commands])
        elif blend is Blend.MAX_COMPONENT:
            scaled = commands / peak
        else:
            scaled = commands
    return np.where(peak <= _ZERO_COMMAND, 0.0, scaled)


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
            action = int(select_actions(self.q[[state]], epsilon, rng, self._explore_others)[0])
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
        state_actions[active] = select_actions(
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
            target += self.config.discount * float(next_weights @ best_values(self.q))
        td_error = target - value
        self.q[acting, actions] += self._step_size() * td_error * weights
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
    if method is Method.TILES:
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
