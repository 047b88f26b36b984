"""omniq as Gymnasium environments: ``gymnasium.make("omniq/TargetReaching-v1")``.

Importing this package registers the ids (Gymnasium 1.x has no entry-point plugins); it is the
only omniq package that imports Gymnasium (``pip install -e ".[gym]"``).

| id | episode | for |
|---|---|---|
| ``omniq/TargetReaching-v1`` (`OneTargetEnv`) | one target, drawn at each reset | training (the MDP of omniq's learners) |
| ``omniq/TargetSequence-v1`` (`TargetSequenceEnv`) | a target set, one target after another | evaluating on sets |
| ``omniq/TargetReaching-v0`` (`TargetReachingEnv`) | a target set; deprecated, warns | nothing new: it punishes reaching |

## Description

A three-omniwheel (kiwi-drive) robot on a 4 m x 4 m floor drives to a target. Every env wraps
the very dm_control task of `omniq.task.env.make_env` (same physics, same reward, same target
logic); `make_env`'s keywords (``task``, ``partition``, ``start_pose``, ``model``, ``time_limit``,
``noise_seed``, and ``targets`` for the sets) pass through ``gymnasium.make``, with the render
keywords. A wrong keyword or value is refused there, with a ``TypeError`` or an
`omniq.errors.ConfigError` (a ValueError) naming it and what it accepts.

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

A ``Dict`` of float64 ``Box`` es, the dm_control observation as it is (the same for every id):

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

The paper's eq. (3) after the step, on the target chased during the step: ``-alpha min(d, Dmax)
- beta |theta|`` with alpha = 1 per m, beta = 0.5 per rad, Dmax = 1.5 m (``TaskConfig``).

## Starting State

At rest at ``start_pose`` (default the origin facing +x). v1 draws the target at each reset from
its ``target_distribution`` (default `RandomTarget`: the study's random-target episodes, 0.5-1.5 m
around the robot in any bearing) with the env's ``np_random`` (``reset(seed=...)``); the physics
draws nothing, so an episode is a function of its target, start pose and actions.

## Episode End

A target is reached when the dominant fuzzy state is S1 (nearer than 0.6 m and within 22.5 deg of
ahead), checked every 32 ms of physics; one not reached within ``target_time_limit`` (20 s) is
missed.

- v1: ``terminated`` on the step that reaches the target (no bootstrapping, as omniq's learners);
  ``truncated`` on a miss or on the time limit (the target's limit plus one control period).
- TargetSequence-v1 and v0: the next target appears at once; ``terminated`` when the last target
  was reached, ``truncated`` when the set ended on a miss or on the time limit. TargetSequence-v1
  scores each step on the target chased during it and marks the reaching step with
  ``info["target_reached"]``: a learner should treat that step as terminal. v0 scores the step
  that reaches a target on the next one (a drop of about 1.7): reaching is punished.

## Arguments

``gymnasium.make(ID, render_mode=None | "rgb_array", camera="track", width=640, height=480,
**make_env_options)``; v1 also ``target_distribution=`` (a callable ``(np_random, start_pose) ->
(x, y)``) and no ``targets``. ``reset(seed=..., options=...)``: v1 ``{"target": (x, y),
"start_pose": (x, y, yaw)}``, TargetSequence-v1 ``{"targets": [[x, y], ...], "start_pose": ...}``,
each for that reset only (v0: for this and later episodes). ``render_mode="rgb_array"``: an
offscreen (EGL, loaded at the first frame: `omniq.gl`) frame from the ``camera``.

## Info

``targets_reached``, ``targets_missed``, ``targets`` (how many), ``target_index`` (1-based
index of the target shown now), ``sim_time`` (s); v1 ids also ``target_reached`` (this step
reached a target).

## Vector env

``gymnasium.make_vec(ID, num_envs=N)`` (the ids' ``vector_entry_point``; or
``vectorization_mode="vector_entry_point"``) gives `OmniqVectorEnv` (`omniq.gym.vector`): N of the
id's envs in one process, their worlds stepped together by one batched physics call per control
period (its worlds' rollouts on ``threads=`` threads, default the process's cores), each
sub-env's steps those of the same env alone, to the bit. Next-step autoreset and
``reset(seed=s)`` seeding sub-env i with s + i, as Gymnasium's own vector envs.

## Evaluating a policy

`policy_controller` turns a callable from an env's (possibly wrapped) observation to its action
into a controller for the study's test protocol (`omniq.evaluate_policy`); a policy trained on v1
runs the test sets as it is.
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium

from omniq.gym.base import OmniqEnv
from omniq.gym.controller import policy_controller
from omniq.gym.reaching import OneTargetEnv, RandomTarget
from omniq.gym.sequence import TargetReachingEnv, TargetSequenceEnv
from omniq.gym.vector import OmniqVectorEnv, make_reaching_vec, make_sequence_vec
from omniq.gym.wrappers import DiscreteActions, FuzzyObservation

__all__ = [
    "ENV_ID",
    "REACHING_ID",
    "SEQUENCE_ID",
    "DiscreteActions",
    "FuzzyObservation",
    "OmniqEnv",
    "OmniqVectorEnv",
    "OneTargetEnv",
    "RandomTarget",
    "TargetReachingEnv",
    "TargetSequenceEnv",
    "policy_controller",
]

REACHING_ID = "omniq/TargetReaching-v1"  # one target per episode: train here
SEQUENCE_ID = "omniq/TargetSequence-v1"  # a set as one episode, honest rewards: evaluate here
ENV_ID = "omniq/TargetReaching-v0"  # deprecated
V0_WARNING = (
    "omniq/TargetReaching-v0 is deprecated: it runs a whole target set as one episode and scores the "
    "step that reaches a target on the next one, so reaching is punished and hovering pays. Train on "
    "omniq/TargetReaching-v1 (one target per episode, terminated when reached); evaluate on sets with "
    "omniq/TargetSequence-v1 or omniq.evaluate_policy."
)


def make_v0(**kwargs: Any) -> TargetReachingEnv:
    """The entry point of ``omniq/TargetReaching-v0``: today's env, with a FutureWarning naming v1
    and why (where the id is made; `TargetReachingEnv` itself, as omniq's own code makes it, warns not)."""
    warnings.warn(V0_WARNING, FutureWarning, stacklevel=3)
    return TargetReachingEnv(**kwargs)


make_v0.metadata = TargetReachingEnv.metadata  # what gymnasium.make reads of an entry point's render modes


def make_v0_vec(num_envs: int = 1, **kwargs: Any) -> OmniqVectorEnv:
    """The ``vector_entry_point`` of ``omniq/TargetReaching-v0``: `num_envs` of v0's envs, warning as `make_v0`."""
    warnings.warn(V0_WARNING, FutureWarning, stacklevel=3)
    return OmniqVectorEnv(TargetReachingEnv, num_envs, env_id=ENV_ID, **kwargs)


for _id, _entry, _vector in (
    (REACHING_ID, "omniq.gym.reaching:OneTargetEnv", make_reaching_vec),
    (SEQUENCE_ID, "omniq.gym.sequence:TargetSequenceEnv", make_sequence_vec),
    (ENV_ID, make_v0, make_v0_vec),
):
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=_entry, vector_entry_point=_vector)
