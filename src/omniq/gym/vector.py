"""A native Gymnasium vector env: N of omniq's envs stepped together, one physics call per period.

``gymnasium.make_vec(ID, num_envs=N, vectorization_mode="vector_entry_point")`` (or with no mode:
the ids name this as their ``vector_entry_point``) gives an `OmniqVectorEnv` of N sub-envs of the
id's class, each made with the same keywords. A step commands every sub-env's world, advances all
of them in one `omniq.sim.batch.step_worlds` call, applies the task's frame rules to every world at
once (`omniq.task.batch_episodes.apply_frames_batch`), and ends each sub-env's step with that env's
own `OmniqEnv.end_step`, so each sub-env gives the observations, rewards, terminated/truncated and
infos that the same env stepped alone gives, to the bit (the worlds share no arrays:
`omniq.sim.batch`). The worlds' rollouts (MuJoCo's C, which releases the GIL) run on ``threads``
threads (``make_vec(..., threads=k)``; default: the cores this process may use, at most one per
sub-env), in one process: no observations pickled between processes, no process per sub-env.

As Gymnasium's own vector envs: ``reset(seed=s)`` seeds sub-env i with ``s + i`` (or a list of
seeds, one each), ``options`` go to every sub-env (``options["reset_mask"]`` resets only those),
infos are dicts of arrays with ``_key`` masks, and autoreset is ``AutoresetMode.NEXT_STEP``
(``metadata["autoreset_mode"]``): the step after a sub-env's episode ended resets it (no seed: its
``np_random`` goes on) and returns its first observation with reward 0, not terminated, not
truncated, ignoring its action.
"""

from __future__ import annotations

import os
from copy import deepcopy
from dataclasses import replace
from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from omniq.errors import ConfigError, PhysicsFailure
from omniq.gym.base import OmniqEnv
from omniq.gym.reaching import OneTargetEnv
from omniq.gym.sequence import TargetSequenceEnv
from omniq.sim.batch import batch_rollout, step_worlds
from omniq.task.batch_episodes import apply_frames_batch
from omniq.task.env import checked_action


