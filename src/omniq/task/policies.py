"""A controller that decides from the whole observation: a policy of any library (a Gymnasium policy,
an SB3 model) run through the same episodes as omniq's learners (`omniq.task.episodes.run_episode`).

`run_episode` gives an `ObservationPolicy` the task's observation of each control step (as the
dm_control environment returns it); `observe` turns it into what the policy sees, `act` turns the
policy's action into the normalised twist (and the Table IV index logged as the decision's action,
or NO_ACTION). `omniq.gym.policy_controller` builds both from a (wrapped) Gymnasium environment.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from omniq.errors import ConfigError
from omniq.learning.agents import Decision
from omniq.learning.fuzzy import FuzzyPartition

Observe = Callable[[Mapping[str, np.ndarray]], Any]
Act = Callable[[Any], tuple[np.ndarray, int]]


class ObservationPolicy:
    """`policy` (observation -> action) as a controller of the test protocol; see the module docstring."""

    def __init__(
        self,
        policy: Callable[[Any], Any],
        observe: Observe,
        act: Act,
        partition: FuzzyPartition | None = None,
    ) -> None:
        self.policy, self.observe, self.act = policy, observe, act
        self.partition = partition or FuzzyPartition()

    def decide(self, observation: Mapping[str, np.ndarray], step: int = 1) -> Decision:
        """The decision of control step `step` (1-based) of an episode: the policy's action, as the twist
        it commands; ConfigError naming the step and the value where it does not give three finite numbers."""
        given = self.policy(self.observe(observation))
        refused = ConfigError(
            f"the policy's action at step {step} must give 3 finite twist numbers, got "
            f"{type(given).__name__} {given!r}"[:240]
        )
        if isinstance(given, (str, bytes, Mapping)) or given is None:
            raise refused
        try:
            twist, action = self.act(given)
            command = np.asarray(twist, dtype=np.float64)
        except (TypeError, ValueError, OverflowError, IndexError, KeyError):
            raise refused from None
        if command.shape != (3,) or not np.all(np.isfinite(command)):
            raise refused
        distance, angle = float(observation["target_distance"][0]), float(observation["target_angle"][0])
        return Decision.of_command(self.partition, distance, angle, command, action)
