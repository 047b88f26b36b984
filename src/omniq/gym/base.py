"""What omniq's Gymnasium environments share: the keywords checked where the env is made, the
spaces, the observation of the dm_control task, rendering, and one step (`OmniqEnv`)."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any, ClassVar

import dm_env
import gymnasium
import numpy as np
from gymnasium import spaces

from omniq.errors import ConfigError, OmniqError
from omniq.sim.rendering import FrameRenderer, camera_id
from omniq.task.batch_episodes import BatchWorld
from omniq.task.env import TargetReaching, make_env

RENDER_MODES = ("rgb_array",)
MAX_IMAGE_SIDE = 8192  # pixels: a frame's width or height
MAKE_ENV_OPTIONS = frozenset(inspect.signature(make_env).parameters)
RENDER_OPTIONS = ("render_mode", "camera", "width", "height")
_INF = np.inf


def _image_side(value: object, name: str) -> int:
    """A frame's `name` (width or height): an integer 1..MAX_IMAGE_SIDE; TypeError or ConfigError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(
            f"{name} must be an integer number of pixels (1 to {MAX_IMAGE_SIDE}), got {value!r}"[:200]
        )
    if not 1 <= value <= MAX_IMAGE_SIDE:
        raise ConfigError(f"{name} must be 1 to {MAX_IMAGE_SIDE} pixels, got {value}")
    return int(value)


def check_render_options(
    render_mode: object, camera: object, width: object, height: object
) -> tuple[int, int]:
    """The render keywords as `gymnasium.make` gave them, checked before anything is built: the frame's
    (width, height); TypeError for a wrong type, ConfigError (a ValueError) for a wrong value."""
    if render_mode is not None and not isinstance(render_mode, str):
        raise TypeError(f"render_mode must be None or 'rgb_array', got {render_mode!r}"[:200])
    if render_mode not in (None, *RENDER_MODES):
        raise ConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}"[:200])
    if camera is not None and not isinstance(camera, str):
        raise TypeError(f"camera must be a camera's name (a string) or None, got {camera!r}"[:200])
    return _image_side(width, "width"), _image_side(height, "height")


class OmniqEnv(gymnasium.Env):
    """The omniwheel robot and its dm_control task (`omniq.task.env.make_env`) as a Gymnasium env.

    Subclasses say which of `make_env`'s keywords they take (`excluded_options`) and what a reset
    does; the step, spaces, observation and rendering are the same for all."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 2}
    excluded_options: ClassVar[frozenset[str]] = frozenset()  # make_env keywords this env refuses

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        camera: str | None = "track",
        width: int = 640,
        height: int = 480,
        **make_env_options: Any,
    ) -> None:
        self._size = check_render_options(render_mode, camera, width, height)
        taken = MAKE_ENV_OPTIONS - self.excluded_options
        unknown = set(make_env_options) - taken
        if unknown:
            raise TypeError(
                f"{type(self).__name__} got unknown option(s) {', '.join(sorted(map(repr, unknown)))}; "
                f"it takes {', '.join(RENDER_OPTIONS)} and make_env's {', '.join(sorted(taken))}"
                + self._excluded_hint(unknown)
            )
        self.render_mode = render_mode
        self._env = make_env(**make_env_options)
        self.world = BatchWorld(self._env)  # the same environment, as a world of a batch
        try:
            camera_id(self.physics.model.ptr, camera)
        except OmniqError as exc:
            raise ConfigError(f"camera: {exc}") from None
        self._camera = camera
        self._renderer: FrameRenderer | None = None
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

    def _excluded_hint(self, unknown: set[str]) -> str:
        """What to use instead of an excluded keyword (subclasses say)."""
        return ""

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

    def _info(self) -> dict[str, Any]:
        outcomes = self.task.outcomes
        return {
            "targets_reached": sum(o.reached for o in outcomes),
            "targets_missed": sum(o.ended_s is not None and not o.reached for o in outcomes),
            "targets": len(self.task.targets),
            "target_index": len(outcomes),
            "sim_time": float(self.physics.data.time),
        }

    @staticmethod
    def _options(options: dict[str, Any] | None, allowed: tuple[str, ...]) -> dict[str, Any]:
        """`reset`'s options, checked against the keys this env's reset takes (ConfigError)."""
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"reset's options must be a dict or None, got {options!r}"[:200])
        options = dict(options or {})
        unknown = set(options) - set(allowed)
        if unknown:
            raise ConfigError(
                f"unknown reset option(s): {', '.join(sorted(map(str, unknown)))}; this env takes "
                f"{', '.join(allowed)}"
            )
        return options

    def _start(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The dm_control episode started on the task's targets as they are set now."""
        timestep = self.world.start()
        self._done = False
        return self.observation_of(timestep.observation), self._info()

    def step(self, action):
        before = self.begin_step()
        return self.end_step(self._env.step(action), before)  # the task checks the action (ValueError)

    def begin_step(self) -> Any:
        """Before a step's physics: ResetNeeded after the episode's end; what `end_step` needs of the
        state before the step (subclasses say). With `end_step`, one world's step, whether dm_control
        steps its physics (`step`) or a batch of worlds does (`omniq.gym.vector`)."""
        if self._done:
            raise gymnasium.error.ResetNeeded("the episode has ended: call reset()")
        return None

    def end_step(self, timestep: dm_env.TimeStep, before: Any) -> tuple:
        """The Gymnasium step of the dm_control `timestep` that ended it (`begin_step` gave `before`):
        observation, reward, terminated, truncated, info."""
        last = timestep.last()
        terminated = bool(last and self.task.goal_reached())  # as omniq.episodes.run_episode
        truncated = bool(last and not terminated)
        self._done = last
        return (
            self.observation_of(timestep.observation),
            float(timestep.reward),
            terminated,
            truncated,
            self._info(),
        )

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
