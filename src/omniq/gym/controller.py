"""Any Gymnasium policy of omniq's environments as a controller of the study's test protocol."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium
import numpy as np

from omniq.errors import OmniqError
from omniq.gym.base import OmniqEnv
from omniq.gym.reaching import OneTargetEnv
from omniq.gym.wrappers import DiscreteActions
from omniq.learning.agents import NO_ACTION
from omniq.task.policies import ObservationPolicy


def policy_controller(policy: Callable[[Any], Any], env: gymnasium.Env | None = None) -> ObservationPolicy:
    """A controller for the study's test protocol (`omniq.task.evaluation.evaluate`) that acts with
    `policy`, a callable from `env`'s observation to an action in `env`'s action space (an SB3 model:
    ``lambda obs: model.predict(obs, deterministic=True)[0]``).

    `env` (default: a plain ``omniq/TargetReaching-v1``, Box actions; any of omniq's ids) is the env the
    policy acts in, wrapped as it was in training: its ``ObservationWrapper`` s build the policy's
    observation from the task's, its ``ActionWrapper`` s (`DiscreteActions`) turn the policy's action
    into the twist. Other wrappers must change neither space (TimeLimit, OrderEnforcing, the env
    checker); one that does is refused. A `DiscreteActions` index is logged as the decision's action, as the tabular learners'."""
    env = env if env is not None else OneTargetEnv()
    chain: list[gymnasium.Wrapper] = []  # outermost first
    inner: gymnasium.Env = env
    while isinstance(inner, gymnasium.Wrapper):
        chain.append(inner)
        inner = inner.env
    if not isinstance(inner, OmniqEnv):
        raise OmniqError(
            f"policy_controller needs one of omniq's Gymnasium environments, got {type(inner).__name__}"
        )
    for wrapper in chain:
        changes = (
            wrapper.observation_space != wrapper.env.observation_space
            or wrapper.action_space != wrapper.env.action_space
        )
        if changes and not isinstance(wrapper, (gymnasium.ObservationWrapper, gymnasium.ActionWrapper)):
            raise OmniqError(
                f"{type(wrapper).__name__} changes a space outside an ObservationWrapper or ActionWrapper; "
                "policy_controller follows those and wrappers that change neither the observation nor the action"
            )
    observers = [w for w in reversed(chain) if isinstance(w, gymnasium.ObservationWrapper)]
    actors = [w for w in chain if isinstance(w, gymnasium.ActionWrapper)]

    def observe(observation: Mapping[str, np.ndarray]) -> Any:
        seen = inner.observation_of(observation)
        for wrapper in observers:
            seen = wrapper.observation(seen)
        return seen

    def act(action: Any) -> tuple[np.ndarray, int]:
        index = NO_ACTION
        for wrapper in actors:
            given, action = action, wrapper.action(action)
            if isinstance(wrapper, DiscreteActions):
                index = int(given)
        return action, index

    return ObservationPolicy(policy, observe, act, inner.task.partition)
