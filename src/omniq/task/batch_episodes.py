"""Episodes of many worlds in lockstep: the task's rules applied to each world's frames at once.

A batched episode is a dm_control episode of `TargetReaching` (`omniq.task.env`) whose physics
frames are not told to observers one by one: the batch steps every world's control period in one
call (`omniq.sim.batch.step_worlds`) and `apply_frames` then applies the frame rules of
`omniq.task.rules` to each world's frames of that period (the path length, the goal check at frame
resolution, the per-target time limit, the switch to the next target), through the task's own
bookkeeping (`TargetReaching.end_target`). `BatchWorld` holds one world: its environment (built by
`make_env`, reset by its own `reset`), and the step count that dm_control's time limit counts.
A world's episode gives the observations, rewards and outcomes of the same episode run through
`dm_control` (a test checks it).

Batch independence (what makes a seed's numbers the same alone or in a batch of any size):
- each world owns its physics, its data, its task, its random streams and its rows of the stacked
  parameters (contiguous, `omniq.learning.batch`): nothing of one world is an operand of another's;
- every vectorised operation is elementwise, or runs along one world's frames in order (path
  lengths, the goal's rule-out); there is no BLAS product and no reduction across worlds;
- what numpy could compute differently by shape (a BLAS product, a sum, a transcendental function)
  is computed per world with the shapes the single-world code used, so numpy picks the same loops;
  what runs over many worlds' rows at once is exactly rounded elementwise arithmetic (+, -, *, /,
  abs, fmin, comparisons; `np.hypot`, as `omniq.sim.planning` has it), copies and gathers of rows,
  and maxima along one world's own row (exact in any order: `omniq.sim.kinematics.saturate_rows`);
- the scalar checks that decide (the goal state, the sanity check) are the single-world code's own
  arithmetic (`omniq.sim.physics.polar_of`), on the same floats.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import reduce
from operator import add

import dm_env
import numpy as np
from dm_control.rl import control

from omniq.sim.batch import WorldFrames, command_twists
from omniq.sim.physics import OmniPhysics, polar_of
from omniq.task import rules
from omniq.task.env import TargetReaching, checked_action


def _put_frame(physics: OmniPhysics, frames: WorldFrames, k: int) -> None:
    """The world's data at frame `k` (time, qpos, qvel; derived quantities stay the last step's)."""
    data = physics.data
    data.time, data.qpos[:], data.qvel[:] = frames.time[k], frames.qpos[k], frames.qvel[k]


def _first_event(
    task: TargetReaching, physics: OmniPhysics, frames: WorldFrames, first: int
) -> tuple[int | None, bool]:
    """The first frame from `first` on where the current target ends, and whether it was reached
    there (None where it goes on past the period): `rules.may_reach` rules frames out at once,
    `rules.goal_reached` decides the rest, `rules.time_up` ends it where the goal did not."""
    start = physics.structure.base_qposadr
    qpos = frames.qpos[first:]
    tx, ty = physics.data.mocap_pos[physics.structure.target_mocap, :2].tolist()
    distance, angle = rules.frames_polar(qpos[:, start : start + 2], qpos[:, start + 3 : start + 7], (tx, ty))
    near = rules.may_reach(distance, angle, task.partition)
    late = rules.time_up(frames.time[first:], task.outcomes[-1].appeared_s, task.config.target_time_limit)
    for j in np.flatnonzero(near | late).tolist():
        # the frame's `target_polar`, from its row (the state the data would hold there)
        if near[j] and rules.goal_reached(
            task.partition, *polar_of(qpos[j, start : start + 7].tolist(), tx, ty)
        ):
            return first + j, True
        if late[j]:
            return first + j, False
    return None, False


def apply_frames(task: TargetReaching, physics: OmniPhysics, frames: WorldFrames) -> None:
    """The frame rules of one world over its frames of one control period, in order: each frame's
    path step goes to the target chased there, a target ends at the first frame where it is reached
    or its time is up, and the next one is chased from the frame after. `physics` is left at the
    period's last step."""
    if task.finished or not len(frames):
        return
    start = physics.structure.base_qposadr
    xy = frames.qpos[:, start : start + 2]
    steps = rules.path_steps(task.last_xy, xy).tolist()
    task.last_xy = xy[-1].copy()
    data = physics.data
    last = (float(data.time), data.qpos.copy(), data.qvel.copy())
    try:
        first = 0
        while first < len(frames) and not task.finished:
            current = task.outcomes[-1]
            event, reached = _first_event(task, physics, frames, first)
            end = len(frames) if event is None else event + 1
            for step in steps[first:end]:  # in order, as the frame-by-frame sum
                current.path_m += step
            if event is None:
                break
            _put_frame(physics, frames, event)
            physics.frame_twist, physics.frame_settled = frames.twists[event], frames.settled[event]
            task.end_target(physics, reached)
            first = event + 1
    finally:
        data.time, data.qpos[:], data.qvel[:] = last


