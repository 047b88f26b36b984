"""The oracle: no learning, drives straight at the target while turning to face it.

It translates at full speed (the speed of one unit action) straight at the target and turns at
the same time, which no learner can do (a fixed-speed command shares its unit length between
translation and rotation); so it bounds from below the elapsed time of every learner whose
translation is never faster than one action: conventional, and the fixed-speed and literal
blends. The max-component blend can translate up to sqrt(2) times faster along diagonals.
"""

from __future__ import annotations

import numpy as np

from omniq.learning.agents import Decision
from omniq.learning.fuzzy import FuzzyPartition

TURN_GAIN = 2.0  # normalised yaw command per radian of bearing (saturates at 1)


class Oracle:
    """Straight-line pursuit: the translation points at the target, the yaw turns towards it."""

    method = "oracle"

    def __init__(self, partition: FuzzyPartition | None = None) -> None:
        self.partition = partition or FuzzyPartition()

    def greedy(self, distance: float, angle: float) -> Decision:
        """Full speed towards the target (unit translation) and a proportional turn."""
        translation = np.array([np.cos(angle), np.sin(angle)])
        command = np.array([*translation, np.clip(TURN_GAIN * angle, -1.0, 1.0)])
        return Decision.of_command(self.partition, distance, angle, command)
