"""Linear Q-learning over tile-coded (distance, angle) features: a function-approximation baseline.

Tile coding (Sutton and Barto, *Reinforcement Learning*, 2nd ed., section 9.5.4): `TileCoding`
covers the target's (distance, angle) with `n_tilings` grids of `distance_tiles` x `angle_tiles`
tiles, each grid displaced from the first by t/n_tilings of a tile along the displacement vector
(1, 3) (their asymmetric offsets). Distance runs from 0 to the learner partition's D_max (10 r,
farther is coded as D_max; one more tile per tiling takes the displaced edge), angle over the whole
turn and wraps around +-pi. A point is in exactly one tile of each tiling: its feature vector x(s)
has `n_tilings` ones among `n_features`.

`TileCodedQ` learns Q(s, a) = w_a . x(s), semi-gradient one-step Q-learning (eq. (1) with the
gradient x(s)): w_a += alpha / n_tilings * (r + gamma max_b Q(s', b) - Q(s, a)) x(s), so that
Q(s, a) itself moves by alpha times the TD error, as a table entry does. It acts epsilon-greedily
with one action at a time (the conventional learner's rule, the same action set). The goal is the
crisp goal cell, as for the tabular learners: where the partition's S1 is dominant, the learner
sends no command, does not learn, and a next state there is worth 0.

What a log's ``/state`` holds for this learner: ``memberships`` is x(s), 1 at the active tiles
(feature index = (tiling * (distance_tiles + 1) + distance tile) * angle_tiles + angle tile);
``weights`` is x(s) / n_tilings, each tile's share of Q(s, a); ``dominant_state`` is the crisp cell
of the partition (S1..S16 with the default one), ``dominant_action`` the action taken.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from omniq.learning.actions import DEFAULT_ACTIONS
from omniq.learning.base import GOAL_STATE, NO_ACTION, Agent, Decision, select_actions
from omniq.learning.config import Blend, Method, QLearningConfig
from omniq.learning.fuzzy import FuzzyPartition

__all__ = ["TileCodedQ", "TileCoding"]

_TWO_PI = 2.0 * math.pi
DISPLACEMENT = (1, 3)  # Sutton and Barto's displacement vector for two dimensions


@dataclass(frozen=True)
class TileCoding:
    """`n_tilings` displaced grids over (distance in [0, max_distance] m, angle); see the module."""

    max_distance: float = 1.5  # m: D_max = 10 r of the paper's partition
    n_tilings: int = 8
    distance_tiles: int = 4  # tiles across [0, max_distance] per tiling (0.375 m each by default)
    angle_tiles: int = 8  # tiles across the whole turn per tiling (45 degrees each)

    def __post_init__(self) -> None:
        if not self.max_distance > 0:
            raise ValueError(f"max_distance must be positive, got {self.max_distance}")
        for name in ("n_tilings", "distance_tiles", "angle_tiles"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")

    @property
    def tiles_per_tiling(self) -> int:
        """Tiles of one tiling: one more along distance for the displaced edge."""
        return (self.distance_tiles + 1) * self.angle_tiles

    @property
    def n_features(self) -> int:
        """Length of the feature vector."""
        return self.n_tilings * self.tiles_per_tiling

    def active(self, distance: float, angle: float) -> np.ndarray:
        """Feature indices (n_tilings,) of the tiles that contain (distance m, angle rad), one per
        tiling, increasing."""
        if not (math.isfinite(distance) and math.isfinite(angle)):
            raise ValueError(f"distance and angle must be finite, got {distance}, {angle}")
        x = min(max(distance, 0.0), self.max_distance) / self.max_distance * self.distance_tiles
        y = (angle % _TWO_PI) / _TWO_PI * self.angle_tiles
        tilings = np.arange(self.n_tilings)
        i = np.floor(x + tilings * DISPLACEMENT[0] / self.n_tilings).astype(int)
        j = np.floor(y + tilings * DISPLACEMENT[1] / self.n_tilings).astype(int) % self.angle_tiles
        return (tilings * (self.distance_tiles + 1) + i) * self.angle_tiles + j

    def features(self, distance: float, angle: float) -> np.ndarray:
        """The binary feature vector x(s) (n_features,): 1 at the active tiles."""
        x = np.zeros(self.n_features)
        x[self.active(distance, angle)] = 1.0
        return x


class TileCodedQ(Agent):
    """Linear Q-learning over `TileCoding` features; `q` holds the weights (n_features, n_actions)."""

    method = Method.TILES.value

    def __init__(
        self,
        partition: FuzzyPartition | None = None,
        config: QLearningConfig | None = None,
        blend: Blend | str = Blend.FIXED_SPEED,
        actions: int = DEFAULT_ACTIONS,
        coding: TileCoding | None = None,
    ) -> None:
        partition = partition if partition is not None else FuzzyPartition()
        self.coding = coding or TileCoding(max_distance=partition.max_distance * partition.robot_radius)
        super().__init__(partition, config, blend, actions)

    def parameter_shape(self) -> tuple[int, ...]:
        """The weights: one row per feature, one column per action."""
        return (self.coding.n_features, self.actions.n)

    def values(self, distance: float, angle: float) -> np.ndarray:
        """Q(s, .) (n_actions,) at (distance, angle)."""
        return self.q[self.coding.active(distance, angle)].sum(axis=0)

    def state_table(self) -> np.ndarray:
        """Q at the centre of each crisp cell of the partition (n_states, n_actions)."""
        centres = (self.partition.cell_centre(s) for s in range(self.partition.n_states))
        return np.array([self.values(distance, angle) for distance, angle in centres])

    def _decide(
        self, distance: float, angle: float, epsilon: float, rng: np.random.Generator | None
    ) -> Decision:
        tiles = self.coding.features(distance, angle)
        cell = self.partition.dominant_state(distance, angle)
        state_actions = np.full(self.partition.n_states, NO_ACTION)
        if cell == GOAL_STATE:
            action, command = NO_ACTION, np.zeros(3)
        else:
            values = self.values(distance, angle)
            action = int(select_actions(values[None], epsilon, rng, self._explore_others)[0])
            state_actions[cell] = action
            command = self.actions.twists[action].copy()
        return Decision(tiles, tiles / self.coding.n_tilings, cell, action, state_actions, command)

    def update(
        self,
        decision: Decision,
        reward: float,
        next_distance: float,
        next_angle: float,
        terminal: bool,
    ) -> float:
        """Semi-gradient Q-learning on the active tiles of the decision; no-op at the goal."""
        action = decision.dominant_action
        if decision.dominant_state == GOAL_STATE or action == NO_ACTION:
            return 0.0
        tiles = np.flatnonzero(decision.memberships)
        target = reward
        if not terminal and self.partition.dominant_state(next_distance, next_angle) != GOAL_STATE:
            target += self.config.discount * float(self.values(next_distance, next_angle).max())
        td_error = target - float(self.q[tiles, action].sum())
        self.q[tiles, action] += self._step_size() / self.coding.n_tilings * td_error
        return float(td_error)