def apply_frames_batch(
    tasks: Sequence[TargetReaching], physics: Sequence[OmniPhysics], frames: Sequence[WorldFrames]
) -> None:
    """`apply_frames` for every world at once: the rule-outs (`rules.may_reach`, `rules.time_up`)
    and the path steps run over all worlds' frames in one pass (elementwise: each frame's values are
    those of its own world's pass), and only a world with a frame that could end its target goes
    through `apply_frames`; the others add their path steps, in order, to the target they chase."""
    live = [k for k, (task, rows) in enumerate(zip(tasks, frames)) if not task.finished and len(rows)]
    if not live:
        return
    start = physics[live[0]].structure.base_qposadr  # one model: the same layout in every world
    lengths = [len(frames[k]) for k in live]
    offsets = np.cumsum([0, *lengths])
    qpos = np.concatenate([frames[k].qpos[:, start : start + 7] for k in live])
    xy, quat = qpos[:, :2], qpos[:, 3:7]
    chased = [tasks[k].outcomes[-1] for k in live]  # the target each world chases (the one shown)
    targets = np.array([target.position for target in chased]).repeat(lengths, axis=0)
    appeared = np.array([target.appeared_s for target in chased]).repeat(lengths)
    distance, angle = rules.frames_polar(xy, quat, (targets[:, 0], targets[:, 1]))
    limit = tasks[live[0]].config.target_time_limit
    times = np.concatenate([frames[k].time for k in live])
    ends = rules.may_reach(distance, angle, tasks[live[0]].partition) | rules.time_up(times, appeared, limit)
    previous = np.empty_like(xy)
    previous[1:] = xy[:-1]
    previous[offsets[:-1]] = [tasks[k].last_xy for k in live]
    moves = xy - previous
    steps = np.hypot(moves[:, 0], moves[:, 1]).tolist()
    may_end = np.logical_or.reduceat(ends, offsets[:-1]).tolist()  # along each world's own frames
    bounds = offsets.tolist()
    for j, k in enumerate(live):
        if may_end[j]:  # a target may end here: the world's own pass decides
            apply_frames(tasks[k], physics[k], frames[k])
            continue
        current = chased[j]
        current.path_m = reduce(add, steps[bounds[j] : bounds[j + 1]], current.path_m)  # in order
        tasks[k].last_xy = xy[bounds[j + 1] - 1].copy()


def command_worlds(worlds: Sequence[BatchWorld], actions: Sequence[np.ndarray]) -> None:
    """Each world's `before_step` with its action, for worlds of one task configuration (a batch's):
    the actions checked, clipped and scaled at once (`rules.drive_commands`, elementwise), then each
    one's command given to its own drive (`omniq.sim.batch.command_twists`)."""
    rows = np.asarray(actions, dtype=float).reshape(len(worlds), 3)
    if not np.isfinite(rows).all():
        for action in actions:
            checked_action(action)  # the single-world refusal, naming the action
    config = worlds[0].task.config
    commands = rules.drive_commands(rows, config.max_speed, config.max_yaw_rate)
    command_twists([world.physics for world in worlds], commands)


