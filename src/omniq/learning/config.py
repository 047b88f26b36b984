"""What a learner is configured with: the method, the blend of weighted actions, the Q-learning
hyperparameters. Every config validates in `__post_init__` and raises `ConfigError`."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from omniq.errors import ConfigError


class Method(str, Enum):
    """Which learner."""

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    CONVENTIONAL = "conventional"  # crisp states, Table I
    FUZZY = "fuzzy"  # the paper's weighted actions, dominant-state update, Table II
    FQL = "fql"  # classic fuzzy Q-learning: every active state updated
    TILES = "tiles"  # linear Q over tile-coded (distance, angle) features (omniq.learning.tiles)


METHOD_NAMES: tuple[str, ...] = tuple(m.value for m in Method)
MAX_EPISODES = 100_000  # the most episodes of a training run's phase (curriculum cap, continuation)


def parse_enum(kind: type[Enum], value: object, what: str) -> Enum:
    """`value` as a member of `kind`; ConfigError listing the choices otherwise."""
    try:
        return kind(value)
    except ValueError:
        choices = ", ".join(member.value for member in kind)
        raise ConfigError(f"unknown {what} {value!r}; choose one of {choices}") from None


class Blend(str, Enum):
    """How the weighted actions become one command."""

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    LITERAL = "literal"  # a_F of eq. (2) as it is
    FIXED_SPEED = "fixed-speed"  # a_F rescaled to the length of one unit action
    MAX_COMPONENT = "max-component"  # a_F rescaled so its largest component is full speed


BLEND_NAMES: tuple[str, ...] = tuple(b.value for b in Blend)
EXPLORE_AMONG: tuple[str, ...] = ("all", "others")  # QLearningConfig.explore_among


@dataclass(frozen=True)
class QLearningConfig:
    """Hyperparameters shared by all learners.

    Attributes:
        learning_rate: alpha of eq. (1).
        discount: gamma of eq. (1).
        epsilon_start, epsilon_decay, epsilon_floor: epsilon-greedy schedule of the curriculum,
            decayed exponentially per episode down to the floor.
        continuation_epsilon_start: where the continuation's own schedule starts; it decays
            by `epsilon_decay` per continuation episode down to `epsilon_floor`, so it does not
            depend on how long the curriculum ran. 0.2 is about where the curriculum's schedule
            stands after the study's typical curriculum (150 episodes: 0.99^150 = 0.22).
        explore_among: where an exploratory action is drawn from: "all" six actions (the
            default, so the greedy one may come up), or "others", the five actions other than
            the greedy one (the paper's wording, "the other actions").
        alpha_decay: the learning rate's decay: update t (0-based, counted per learner) learns at
            learning_rate / (1 + alpha_decay * t). 0 (the default) keeps the paper's constant rate.
    """

    learning_rate: float = 0.1
    discount: float = 0.9
    epsilon_start: float = 1.0
    epsilon_decay: float = 0.99
    epsilon_floor: float = 0.05
    explore_among: str = "all"
    continuation_epsilon_start: float = 0.2
    alpha_decay: float = 0.0

    def __post_init__(self) -> None:
        decay = self.alpha_decay
        if isinstance(decay, bool) or not isinstance(decay, (int, float)) or not 0.0 <= decay < float("inf"):
            raise ConfigError(f"alpha_decay must be a non-negative finite number, got {decay!r}")
        if self.explore_among not in EXPLORE_AMONG:
            raise ConfigError(
                f"explore_among must be one of {', '.join(EXPLORE_AMONG)}, got {self.explore_among!r}"
            )
        names = (
            "learning_rate", "discount", "epsilon_start", "epsilon_decay", "epsilon_floor", "continuation_epsilon_start",
        )  # fmt: skip
        for name in names:
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"{name} must lie in [0, 1], got {value}")

    def rate(self, update: int) -> float:
        """The learning rate of the 0-based update `update`: learning_rate / (1 + alpha_decay * update)
        (exactly `learning_rate` at the default alpha_decay 0)."""
        return self.learning_rate / (1.0 + self.alpha_decay * update)

    def epsilon(self, episode: int) -> float:
        """Exploration rate of a 0-based episode: max(floor, start * decay**episode)."""
        if episode < 0:
            raise ValueError(f"episode must be non-negative, got {episode}")
        return max(self.epsilon_floor, self.epsilon_start * self.epsilon_decay**episode)

    def continuation_epsilon(self, episode: int) -> float:
        """Exploration rate of the 0-based continuation episode `episode` (counted from the
        continuation's start): max(floor, continuation start * decay**episode)."""
        if episode < 0:
            raise ValueError(f"episode must be non-negative, got {episode}")
        return max(self.epsilon_floor, self.continuation_epsilon_start * self.epsilon_decay**episode)
