"""The oracle: no learning, drives straight at the target while turning to face it.

It obeys the same per-axis speed limits as the learners (a unit command component is full speed)
and so gives the lower bound on elapsed time that the learned policies are compared with.
"""

from __future__ import annotations

import numpy as np

from omniq.agents import NO_ACTION, Decision
from omniq.fuzzy import FuzzyPartition

TURN_GAIN = 2.0  # normalised yaw command per radian of bearing (saturates at 1)


class Oracle:
    """Straight-line pursuit: the translation points at the target, the yaw turns towards it."""

    method = "oracle"

    def __init__(self, partition: FuzzyPartition | None = None) -> None:
        self.partition = partition or FuzzyPartition()

    def greedy(self, distance: float, angle: float) -> Decision:
        """Full speed towards the target (largest component 1) and a proportional turn."""
        direction = np.array([np.cos(angle), np.sin(angle)])
        translation = direction / np.max(np.abs(direction))
        command = np.array([*translation, np.clip(TURN_GAIN * angle, -1.0, 1.0)])
        memberships = self.partition.memberships(distance, angle)
        return Decision(
            memberships=memberships,
            weights=self.partition.weights(distance, angle),
            dominant_state=int(np.argmax(memberships)),
            dominant_action=NO_ACTION,
            state_actions=np.full(self.partition.n_states, NO_ACTION),
            command=command,
        )