@dataclass
class BatchWorld:
    """One world of a batch: its dm_control environment, stepped by the batch, and its episode clock."""

    env: control.Environment
    step_count: int = 0  # control steps of the episode (dm_control's time limit counts them)
    physics: OmniPhysics = field(init=False, repr=False)  # the environment's, read every period
    task: TargetReaching = field(init=False, repr=False)
    n_sub_steps: int = field(init=False, repr=False)  # physics steps per control step (the env's)

    def __post_init__(self) -> None:
        self.physics, self.task = self.env.physics, self.env.task
        self.n_sub_steps = self.env._n_sub_steps  # dm_control keeps it private; the batch steps it

    def start(self) -> dm_env.TimeStep:
        """A new episode (`control.Environment.reset`): its first TimeStep."""
        self.step_count = 0
        return self.env.reset()

    def reset(self) -> tuple[float, float]:
        """A new episode, as `start` begins it; the observed (distance, angle) (the task's one draw
        of sensor noise). Lighter than `control.Environment.reset`: the task's `initialize_episode`
        resets the physics itself (`OmniPhysics.place_robot`, in its own reset context), so the
        environment's outer reset context (one more reset and two forward passes, which change no
        state: the time, qpos, qvel, act, controls and warm start the next rollout starts from) is
        left out, and so are the parts of the observation the learner does not see."""
        self.step_count = 0
        env = self.env
        env._reset_next_step, env._step_count = False, 0  # what `Environment.reset` sets
        self.task.initialize_episode(self.physics)
        return self.task.observed_polar(self.physics)

    def before_step(self, command: np.ndarray) -> None:
        """The command of the coming control step (the task's `before_step`)."""
        self.task.before_step(command, self.physics)

    def after_step(self, frames: WorldFrames) -> tuple[float, float, float, bool]:
        """After the batch stepped this world's control period with these frames: the rules applied
        (`apply_frames`), then `end_step`."""
        apply_frames(self.task, self.physics, frames)
        return self.end_step()

    def _conclude(self) -> tuple[float, bool]:
        """The task's `after_step`, the step's reward and whether the episode is over (every target
        had its turn, or dm_control's time limit), counting the step, as `control.Environment.step`."""
        task, physics = self.task, self.physics
        task.after_step(physics)
        reward = float(task.get_reward(physics))
        self.step_count += 1
        return reward, self.step_count >= self.env._step_limit or task.finished

    def end_step(self) -> tuple[float, float, float, bool]:
        """After the rules were applied to the period's frames: the reward, the observed (distance,
        angle) and whether the episode is over, as `control.Environment.step` gives them (`_conclude`,
        then the observation, from one `target_polar`)."""
        task, physics = self.task, self.physics
        polar = physics.target_polar()
        task.after_step(physics, polar)
        reward = float(task.get_reward(physics))
        distance, angle = task.observed_polar(physics, polar)
        self.step_count += 1
        return reward, distance, angle, self.step_count >= self.env._step_limit or task.finished

    def end_timestep(self) -> dm_env.TimeStep:
        """`end_step` as the TimeStep `control.Environment.step` returns: the task's whole observation
        (its one draw of sensor noise), the reward, the discount (1 at the time limit, the task's
        termination otherwise)."""
        reward, last = self._conclude()
        observation = self.task.get_observation(self.physics)
        if not last:
            return dm_env.TimeStep(dm_env.StepType.MID, reward, 1.0, observation)
        limit = self.step_count >= self.env._step_limit
        discount = 1.0 if limit else self.task.get_termination(self.physics)
        return dm_env.TimeStep(dm_env.StepType.LAST, reward, discount, observation)


def _observed(timestep) -> tuple[float, float]:
    obs = timestep.observation
    return float(obs["target_distance"][0]), float(obs["target_angle"][0])
