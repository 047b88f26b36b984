"""Wrappers of omniq's Gymnasium environments: the fuzzy observation and Table IV's six actions."""

from __future__ import annotations

from typing import Any

import gymnasium
import gymnasium.utils
import numpy as np
from gymnasium import spaces

from omniq.errors import OmniqError
from omniq.learning.agents import ACTIONS
from omniq.learning.fuzzy import FuzzyPartition


class FuzzyObservation(gymnasium.ObservationWrapper, gymnasium.utils.RecordConstructorArgs):
    """Adds the fuzzified state of a `FuzzyPartition` to the observation (for tabular or deep agents).

    New keys: ``memberships`` (``Box(0, 1, (n_states,), float64)``, the product memberships of
    the target's distance and angle, summing to 1) and ``dominant_state`` (``Discrete(n_states)``,
    the 0-based index of the largest membership: 0 is the paper's S1, the goal).
    """

    def __init__(self, env: gymnasium.Env, partition: FuzzyPartition | None = None) -> None:
        gymnasium.utils.RecordConstructorArgs.__init__(self, partition=partition)
        gymnasium.ObservationWrapper.__init__(self, env)
        self.partition = partition if partition is not None else FuzzyPartition()
        n = self.partition.n_states
        base = env.observation_space
        if not isinstance(base, spaces.Dict) or not {"target_distance", "target_angle"} <= set(base.spaces):
            raise OmniqError(
                "FuzzyObservation needs a Dict observation with target_distance and target_angle"
            )
        self.observation_space = spaces.Dict(
            {
                **base.spaces,
                "memberships": spaces.Box(0.0, 1.0, (n,), np.float64),
                "dominant_state": spaces.Discrete(n),
            }
        )

    def observation(self, observation: dict[str, np.ndarray]) -> dict[str, Any]:
        distance, angle = float(observation["target_distance"][0]), float(observation["target_angle"][0])
        memberships = self.partition.memberships(distance, angle)
        return {**observation, "memberships": memberships, "dominant_state": np.int64(np.argmax(memberships))}


class DiscreteActions(gymnasium.ActionWrapper, gymnasium.utils.RecordConstructorArgs):
    """``Discrete(6)`` actions: Table IV's FWD, BWD, LEFT, RIGHT, CW, CCW, each a unit body twist held
    for one control period (`omniq.learning.agents.ACTIONS`), as the paper's learners choose them."""

    def __init__(self, env: gymnasium.Env) -> None:
        gymnasium.utils.RecordConstructorArgs.__init__(self)
        gymnasium.ActionWrapper.__init__(self, env)
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.twists = ACTIONS.astype(env.action_space.dtype)

    def action(self, action: Any) -> np.ndarray:
        """The twist of Table IV's action `action` (0..5)."""
        if not self.action_space.contains(action):
            raise OmniqError(
                f"a DiscreteActions action is one of 0..{len(ACTIONS) - 1}, got {action!r}"[:200]
            )
        return self.twists[int(action)].copy()
