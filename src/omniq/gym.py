"""omniq as a Gymnasium environment: ``gymnasium.make("omniq/TargetReaching-v0")``.

Importing this module registers the id (Gymnasium 1.x has no entry-point plugins); it is the
only omniq module that imports Gymnasium (``pip install -e ".[gym]"``).

## Description

A three-omniwheel (kiwi-drive) robot on a 4 m x 4 m floor drives to targets shown one after
another. `TargetReachingEnv` wraps the very dm_control task of `omniq.task.env.make_env` (same
physics, same reward, same target logic); every keyword of `make_env` (``targets``, ``task``,
``partition``, ``start_pose``, ``model``, ``time_limit``) passes through ``gymnasium.make``.

## Action Space

``Box(-1, 1, (3,), float32)`` (float64 actions are accepted too), the normalised body twist,
scaled by the task's top speeds and held for one control period (0.5 s); values outside [-1, 1]
are clipped:

| index | action | unit |
|---|---|---|
| 0 | forward velocity vx (1 = 0.5 m/s) | normalised |
| 1 | leftward velocity vy (1 = 0.5 m/s) | normalised |
| 2 | yaw rate wz, counter-clockwise (1 = pi/4 rad/s) | normalised |

`DiscreteActions` makes it ``Discrete(6)``: Table IV's FWD, BWD, LEFT, RIGHT, CW, CCW (the unit
twists of `omniq.learning.agents.ACTIONS`), as the paper's conventional learner acts.

## Observation Space

A ``Dict`` of float64 ``Box`` es, the dm_control observation as it is:

| key | shape | what | unit |
|---|---|---|---|
| ``target_distance`` | (1,) | distance from the robot to the target (0 to inf) | m |
| ``target_angle`` | (1,) | bearing of the target, counter-clockwise from the robot's forward axis (-pi to pi) | rad |
| ``base_pose`` | (3,) | world x, y of the chassis and its yaw | m, m, rad |
| ``base_twist`` | (3,) | measured body vx, vy and wz | m/s, m/s, rad/s |
| ``target_position`` | (2,) | world x, y of the target (within the arena) | m |

The first two are what the paper's learners see. `FuzzyObservation` adds ``memberships``
(``Box(0, 1, (16,), float64)``, summing to 1) and ``dominant_state`` (``Discrete(16)``, 0 is S1).

## Rewards

The paper's eq. (3) for the target being chased, after the step: ``-alpha min(d, Dmax) - beta
|theta|`` with alpha = 1 per m, beta = 0.5 per rad, Dmax = 1.5 m (``TaskConfig`` holds them).

## Starting State

At rest at ``start_pose`` (default the origin facing +x), the first target shown. The task draws
no random numbers, so an episode is a function of its targets, start pose and actions.

## Episode End

- ``terminated``: every target had its turn and the last one was reached (no bootstrapping, as
  omniq's learners). A target is reached when the dominant fuzzy state is S1 (nearer than 0.6 m
  and within 22.5 deg of ahead), checked every 32 ms of physics; the next target then appears.
- ``truncated``: the episode ended on a missed last target (a target not reached within
  ``target_time_limit``, 20 s, counts as missed and the next one appears) or on the time limit
  (every target's limit plus one control period; a learner bootstraps through it).

## Arguments

``gymnasium.make(ENV_ID, render_mode=None | "rgb_array", camera="track", width=640, height=480,
**make_env_options)``; ``reset(seed=..., options={"targets": [[x, y], ...], "start_pose": (x, y,
yaw)})`` sets the targets (and start pose) of this and later episodes. ``render_mode="rgb_array"``:
an offscreen (EGL, loaded at the first frame: `omniq.gl`) frame from the ``camera``.

## Info

``targets_reached``, ``targets_missed``, ``targets`` (how many), ``target_index`` (1-based
index of the target shown now), ``sim_time`` (s).

## Evaluating a policy

`policy_controller` turns a callable from this env's (possibly wrapped) observation to its
action into a controller for the study's test protocol (`omniq.evaluate_policy`).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import gymnasium
import gymnasium.utils
import numpy as np
from gymnasium import spaces

from omniq.errors import OmniqError
from omniq.learning.agents import ACTIONS, NO_ACTION
from omniq.learning.fuzzy import FuzzyPartition
from omniq.sim.rendering import FrameRenderer
from omniq.task.env import TargetReaching, make_env
from omniq.task.policies import ObservationPolicy

__all__ = ["ENV_ID", "DiscreteActions", "FuzzyObservation", "TargetReachingEnv", "policy_controller"]

ENV_ID = "omniq/TargetReaching-v0"
_INF = np.inf
_MAKE_ENV_OPTIONS = frozenset(inspect.signature(make_env).parameters)


class TargetReachingEnv(gymnasium.Env):
    """The omniwheel robot reaching targets one after another (see the module docstring)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        camera: str = "track",
        width: int = 640,
        height: int = 480,
        **make_env_options: Any,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise OmniqError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        unknown = set(make_env_options) - _MAKE_ENV_OPTIONS
        if unknown:
            raise OmniqError(
                f"unknown environment option(s): {', '.join(sorted(unknown))}; "
                f"make_env takes {', '.join(sorted(_MAKE_ENV_OPTIONS))}"
            )
        self.render_mode = render_mode
        self._env = make_env(**make_env_options)
        self._camera, self._size = camera, (width, height)
        self._renderer = None
        self._done = True
        h = self.task.config.arena_half_size
        f64 = np.float64
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.observation_space = spaces.Dict(
            {
                "target_distance": spaces.Box(0.0, _INF, (1,), f64),
                "target_angle": spaces.Box(-np.pi, np.pi, (1,), f64),
                "base_pose": spaces.Box(
                    np.array([-_INF, -_INF, -np.pi]), np.array([_INF, _INF, np.pi]), (3,), f64
                ),
                "base_twist": spaces.Box(-_INF, _INF, (3,), f64),
                "target_position": spaces.Box(-h, h, (2,), f64),
            }
        )
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.task.config.control_period)}

    @property
    def task(self) -> TargetReaching:
        """The dm_control task (targets, outcomes, events, partition, config)."""
        return self._env.task

    @property
    def physics(self):
        """The `OmniPhysics` being simulated."""
        return self._env.physics

    def observation_of(self, observation: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """This env's observation of a dm_control observation of its task (float64 copies)."""
        return {
            key: np.asarray(observation[key], dtype=np.float64).copy()
            for key in self.observation_space.spaces
        }

    def _observation(self, timestep) -> dict[str, np.ndarray]:
        return self.observation_of(timestep.observation)

    def _info(self) -> dict[str, Any]:
        outcomes = self.task.outcomes
        return {
            "targets_reached": sum(o.reached for o in outcomes),
            "targets_missed": sum(o.ended_s is not None and not o.reached for o in outcomes),
            "targets": len(self.task.targets),
            "target_index": len(outcomes),
            "sim_time": float(self.physics.data.time),
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"targets", "start_pose"}
        if unknown:
            raise OmniqError(f"unknown reset option(s): {', '.join(sorted(unknown))}")
        if "targets" in options or "start_pose" in options:
            self.task.set_targets(options.get("targets", self.task.targets), options.get("start_pose"))
        timestep = self._env.reset()
        self._done = False
        return self._observation(timestep), self._info()

    def step(self, action):
        if self._done:
            raise gymnasium.error.ResetNeeded("the episode has ended: call reset()")
        timestep = self._env.step(action)  # the task checks it: 3 finite numbers (ValueError)
        last = timestep.last()
        terminated = bool(last and self.task.goal_reached())  # as omniq.episodes.run_episode
        truncated = bool(last and not terminated)
        self._done = last
        return self._observation(timestep), float(timestep.reward), terminated, truncated, self._info()

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = FrameRenderer(self.physics.model.ptr, *self._size)
        return self._renderer.render(self.physics.data.ptr, self._camera)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()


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


def policy_controller(policy: Callable[[Any], Any], env: gymnasium.Env | None = None) -> ObservationPolicy:
    """A controller for the study's test protocol (`omniq.task.evaluation.evaluate`) that acts with
    `policy`, a callable from `env`'s observation to an action in `env`'s action space (an SB3 model:
    ``lambda obs: model.predict(obs, deterministic=True)[0]``).

    `env` (default: the plain environment, Box actions) is the environment the policy acts in, wrapped
    as it was in training: its ``ObservationWrapper`` s build the policy's observation from the
    task's, its ``ActionWrapper`` s (`DiscreteActions`) turn the policy's action into the twist. Other
    wrappers must change neither space (TimeLimit, OrderEnforcing, the env checker); one that does is
    refused. A `DiscreteActions` index is logged as the decision's action, as the tabular learners'."""
    env = env if env is not None else TargetReachingEnv()
    chain: list[gymnasium.Wrapper] = []  # outermost first
    inner: gymnasium.Env = env
    while isinstance(inner, gymnasium.Wrapper):
        chain.append(inner)
        inner = inner.env
    if not isinstance(inner, TargetReachingEnv):
        raise OmniqError(f"policy_controller needs an omniq TargetReachingEnv, got {type(inner).__name__}")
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


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="omniq.gym:TargetReachingEnv")
