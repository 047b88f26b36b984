"""Many worlds in lockstep: one physics call per control period for N robots of one model.

`step_worlds` advances N `OmniPhysics` worlds by the same number of steps. Each world keeps its own
drive (ramp, latency queue, frame clock: `omniq.sim.planning.plan_worlds` plans every world's
period as its own `OmniPhysics.step` would, so every control value is the same float), and all N plans go to
MuJoCo in one `BatchRollout.run`, which hands back each world's states; the frames of every world
are returned as rows (`WorldFrames`), already checked for sanity, for the task layer's rules to read
at once. No frame observer is called: the batch's rules replace them.

Why each world's rollout is its own C call inside `BatchRollout.run`: `mujoco.rollout` over nbatch
initial states returns each world's `mjSTATE_FULLPHYSICS` states but not its solver warm start
(`qacc_warmstart` is no part of that state, and the rollout's scratch data keeps only the last
world's), and the warm start is what the next period starts from. Chaining each world through its
own data keeps every world's state bit-identical to stepping it alone (a test checks it); a world's
result never depends on which others share its batch, since no array is shared between worlds.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from dm_control.rl import control

from omniq.errors import PhysicsFailure
from omniq.sim.kinematics import Twist, saturate_rows
from omniq.sim.physics import OmniPhysics
from omniq.sim.planning import plan_worlds
from omniq.sim.sanity import check_sane, diverged_at, suspect_frames
from omniq.sim.stepping import Rollout, StepPlan


@dataclass(frozen=True)
class WorldFrames:
    """The physics frames of one world over one batched step, as rows (one per frame, in order)."""

    time: np.ndarray  # (k,)
    qpos: np.ndarray  # (k, nq)
    qvel: np.ndarray  # (k, nv)
    twists: tuple[Twist, ...]  # the ramped twist in force at each frame
    settled: tuple[bool, ...]  # whether the ramp had reached the latest decision at each frame

    def __len__(self) -> int:
        return len(self.time)


class BatchRollout:
    """One `Rollout` per world (its buffers and warm start kept between calls), run as one call.

    With `threads` > 1 the worlds' rollouts run on that many threads (MuJoCo's rollout releases the
    GIL, and no two worlds share data, so each world's states are the same bits as on one thread);
    `close` ends them."""

    def __init__(self, worlds: Sequence[OmniPhysics], threads: int = 1) -> None:
        self.worlds = tuple(worlds)
        self._runners = [Rollout(w.model.ptr, w.data.ptr) for w in self.worlds]
        self._warnings = [w.data.warning.number for w in self.worlds]  # views: each world's counts
        self.qpos, self.qvel = self._runners[0].qpos, self._runners[0].qvel
        self._threads = threads
        self._pool = ThreadPoolExecutor(threads, "omniq-rollout") if threads > 1 else None

    def run(self, which: Sequence[int], ctrl: Sequence[np.ndarray]) -> list[np.ndarray | PhysicsFailure]:
        """Step worlds `which` through their controls `ctrl` (one (nstep, nu) array each); each world's
        data is left as `mj_step` would leave it. Returns each world's states (nstep, state size), or
        the PhysicsFailure of a world whose simulation diverged (the others are unaffected).

        The worlds' C calls follow one another with nothing between them (their thread CPU time,
        MuJoCo's, is counted once over them all): what each world needs before and after its call is
        done for all worlds around them, on the calling thread. With threads, each thread makes the
        calls of one contiguous share of the worlds (one task a thread and period, not one a world)."""
        runners, counts = [self._runners[i] for i in which], [self._warnings[i] for i in which]
        before = np.array(counts)  # (worlds, warnings): every world's counts before its call
        states = [runner.begin(len(c)) for runner, c in zip(runners, ctrl)]
        calls = [runner.call(c) for runner, c in zip(runners, ctrl)]
        try:
            if self._pool is not None and len(calls) > 1:
                shares = np.array_split(np.arange(len(calls)), min(self._threads, len(calls)))
                spent = self._pool.map(_call_all, [[calls[k] for k in share] for share in shares])
                Rollout.count(sum(spent))
            else:
                Rollout.count(_call_all(calls))
        finally:
            for runner in runners:
                runner.finish()
        warned = (np.array(counts) > before).any(axis=1).tolist()  # each world's own counts
        return [
            _checked(self.worlds[i], s, b, r.started) if w else s
            for i, s, b, r, w in zip(which, states, before, runners, warned)
        ]

    def close(self) -> None:
        """End the threads (if any); a later `run` steps on the calling thread."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


def _call_all(calls: Sequence[tuple]) -> float:
    """Make these rollouts' C calls one after another; the thread CPU time they took (MuJoCo's)."""
    start = time.thread_time()
    for call, arguments in calls:
        call(*arguments)
    return time.thread_time() - start


def command_twists(worlds: Sequence[OmniPhysics], twists: np.ndarray) -> None:
    """`OmniPhysics.command_twist` of each world with its row of `twists` (K, 3): each world's wheel speeds its own IK product (as `WheelIK.wheel_speeds`), the scaling to
    the wheel limits over all rows at once (`saturate_rows`, elementwise), each row then the world's
    decision, pushed through its latency queue."""
    iks = [world.ik for world in worlds]
    speeds = np.array([ik.matrix @ twist for ik, twist in zip(iks, twists)])
    saturated = saturate_rows(twists, speeds, np.array([ik.geometry.speed_limits for ik in iks]))
    for world, twist in zip(worlds, saturated):
        world.twist_command = twist
        world.delay.push(twist)