def _count(value: object, name: str, what: str) -> int:
    """`value` as a whole number, at least 1; ConfigError (a ValueError) naming `name` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ConfigError(f"{name} must be a whole number of {what}, at least 1, got {value!r}"[:200])
    return int(value)


def default_threads(num_envs: int) -> int:
    """The physics threads of a vector env of `num_envs` sub-envs: the cores this process may use,
    at most one per sub-env."""
    return max(1, min(num_envs, len(os.sched_getaffinity(0))))


class OmniqVectorEnv(VectorEnv):
    """`num_envs` sub-envs of `env_class` (an `OmniqEnv`, each made with `env_options`), stepped in
    lockstep through one batched physics call per control period, its worlds' rollouts spread over
    `threads` threads (default `default_threads`; 1 steps them all on the calling thread; the results
    are the same bits either way); see `omniq.gym.vector`. With `env_id`, each sub-env's ``spec`` is
    that id's with these options (as `gymnasium.make` sets it)."""

    def __init__(
        self,
        env_class: type[OmniqEnv],
        num_envs: int,
        *,
        threads: int | None = None,
        env_id: str | None = None,
        **env_options: Any,
    ) -> None:
        n = _count(num_envs, "num_envs", "envs")
        threads = default_threads(n) if threads is None else _count(threads, "threads", "threads")
        self.envs: tuple[OmniqEnv, ...] = tuple(env_class(**env_options) for _ in range(n))
        if env_id is not None:
            spec = replace(gymnasium.spec(env_id), kwargs=dict(env_options))
            for env in self.envs:
                env.spec = spec
        first = self.envs[0]
        self.num_envs = n
        self.metadata = {**first.metadata, "autoreset_mode": AutoresetMode.NEXT_STEP}
        self.render_mode = first.render_mode
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.threads = threads
        self._rollout = batch_rollout([env.physics for env in self.envs], threads=threads)
        self._observations = create_empty_array(self.single_observation_space, n=n, fn=np.zeros)
        self._obs: list[Any] = [None] * n
        self._rewards = np.zeros(n, dtype=np.float64)
        self._terminations = np.zeros(n, dtype=np.bool_)
        self._truncations = np.zeros(n, dtype=np.bool_)
        self._autoreset = np.zeros(n, dtype=np.bool_)

    @property
    def np_random_seed(self) -> tuple[int, ...]:
        """Each sub-env's ``np_random_seed``."""
        return tuple(env.np_random_seed for env in self.envs)

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """Each sub-env's ``np_random``."""
        return tuple(env.np_random for env in self.envs)

    def _seeds(self, seed: int | list[int | None] | None) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"a list of seeds needs one per env ({self.num_envs}), got {len(seeds)}")
        return seeds

    def _reset_mask(self, options: dict[str, Any]) -> np.ndarray:
        """`options`' ``reset_mask`` (popped), checked as Gymnasium's vector envs check it; all by default."""
        if "reset_mask" not in options:
            return np.ones(self.num_envs, dtype=np.bool_)
        mask = options.pop("reset_mask")
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_:
            raise TypeError(f"options['reset_mask'] must be a numpy array of bools, got {mask!r}"[:200])
        if mask.shape != (self.num_envs,) or not mask.any():
            raise ValueError(
                f"options['reset_mask'] must have shape ({self.num_envs},) and a True, got {mask}"
            )
        return mask

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset the sub-envs (sub-env i with seed ``seed + i``); their observations and infos."""
        seeds = self._seeds(seed)
        options = dict(options) if options is not None else None
        mask = self._reset_mask(options) if options is not None else np.ones(self.num_envs, dtype=np.bool_)
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask).tolist():
            self._obs[i], info = self.envs[i].reset(seed=seeds[i], options=options)
            infos = self._add_info(infos, info, i)
        self._terminations[mask] = self._truncations[mask] = self._autoreset[mask] = False
        return self._batched(), infos

    def _checked_actions(self, actions: Any, stepping: list[int]) -> dict[int, np.ndarray]:
        """The actions of the sub-envs `stepping` (of a (num_envs, 3) batch), each checked as the
        sub-env checks its own (ValueError); those of sub-envs being autoreset are ignored."""
        try:
            array = np.asarray(actions, dtype=float)
        except (TypeError, ValueError):
            array = np.zeros(0)
        if array.shape != self.action_space.shape:
            raise ValueError(f"actions must be {self.action_space.shape} numbers, got {actions!r}"[:200])
        return {i: checked_action(array[i]) for i in stepping}

    def step(self, actions: Any):
        """Every sub-env's step (or its autoreset): observations, rewards, terminations, truncations, infos."""
        stepping = np.flatnonzero(~self._autoreset).tolist()
        actions = self._checked_actions(actions, stepping)
        before = {i: self.envs[i].begin_step() for i in stepping}  # ResetNeeded before any world moves
        infos: dict[str, Any] = {}
        if stepping:
            for i in stepping:
                self.envs[i].world.before_step(actions[i])
            frames = step_worlds(self._rollout, stepping, self.envs[stepping[0]].world.n_sub_steps)
            failure = next((f for f in frames if isinstance(f, PhysicsFailure)), None)
            if failure is not None:  # the batch's worlds moved, their episodes cannot go on
                for env in self.envs:
                    env._done = True  # each one's next step asks for a reset (ResetNeeded)
                self._autoreset[:] = False
                raise failure
            worlds = [self.envs[i].world for i in stepping]
            apply_frames_batch([w.task for w in worlds], [w.physics for w in worlds], frames)
        for i in range(self.num_envs):
            env = self.envs[i]
            if self._autoreset[i]:
                self._obs[i], info = env.reset()
                self._rewards[i], self._terminations[i], self._truncations[i] = 0.0, False, False
            else:
                step = env.end_step(env.world.end_timestep(), before[i])
                self._obs[i], self._rewards[i], self._terminations[i], self._truncations[i], info = step
            infos = self._add_info(infos, info, i)
        self._autoreset = self._terminations | self._truncations
        return (
            self._batched(),
            self._rewards.copy(),
            self._terminations.copy(),
            self._truncations.copy(),
            infos,
        )

    def _batched(self) -> Any:
        self._observations = concatenate(self.single_observation_space, self._obs, self._observations)
        return deepcopy(self._observations)

    def render(self) -> tuple[np.ndarray | None, ...]:
        """Each sub-env's frame (``render_mode="rgb_array"``)."""
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        self._rollout.close()
        for env in self.envs:
            env.close()


def make_reaching_vec(num_envs: int = 1, **options: Any) -> OmniqVectorEnv:
    """The ``vector_entry_point`` of ``omniq/TargetReaching-v1``."""
    return OmniqVectorEnv(OneTargetEnv, num_envs, env_id="omniq/TargetReaching-v1", **options)


def make_sequence_vec(num_envs: int = 1, **options: Any) -> OmniqVectorEnv:
    """The ``vector_entry_point`` of ``omniq/TargetSequence-v1``."""
    return OmniqVectorEnv(TargetSequenceEnv, num_envs, env_id="omniq/TargetSequence-v1", **options)
