"""Fuzzy sets of distance and angle to the target, fuzzified states and state weights.

The paper (Lee, Park, Kim, section IV, Fig. 2, Table III) fuzzifies the target's position
relative to the robot with distance sets D1..Dn and angle sets B1..Bm; a fuzzified state is a
pair (D_i, B_k) whose membership is the product of the two memberships. Both families are
Ruspini partitions (memberships sum to 1), so the state memberships sum to 1 as well and at
most four states are active at once.

State index = distance_index * n_angle + angle_index (0-based): index 0 is S1 = (D1, B1), the
goal state "FIN"; with the default partition S1..S8 are near (D1) and S9..S16 far (D2).

Angles are in radians, measured counter-clockwise from the robot's forward axis; any real
value is accepted and wrapped. For n_angle = 8: B1 ahead, B3 left, B5 behind, B7 right.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from omniq.errors import ConfigError

__all__ = ["GOAL_STATE", "FuzzyPartition", "crisp_grid", "state_weights"]

GOAL_STATE = 0  # S1 = (D1, B1): near and ahead, the paper's "FIN"
_TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class FuzzyPartition:
    """Distance x angle fuzzy partition of the target's position relative to the robot.

    Attributes:
        robot_radius: r in metres; distances are expressed in units of r.
        distance_breakpoints: increasing breakpoints b_1 < ... < b_n in units of r. D1 is a
            left shoulder (1 for d <= b_1 r, linear to 0 at b_2 r), the last set a right
            shoulder, the inner sets triangles peaked at their breakpoint. One breakpoint
            gives a single constant set.
        n_angle: number of triangular angle sets B_k, centred at (k-1) 2 pi / n_angle with
            half-width 2 pi / n_angle, wrapping around +-pi.
        max_distance: D_max in units of r (eq. (3): 10 r); the outer end of the last
            distance set's crisp cell, used only by `cell_centre`.
    """

    robot_radius: float = 0.15
    distance_breakpoints: tuple[float, ...] = (2.0, 6.0)
    n_angle: int = 8
    max_distance: float = 10.0

    def __post_init__(self) -> None:
        breakpoints = tuple(float(b) for b in self.distance_breakpoints)
        object.__setattr__(self, "distance_breakpoints", breakpoints)
        if not self.robot_radius > 0.0:
            raise ConfigError(f"robot_radius must be positive, got {self.robot_radius}")
        if not breakpoints:
            raise ConfigError("distance_breakpoints must not be empty")
        if any(b >= c for b, c in zip(breakpoints, breakpoints[1:])):
            raise ConfigError(f"distance_breakpoints must increase strictly, got {breakpoints}")
        if int(self.n_angle) != self.n_angle or self.n_angle < 1:
            raise ConfigError(f"n_angle must be a positive integer, got {self.n_angle}")
        object.__setattr__(self, "n_angle", int(self.n_angle))
        if not self.max_distance > breakpoints[-1]:
            raise ConfigError(
                f"max_distance ({self.max_distance}) must exceed the last breakpoint ({breakpoints[-1]})"
            )

    @property
    def n_distance(self) -> int:
        """Number of distance sets."""
        return len(self.distance_breakpoints)

    @property
    def n_states(self) -> int:
        """Number of fuzzified states (n_distance * n_angle)."""
        return self.n_distance * self.n_angle

    def distance_memberships(self, distance: float) -> np.ndarray:
        """Memberships (n_distance,) of a distance in metres; they sum to 1."""
        if not np.isfinite(distance):
            raise ValueError(f"distance must be finite, got {distance}")
        breakpoints = self.distance_breakpoints
        x = distance / self.robot_radius
        mu = np.zeros(self.n_distance)
        if x <= breakpoints[0]:
            mu[0] = 1.0
        elif x >= breakpoints[-1]:
            mu[-1] = 1.0
        else:
            j = int(np.searchsorted(breakpoints, x, side="right")) - 1
            t = (x - breakpoints[j]) / (breakpoints[j + 1] - breakpoints[j])
            mu[j] = 1.0 - t
            mu[j + 1] = t
        return mu

    def angle_memberships(self, angle: float) -> np.ndarray:
        """Memberships (n_angle,) of an angle in radians (any real value); they sum to 1."""
        if not np.isfinite(angle):
            raise ValueError(f"angle must be finite, got {angle}")
        position = np.mod(angle, _TWO_PI) / (_TWO_PI / self.n_angle)
        lower = int(np.floor(position))
        t = position - lower
        mu = np.zeros(self.n_angle)
        mu[lower % self.n_angle] += 1.0 - t
        mu[(lower + 1) % self.n_angle] += t
        return mu

    def memberships(self, distance: float, angle: float) -> np.ndarray:
        """State memberships (n_states,): product t-norm of distance and angle memberships."""
        return np.outer(self.distance_memberships(distance), self.angle_memberships(angle)).ravel()

    def weights(self, distance: float, angle: float) -> np.ndarray:
        """State weights (n_states,): memberships normalised to sum to 1."""
        return state_weights(self.memberships(distance, angle))

    def dominant_state(self, distance: float, angle: float) -> int:
        """Index of the state with the largest membership; ties go to the lowest index.

        The same index as ``argmax(memberships(distance, angle))``, from the (at most four) products
        of the nonzero memberships: the other states' memberships are 0, below the largest one."""
        best, best_index = -1.0, 0
        for i, mu_d in self._active_distance_sets(distance):
            for k, mu_a in self._active_angle_sets(angle):
                mu = mu_d * mu_a
                index = i * self.n_angle + k
                if mu > best or (mu == best and index < best_index):
                    best, best_index = mu, index
        return best_index

    def _active_distance_sets(self, distance: float) -> list[tuple[int, float]]:
        """(index, membership) of the distance sets `distance_memberships` may make nonzero."""
        if not math.isfinite(distance):
            raise ValueError(f"distance must be finite, got {distance}")
        breakpoints = self.distance_breakpoints
        x = distance / self.robot_radius
        if x <= breakpoints[0]:
            return [(0, 1.0)]
        if x >= breakpoints[-1]:
            return [(self.n_distance - 1, 1.0)]
        j = bisect.bisect_right(breakpoints, x) - 1
        t = (x - breakpoints[j]) / (breakpoints[j + 1] - breakpoints[j])
        return [(j, 1.0 - t), (j + 1, t)]

    def _active_angle_sets(self, angle: float) -> list[tuple[int, float]]:
        """(index, membership) of the angle sets `angle_memberships` may make nonzero (Python
        floats: the same IEEE operations as its numpy ones, Python's % being numpy's mod)."""
        if not math.isfinite(angle):
            raise ValueError(f"angle must be finite, got {angle}")
        position = float(angle) % _TWO_PI / (_TWO_PI / self.n_angle)
        lower = math.floor(position)
        t = position - lower
        first, second = lower % self.n_angle, (lower + 1) % self.n_angle
        if first == second:  # a single set: both shares land on it, added as `angle_memberships` does
            return [(first, 0.0 + (1.0 - t) + t)]
        return [(first, 1.0 - t), (second, t)]

    def support(self, state: int) -> tuple[float, float]:
        """(distance m, |angle| rad) beyond which `state` has membership 0, so it cannot be dominant:
        its distance set is 0 from the next breakpoint on, its angle set from one set's width away
        from its peak (for the first angle set, |angle| is measured from ahead). inf where unbounded."""
        self._check_state(state)
        distance_index, angle_index = divmod(state, self.n_angle)
        breakpoints = self.distance_breakpoints
        far = math.inf if distance_index + 1 >= self.n_distance else breakpoints[distance_index + 1]
        angle = _TWO_PI / self.n_angle if self.n_angle > 1 and angle_index == 0 else math.inf
        return far * self.robot_radius, angle

    def state_name(self, index: int) -> str:
        """The paper's 1-based name of a 0-based state index: 0 -> "S1"."""
        self._check_state(index)
        return f"S{index + 1}"

    def cell_centre(self, state: int) -> tuple[float, float]:
        """(distance m, angle rad) at the centre of the state's crisp cell.

        The crisp cell of a state is where it is dominant. Along distance, neighbouring sets
        cross at the midpoints of their breakpoints; the first cell starts at 0, the last one
        ends at max_distance (D_max). The centre is the midpoint of the cell: for the default
        partition D1 -> 2 r (cell [0, 4 r]) and D2 -> 7 r (cell [4 r, 10 r]). The angle
        centre is the set's peak (k-1) 2 pi / n_angle, wrapped into (-pi, pi].
        """
        self._check_state(state)
        distance_index, angle_index = divmod(state, self.n_angle)
        breakpoints = np.asarray(self.distance_breakpoints)
        edges = np.concatenate(([0.0], 0.5 * (breakpoints[:-1] + breakpoints[1:]), [self.max_distance]))
        distance = 0.5 * (edges[distance_index] + edges[distance_index + 1]) * self.robot_radius
        signed_index = angle_index if 2 * angle_index <= self.n_angle else angle_index - self.n_angle
        angle = float(signed_index * _TWO_PI / self.n_angle)  # the peak, taken in (-pi, pi]
        return float(distance), angle

    def _check_state(self, state: int) -> None:
        if not 0 <= state < self.n_states:
            raise ValueError(f"state index {state} outside 0..{self.n_states - 1}")


def state_weights(memberships: np.ndarray) -> np.ndarray:
    """Normalised memberships mu / sum(mu); the paper's 0.5, 0.3, 0.1 -> 1/1.8, 0.6/1.8, 0.2/1.8."""
    mu = np.asarray(memberships, dtype=float)
    total = mu.sum()
    if np.any(mu < 0.0) or not total > 0.0:
        raise ValueError("memberships must be non-negative with a positive sum")
    return mu / total


def crisp_grid(n_distance: int, n_angle: int, robot_radius: float = 0.15) -> FuzzyPartition:
    """A finer partition for the "more crisp states" study.

    Distance breakpoints are linspace(2, 9, n_distance) in units of r, so the crisp distance
    cells refine the whole range out to D_max = 10 r (the paper's D1/D2 split is at 4 r);
    n_angle angle sets.
    """
    if int(n_distance) != n_distance or n_distance < 1:
        raise ValueError(f"n_distance must be a positive integer, got {n_distance}")
    breakpoints = tuple(float(b) for b in np.linspace(2.0, 9.0, int(n_distance)))
    return FuzzyPartition(robot_radius=robot_radius, distance_breakpoints=breakpoints, n_angle=int(n_angle))