def batch_rollout(worlds: Sequence[OmniPhysics], threads: int = 1) -> BatchRollout:
    """The batch of `worlds` on their backend (the first world's: a batch is of one model and one
    backend): a `BatchRollout` for MuJoCo C, else `omniq.sim.warp_backend.WarpBatch`, which offers the
    same `worlds`, `qpos`, `qvel`, `run` and `close` and steps the worlds in one lockstep batch."""
    backend = worlds[0].backend
    if any(w.backend != backend for w in worlds):
        raise ValueError("a batch's worlds step on one backend")
    if backend.is_c:
        return BatchRollout(worlds, threads)
    from omniq.sim.warp_backend import WarpBatch

    return WarpBatch(worlds, backend.device)  # type: ignore[return-value] - the same interface


def _failure(exc: control.PhysicsError, states: np.ndarray, started: float) -> PhysicsFailure:
    """The PhysicsFailure of a world whose rollout from time `started` raised `exc`."""
    reason = str(exc).strip().splitlines()[0].rstrip(".")
    return PhysicsFailure(diverged_at(states[:, 0], started), f"MuJoCo: {reason}")


def _checked(
    world: OmniPhysics, states: np.ndarray, before: np.ndarray, started: float
) -> np.ndarray | PhysicsFailure:
    """`states`, or the PhysicsFailure `check_invalid_state` makes of the MuJoCo warnings the world's
    rollout raised (its warning counts were `before`): dm_control's own check, over the same counts."""
    counts = world.data.warning.number
    if not np.any(counts > before):
        return states
    after = counts.copy()
    try:
        counts[:] = before
        with world.check_invalid_state():
            counts[:] = after
    except control.PhysicsError as exc:
        return _failure(exc, states, started)
    return states  # warnings that do not raise (dm_control's suppress_physics_errors): logged


@lru_cache(maxsize=1024)
def _frame_rows(frame_steps: tuple[int, ...]) -> np.ndarray:
    """The rows of a rollout's states where these frames fall (read-only; periods repeat them)."""
    rows = np.asarray(frame_steps, dtype=int) - 1
    rows.setflags(write=False)
    return rows


def _frames(states: np.ndarray, plan: StepPlan, rollout: BatchRollout) -> tuple[WorldFrames, np.ndarray]:
    """The frame rows of `plan` from `states`, as `WorldFrames` and as the state rows they view."""
    rows = states[_frame_rows(plan.frame_steps)]
    frames = WorldFrames(
        rows[:, 0], rows[:, rollout.qpos], rows[:, rollout.qvel], plan.frame_twists, plan.frame_settled
    )
    return frames, rows


def _check(
    world: OmniPhysics, frames: WorldFrames, suspect: np.ndarray, states: np.ndarray, rollout: BatchRollout
) -> None:
    """`check_sane` at the `suspect` frames, in order (PhysicsFailure, with the first failing frame's
    time); the world's data is left at the last step."""
    if len(suspect):
        data = world.data
        try:
            for k in suspect:  # in order: the first failing frame is the one reported
                data.time, data.qpos[:], data.qvel[:] = frames.time[k], frames.qpos[k], frames.qvel[k]
                check_sane(world)
        finally:
            last = states[-1]
            data.time, data.qpos[:], data.qvel[:] = last[0], last[rollout.qpos], last[rollout.qvel]


def _suspect(world: OmniPhysics, rows: list[np.ndarray], rollout: BatchRollout) -> list[np.ndarray]:
    """`suspect_frames` over every world's frame rows (states) in one pass (a rule-out far from
    rounding: the checks that decide are `check_sane`'s), split back into each world's suspect frame
    indices."""
    states = np.concatenate(rows)
    flags = np.asarray(suspect_frames(world, states[:, rollout.qpos], states[:, rollout.qvel]), dtype=bool)
    if not flags.any():  # the usual case: nothing to check anywhere
        return [_NONE] * len(rows)
    return [np.flatnonzero(part) for part in np.split(flags, np.cumsum([len(r) for r in rows])[:-1])]


_NONE = np.empty(0, dtype=np.int64)  # no suspect frames


def step_worlds(
    rollout: BatchRollout, which: Sequence[int], nstep: int
) -> list[WorldFrames | PhysicsFailure]:
    """Advance worlds `which` of `rollout` by `nstep` steps each, following each one's twist command
    through its ramp, latency and IK, in one batched rollout; returns each world's frames (or its
    PhysicsFailure). Each world's `since_frame`, `frame_twist` and `frame_settled` end as its own
    `OmniPhysics.step` would leave them."""
    worlds = rollout.worlds
    plans = plan_worlds([worlds[i] for i in which], nstep)
    OmniPhysics.steps_taken += nstep * len(plans)
    results = rollout.run(which, [plan.ctrl for plan in plans])
    frames = [
        None if isinstance(s, PhysicsFailure) else _frames(s, p, rollout) for s, p in zip(results, plans)
    ]
    stepped = [f[1] for f in frames if f is not None]
    suspect = iter(_suspect(worlds[which[0]], stepped, rollout) if stepped else ())
    out: list[WorldFrames | PhysicsFailure] = []
    for i, plan, states, framed in zip(which, plans, results, frames):
        if framed is None:
            out.append(states)
            continue
        world, world_frames, suspects = worlds[i], framed[0], next(suspect)
        if suspects is not _NONE:
            try:
                _check(world, world_frames, suspects, states, rollout)
            except PhysicsFailure as failure:
                out.append(failure)
                continue
        out.append(world_frames)
        if plan.frame_steps:
            OmniPhysics.frame_batches += 1
            world.frame_twist, world.frame_settled = plan.frame_twists[-1], plan.frame_settled[-1]
    return out
