"""omniq as a Gymnasium environment: ``gymnasium.make("omniq/TargetReaching-v0")``.

Importing this module registers the id (Gymnasium 1.x has no entry-point plugins); it is the
only omniq module that imports Gymnasium (``pip install -e ".[gym]"``).

`TargetReachingEnv` wraps the very dm_control task of `omniq.task.env.make_env` (same physics,
same reward, same target logic); every keyword of `make_env` (``targets``, ``task``,
``partition``, ``start_pose``, ``model``, ``time_limit``) passes through ``gymnasium.make``.

- action: ``Box(-1, 1, (3,), float64)``, the normalised body twist (vx, vy, wz), scaled by the
  task's top speeds (0.5 m/s, pi/4 rad/s) and held for one control period (0.5 s).
- observation: a ``Dict`` of float64 arrays, the dm_control observation as it is:
  ``target_distance`` (1,) m and ``target_angle`` (1,) rad in (-pi, pi], counter-clockwise from
  the robot's forward axis (what the paper's learners see); ``base_pose`` (3,) world x, y m and
  yaw rad; ``base_twist`` (3,) measured body vx, vy m/s and wz rad/s; ``target_position`` (2,)
  world x, y m. `FuzzyObservation` adds the fuzzy ``memberships`` and ``dominant_state``.
- reward: the paper's eq. (3) for the target being chased, -alpha min(d, Dmax) - beta |theta|.
- ``terminated``: the episode ended because every target had its turn and the last one was
  reached (no bootstrapping, as omniq's learners); ``truncated``: it ended on a missed last target
  or on the time limit (a learner bootstraps through it).
- ``reset(seed=..., options={"targets": [[x, y], ...], "start_pose": (x, y, yaw)})``: the targets
  (and start pose) of this and later episodes. The task itself draws no random numbers, so an
  episode is a function of its targets, start pose and actions.
- ``info``: ``targets_reached``, ``targets_missed``, ``targets`` (how many), ``target_index`` (1-based
  index of the target shown now), ``sim_time`` (s).
- ``render_mode="rgb_array"``: an offscreen (EGL) frame from the task's ``track`` camera
  (``camera=`` and ``width``/``height`` choose others).
"""

from __future__ import annotations

import inspect
from typing import Any, ClassVar

import gymnasium
import gymnasium.utils
import numpy as np
from gymnasium import spaces

from omniq.errors import OmniqError
from omniq.learning.fuzzy import FuzzyPartition
from omniq.sim.rendering import FrameRenderer
from omniq.task.env import TargetReaching, make_env

__all__ = ["ENV_ID", "FuzzyObservation", "TargetReachingEnv"]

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
        self.action_space = spaces.Box(-1.0, 1.0, (3,), f64)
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

    def _observation(self, timestep) -> dict[str, np.ndarray]:
        return {
            key: np.asarray(timestep.observation[key], dtype=np.float64).copy()
            for key in self.observation_space.spaces
        }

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


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="omniq.gym:TargetReachingEnv")
