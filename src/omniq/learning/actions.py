"""The action sets a learner chooses from: Table IV's six actions, or ten or eighteen finer ones.

An action is a normalised body twist (vx, vy, wz) in [-1, 1]^3 (Table IV with 1 m -> 1 and
pi/4 rad -> 1). Every action has unit Euclidean length, so a translation always runs at the fixed
speed ("the speed of the robot was fixed") and never faster than the oracle's bound.

- 6 (the default, Table IV): FWD, BWD, LEFT, RIGHT, CW, CCW.
- 10: the same six with the same indices, then the four diagonal translations FWD-LEFT,
  FWD-RIGHT, BWD-LEFT, BWD-RIGHT (unit length: 1/sqrt(2) per axis), so that the eight
  translation directions 45 degrees apart and the two rotations are all there.
- 18: the ten with the same indices, then the eight headings halfway between them (22.5, 67.5, ...,
  337.5 degrees, counter-clockwise from FWD, unit length), so that 16 translation directions
  22.5 degrees apart and the two rotations are all there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniq.errors import ConfigError

__all__ = ["ACTION_COUNTS", "ActionSet", "DEFAULT_ACTIONS", "action_set"]

_DIAGONAL = float(np.sqrt(0.5))
_TWISTS: dict[str, tuple[float, float, float]] = {
    "FWD": (1.0, 0.0, 0.0),
    "BWD": (-1.0, 0.0, 0.0),
    "LEFT": (0.0, 1.0, 0.0),
    "RIGHT": (0.0, -1.0, 0.0),
    "CW": (0.0, 0.0, -1.0),
    "CCW": (0.0, 0.0, 1.0),
    "FWD-LEFT": (_DIAGONAL, _DIAGONAL, 0.0),
    "FWD-RIGHT": (_DIAGONAL, -_DIAGONAL, 0.0),
    "BWD-LEFT": (-_DIAGONAL, _DIAGONAL, 0.0),
    "BWD-RIGHT": (-_DIAGONAL, -_DIAGONAL, 0.0),
}
_TWISTS.update(
    {
        f"H{degrees:g}": (float(np.cos(np.radians(degrees))), float(np.sin(np.radians(degrees))), 0.0)
        for degrees in np.arange(22.5, 360.0, 45.0)
    }
)  # the eight headings between the ten's: H22.5 (between FWD and FWD-LEFT), ..., H337.5
_NAMES: dict[int, tuple[str, ...]] = {6: tuple(_TWISTS)[:6], 10: tuple(_TWISTS)[:10], 18: tuple(_TWISTS)}
ACTION_COUNTS: tuple[int, ...] = tuple(_NAMES)
DEFAULT_ACTIONS = 6  # Table IV


@dataclass(frozen=True, eq=False)
class ActionSet:
    """The names and twists (n, 3) of a learner's actions; the twists are read-only."""

    names: tuple[str, ...]
    twists: np.ndarray

    def __post_init__(self) -> None:
        twists = np.array(self.twists, dtype=float)
        if twists.shape != (len(self.names), 3):
            raise ValueError(f"an action set needs one twist (3,) per name, got shape {twists.shape}")
        twists.setflags(write=False)
        object.__setattr__(self, "twists", twists)

    @property
    def n(self) -> int:
        """Number of actions."""
        return len(self.names)


def action_set(count: int = DEFAULT_ACTIONS) -> ActionSet:
    """The action set of `count` actions (6, 10 or 18, see the module docstring); ConfigError otherwise."""
    if isinstance(count, bool) or count not in _NAMES:
        choices = ", ".join(str(n) for n in ACTION_COUNTS[:-1]) + f" or {ACTION_COUNTS[-1]}"
        raise ConfigError(
            f"the number of actions must be {choices} (Table IV's 6, or 10 or 18 finer), got {count!r}"
        )
    names = _NAMES[count]
    return ActionSet(names, np.array([_TWISTS[name] for name in names]))
