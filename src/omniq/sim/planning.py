"""The drive plans of many worlds at once: `plan_steps` for a batch, the ramps advanced as arrays.

`plan_worlds` gives each world the `StepPlan` its own `plan_steps` gives (the same controls, frames
and ramp twists, bit for bit) and leaves its ramp, latency queue and frame clock as `plan_steps`
leaves them. It splits the walk in two:

- `chunk_schedule`: where a period's chunks end (a frame, a released command, a ramp period) is
  integer arithmetic of the frame clock and the queued commands alone. Cutting at every ramp period,
  also where the ramp has settled, changes nothing: a settled ramp does not advance, and it becomes
  unsettled only where a command is released, which is a cut in both walks;
- `advance_ramps`: the bang-bang ramp of every world, advanced chunk by chunk in lockstep. Each
  world's twist is three contiguous (K,) rows, and every operation is elementwise: the same IEEE
  operations, in the same order, as `TwistRamp.advance_floats` on that world's floats (`np.hypot` is
  the same function on an array and on a scalar; min(1, a / b) where b > a is a / max(b, a)).

A world's controls come from its own ramp twists through its own IK product (`_controls`, as
`plan_steps`), so nothing is multiplied or reduced across worlds. Worlds whose ramp is not the
bang-bang `TwistRamp` (the lag) are planned one by one with `plan_steps`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from omniq.sim.kinematics import Twist, TwistRamp, as_twist
from omniq.sim.stepping import DrivenPhysics, StepPlan, plan_steps

__all__ = ["ChunkSchedule", "advance_ramps", "chunk_schedule", "plan_worlds"]


@dataclass(frozen=True, eq=False)
class ChunkSchedule:
    """One world's chunks of one period: where each starts and how long it is (physics steps), the
    chunks that end at a frame and the steps after which those frames fall, the chunk each release
    ends (in release order), and the frame clock after the period. Arrays are read-only."""

    starts: np.ndarray  # (J,) int
    lengths: tuple[int, ...]
    frames: np.ndarray  # indices of the chunks a frame ends
    frame_steps: tuple[int, ...]
    releases: tuple[int, ...]  # for each release step, the index of the chunk it ends
    since_frame: int  # the frame clock at the end of the period


@lru_cache(maxsize=4096)
def chunk_schedule(
    nstep: int, frame_substeps: int, ramp_substeps: int, since_frame: int, releases: tuple[int, ...]
) -> ChunkSchedule:
    """The chunks of `nstep` steps from frame clock `since_frame`, with commands released after
    `releases` steps (increasing, distinct): each chunk ends at the first of the period's end, the
    next frame, the next release and a ramp period (`plan_steps`'s cuts, for a ramp that is moving)."""
    starts, lengths, frames, released = [], [], [], []
    done, since = 0, since_frame
    while done < nstep:
        to_release = releases[len(released)] - done if len(released) < len(releases) else nstep
        chunk = min(nstep - done, frame_substeps - since, to_release, ramp_substeps)
        if chunk == to_release and len(released) < len(releases):
            released.append(len(lengths))
        starts.append(done)
        lengths.append(chunk)
        done += chunk
        since += chunk
        if since >= frame_substeps:
            since = 0
            frames.append(len(lengths) - 1)
    start_array, frame_array = np.array(starts, dtype=np.int64), np.array(frames, dtype=np.int64)
    start_array.setflags(write=False), frame_array.setflags(write=False)
    frame_steps = tuple(starts[j] + lengths[j] for j in frames)
    return ChunkSchedule(start_array, tuple(lengths), frame_array, frame_steps, tuple(released), since)


def advance_ramps(
    current: np.ndarray,
    applied: np.ndarray,
    linear_limits: np.ndarray,
    angular_limits: np.ndarray,
    events: dict[int, list[tuple[int, Twist]]],
) -> tuple[np.ndarray, np.ndarray]:
    """Advance K bang-bang ramps over J chunks in lockstep, as `TwistRamp.advance_floats` would.

    `current`, `applied`: (3, K) twists (each component a contiguous row); `linear_limits`,
    `angular_limits`: (J, K) accel x dt of each world's chunks (0 after a world's last chunk);
    `events[j]`: the (world, twist) releases at the end of chunk j. Returns the ramps' twists after
    each chunk (J, 3, K) and the twist each followed in it (J, 3, K).

    The update is applied to every world at every chunk: a ramp that has reached the twist it follows
    stays where it is (its step is +0.0, scaled by 1; no twist here is -0.0), and so does one whose
    chunks are over (scaled by 0; where both limits give 0 / 0, fmin's 1 scales a zero step)."""
    chunks, k = linear_limits.shape
    twists, followed = np.empty((chunks, 3, k)), np.empty((chunks, 3, k))
    limits = np.stack([linear_limits, angular_limits], axis=1)  # (J, 2, K): each chunk's two limits
    # the step's buffers, reused: the change, its two norms (then the limits over them), the scale
    delta, norms, scale = np.empty((3, k)), np.empty((2, k)), np.empty((3, k))
    d0, d1, d2, linear, angular = delta[0], delta[1], delta[2], norms[0], norms[1]
    last_event = max(events, default=-1)
    start = 0
    with np.errstate(divide="ignore", invalid="ignore"):
        for j in range(chunks):
            if j > last_event and j % 4 == 0 and (current == applied).all():
                break  # every ramp has reached its command, and no command comes: nothing changes
            np.subtract(applied, current, out=delta)
            np.hypot(d0, d1, out=linear)
            np.abs(d2, out=angular)
            np.divide(limits[j], norms, out=norms)
            np.fmin(np.fmin(linear, angular, out=linear), 1.0, out=scale)  # the scale, in each row
            current = np.add(current, np.multiply(scale, delta, out=delta), out=twists[j])
            for world, twist in events.get(j, ()):
                followed[start : j + 1] = applied
                start = j + 1
                applied[:, world] = twist
        else:
            j = chunks
    twists[j:] = current
    followed[start:] = applied
    return twists, followed


def _bang(worlds: Sequence[DrivenPhysics]) -> bool:
    """Whether `plan_worlds` plans these worlds together: bang-bang ramps of one model's timing."""

    def timing(w: DrivenPhysics) -> tuple:
        return (
            w.ramp.linear_accel, w.ramp.angular_accel, w.model.ptr.opt.timestep, w.frame_substeps,
            w.ramp_substeps,
        )  # fmt: skip

    if any(type(w.ramp) is not TwistRamp for w in worlds):
        return False
    first = timing(worlds[0])
    return all(timing(w) == first for w in worlds)


def _drive_states(worlds: Sequence[DrivenPhysics], nstep: int) -> tuple[list[ChunkSchedule], dict, list]:
    """Each world's chunks of the period, the releases by chunk ({j: [(world, twist)]}), and its ramp,
    applied and commanded twists ((3, K) each: a world's twist is its column, as floats)."""
    first, schedules, events = worlds[0], [], {}
    frame_substeps, ramp_substeps = first.frame_substeps, first.ramp_substeps
    for i, world in enumerate(worlds):
        delay = world.delay
        releases: dict[int, Twist] = {}
        if not delay.idle:
            for step, twist in delay.releases(nstep):
                releases[step] = as_twist(twist)  # several at one step: the last one applies
        schedule = chunk_schedule(nstep, frame_substeps, ramp_substeps, world.since_frame, tuple(releases))
        for j, twist in zip(schedule.releases, releases.values()):
            events.setdefault(j, []).append((i, twist))
        schedules.append(schedule)
    twists = (
        np.array([world.ramp.current_floats for world in worlds]),
        np.array([world.delay.applied for world in worlds], dtype=float),
        np.array([world.twist_command for world in worlds], dtype=float),
    )
    return schedules, events, [t.T.copy() for t in twists]


def _limits(first: DrivenPhysics, schedules: Sequence[ChunkSchedule]) -> tuple[np.ndarray, ...]:
    """(J, K) chunk lengths of every world (0 after its last chunk) and the ramp's accel x dt over them."""
    lengths = np.zeros((len(schedules), max(len(s.lengths) for s in schedules)), dtype=np.int64)
    for i, schedule in enumerate(schedules):
        lengths[i, : len(schedule.lengths)] = schedule.lengths
    lengths = np.ascontiguousarray(lengths.T)
    ramp, timestep = first.ramp, first.model.opt.timestep  # one world's limits for all (`_bang`)
    dt = [chunk * timestep for chunk in range(1, first.ramp_substeps + 1)]  # as `plan_steps` has it
    linear = np.array([0.0] + [ramp.linear_accel * d for d in dt])[lengths]
    angular = np.array([0.0] + [ramp.angular_accel * d for d in dt])[lengths]
    return lengths, linear, angular


def _controls(
    worlds: Sequence[DrivenPhysics], nstep: int, lengths: np.ndarray, moved: np.ndarray, by_world: np.ndarray
) -> np.ndarray:
    """(K, nstep, nu) controls of every world: its data's until its first ramp update, then from each
    update's step on the wheel speeds of its twist, as `ramp_controls` lays them out. Each world's
    speeds are its own product of its (updates, 3) twists with its IK matrix (as `plan_steps` makes
    it); only the copying of speeds to steps is done for all worlds at once (integer bookkeeping: a
    table of each world's rows, its data's wheel controls and then its speeds, read at every step)."""
    k, wheels = len(worlds), worlds[0].wheel_actuators
    initial = np.array([world.data.ctrl for world in worlds])  # (K, nu)
    ctrl = np.empty((k, nstep, initial.shape[1]))
    ctrl[:] = initial[:, None]
    updating, chunks = np.nonzero(moved)  # each world's moving chunks, in order
    if not len(updating):
        return ctrl
    counts = np.bincount(updating, minlength=k)
    ends = np.cumsum(counts)
    firsts = ends - counts  # where each world's updates start among all worlds'
    twists = by_world[updating, chunks]  # (updates, 3), world after world
    speeds = np.empty((len(twists), len(wheels)))
    for i, (first, end) in enumerate(zip(firsts.tolist(), ends.tolist())):
        if end > first:
            np.matmul(twists[first:end], worlds[i].ik.matrix.T, out=speeds[first:end])
    table = np.insert(speeds, firsts, initial[:, wheels], axis=0)  # world i's rows from firsts[i] + i
    seen = np.repeat(np.cumsum(moved, axis=1).ravel(), lengths.T.ravel())  # updates started by each step
    rows = seen + np.repeat(firsts + np.arange(k), nstep)
    ctrl[:, :, wheels] = table[rows].reshape(k, nstep, len(wheels))
    return ctrl


def plan_worlds(worlds: Sequence[DrivenPhysics], nstep: int) -> list[StepPlan]:
    """`plan_steps(world, nstep)` for every world of `worlds`: the same plans, and each world's drive
    (ramp, latency queue, frame clock) left as `plan_steps` leaves it."""
    if not worlds or not _bang(worlds):
        return [plan_steps(w, nstep) for w in worlds]
    k = len(worlds)
    schedules, events, (initial, applied, commanded) = _drive_states(worlds, nstep)
    lengths, linear, angular = _limits(worlds[0], schedules)
    twists, followed = advance_ramps(initial.copy(), applied, linear, angular, events)
    before = np.concatenate([initial[None], twists[:-1]])
    moved = ((before != followed).any(axis=1) & (lengths > 0)).T.copy()  # (K, J): where ramps advanced
    settled = (twists == commanded[None]).all(axis=1)  # (J, K): at its decision after
    by_world = np.ascontiguousarray(twists.transpose(2, 0, 1))  # (K, J, 3): each world's twists
    # what each plan reads of its world's chunks, gathered for all worlds at once: the frames' twists
    # and settledness, and where every ramp stands after its last chunk
    at = [len(s.lengths) - 1 for s in schedules]
    frames = [s.frames for s in schedules]
    world_of = np.repeat(np.arange(k), [len(f) for f in frames])
    chunk_of = np.concatenate(frames)
    frame_twists = by_world[world_of, chunk_of].tolist()
    frame_settled = settled[chunk_of, world_of].tolist()
    ends = np.cumsum([len(f) for f in frames]).tolist()
    last = by_world[np.arange(k), np.maximum(at, 0)].tolist()
    ctrl = _controls(worlds, nstep, lengths, moved, by_world)
    plans = []
    for i, (world, schedule) in enumerate(zip(worlds, schedules)):
        first = ends[i] - len(frames[i])
        plans.append(
            StepPlan(
                ctrl[i],
                schedule.frame_steps,
                tuple(map(tuple, frame_twists[first : ends[i]])),
                tuple(frame_settled[first : ends[i]]),
            )
        )
        if at[i] >= 0:
            world.ramp.current_floats = tuple(last[i])
        world.delay.advance(nstep)
        world.since_frame = schedule.since_frame
    return plans
