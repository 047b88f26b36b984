"""Open-loop driving with constant body twists, one or a plan of them (what `omniq drive` runs)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from omniq.angles import wrap_angle
from omniq.errors import PhysicsFailure, reason_of
from omniq.sim.batch import batch_rollout
from omniq.sim.physics import OmniPhysics
from omniq.sim.plans import Segment
from omniq.sim.stepping import plan_steps

SETTLE_SECONDS = 1.0  # after the drive: command zero and let the robot come to rest


class DriveRecorder(Protocol):
    """What a drive hands its log to (the episode log's `PhysicsRecorder` is one)."""

    def start(self, physics: OmniPhysics) -> None: ...
    def event(self, when: float, message: str) -> None: ...
    def stop(self, physics: OmniPhysics, cut_short: str | None = None) -> None: ...


@dataclass(frozen=True)
class DriveResult:
    """Commanded vs measured motion of one drive, in the start frame (x forward, y left)."""

    commanded: np.ndarray  # (3,) twist asked for (after wheel-limit scaling)
    measured: np.ndarray  # (3,) mean measured body twist once the ramp settled, else at the segment's end
    commanded_displacement: np.ndarray  # (3,) x, y, yaw the ramped command integrates to
    displacement: np.ndarray  # (3,) x, y, yaw actually moved
    max_tilt_deg: float
    settled: bool = True  # `measured` is a mean over frames after the ramp reached a non-zero command

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form: keys commanded, measured, displacement, max_tilt_deg and more."""

        def named(v: np.ndarray) -> dict[str, float]:
            return {"x": float(v[0]), "y": float(v[1]), "yaw": float(v[2])}

        return {
            "commanded": {
                "vx": float(self.commanded[0]),
                "vy": float(self.commanded[1]),
                "wz": float(self.commanded[2]),
            },
            "measured": {
                "vx": float(self.measured[0]),
                "vy": float(self.measured[1]),
                "wz": float(self.measured[2]),
            },
            "displacement": named(self.displacement),
            "commanded_displacement": named(self.commanded_displacement),
            "max_tilt_deg": self.max_tilt_deg,
            "settled": self.settled,
        }


def _in_frame(pose: np.ndarray, origin: np.ndarray) -> np.ndarray:
    c, s = np.cos(origin[2]), np.sin(origin[2])
    dx, dy = pose[:2] - origin[:2]
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap_angle(pose[2] - origin[2])])


class _DriveWatcher:
    """Frame observer: integrates the ramped command, records tilt and the settled twist."""

    def __init__(self, physics: OmniPhysics) -> None:
        self.commanded_pose = np.zeros(3)  # x, y, unwrapped yaw in the start frame
        self.max_tilt = 0.0
        self.settled_twists: list[np.ndarray] = []
        self._last_time = physics.data.time

    def __call__(self, physics: OmniPhysics) -> None:
        dt = physics.data.time - self._last_time
        self._last_time = physics.data.time
        vx, vy, wz = physics.frame_twist
        yaw = self.commanded_pose[2] + 0.5 * wz * dt  # midpoint rule on SE(2)
        self.commanded_pose += dt * np.array(
            [np.cos(yaw) * vx - np.sin(yaw) * vy, np.sin(yaw) * vx + np.cos(yaw) * vy, wz]
        )
        self.max_tilt = max(self.max_tilt, physics.tilt_deg())
        if physics.frame_settled and np.any(physics.twist_command):
            self.settled_twists.append(physics.base_twist())


def drive(
    physics: OmniPhysics, twist: np.ndarray, seconds: float, recorder: DriveRecorder | None = None
) -> DriveResult:
    """Drive from rest with `twist` for `seconds`, then stop; report what happened (and log it)."""
    if seconds <= 0:
        raise ValueError("seconds must be positive")
    vx, vy, wz = np.asarray(twist, dtype=float)
    return drive_plan(physics, [Segment(vx, vy, wz, seconds)], recorder=recorder)


def drive_plan(
    physics: OmniPhysics, segments: Sequence[Segment], recorder: DriveRecorder | None = None
) -> DriveResult:
    """Drive from rest through `segments` one after another (each command through the wheel-limit
    scaling and the acceleration ramp, so a switch is ramped too), then command zero for
    `SETTLE_SECONDS`. `commanded` and `measured` are those of the last segment; the displacement
    covers the whole plan."""
    if not segments:
        raise ValueError("a plan needs at least one segment")
    physics.place_robot()
    settle_steps = int(round(0.5 / physics.model.opt.timestep))
    physics.step(settle_steps)  # let the chassis sink onto its rollers
    start = physics.base_pose()
    watcher = _DriveWatcher(physics)
    physics.frame_observers.append(watcher)
    if recorder is not None:
        recorder.start(physics)
    try:
        for segment in segments:
            commanded = physics.command_twist(segment.twist)
            watcher.settled_twists.clear()
            if recorder is not None:
                recorder.event(physics.data.time, f"drive with twist {np.round(commanded, 4).tolist()}")
            physics.step(int(round(segment.seconds / physics.model.opt.timestep)))
        settled = bool(watcher.settled_twists)
        measured = np.mean(watcher.settled_twists, axis=0) if watcher.settled_twists else physics.base_twist()
        physics.command_twist(np.zeros(3))
        if recorder is not None:
            recorder.event(physics.data.time, "stop")
        physics.step(int(round(SETTLE_SECONDS / physics.model.opt.timestep)))
    except BaseException as exc:  # the log says why the drive ended early
        if recorder is not None:
            recorder.stop(physics, cut_short=reason_of(exc))
            recorder = None
        raise
    finally:
        physics.frame_observers.remove(watcher)
        if recorder is not None:
            recorder.stop(physics)
    cmd = watcher.commanded_pose
    return DriveResult(
        commanded=commanded,
        measured=measured,
        commanded_displacement=np.array([cmd[0], cmd[1], wrap_angle(cmd[2])]),
        displacement=_in_frame(physics.base_pose(), start),
        max_tilt_deg=watcher.max_tilt,
        settled=settled,
    )


# The drives a change of the model must reproduce (models/README.md): three single-axis drives, one
# combined twist, and the four plans of the smoothness measures' physics tests.
_FORWARD, _BACKWARD, _LEFT = (
    Segment(vx=0.5, seconds=3),
    Segment(vx=-0.5, seconds=3),
    Segment(vy=0.5, seconds=3),
)
CHECK_DRIVES: dict[str, tuple[Segment, ...]] = {
    "vx 0.5 m/s, 3 s": (Segment(vx=0.5, seconds=3),),
    "vy 0.5 m/s, 3 s": (Segment(vy=0.5, seconds=3),),
    "wz 0.785 rad/s, 3 s": (Segment(wz=0.785, seconds=3),),
    "vx 0.35, vy 0.35, wz 0.5, 3 s": (Segment(vx=0.35, vy=0.35, wz=0.5, seconds=3),),
    "left, then forward": (_LEFT, _FORWARD),
    "one-metre arc": (Segment(vx=0.4, wz=0.4, seconds=6),),
    "stop, rotate, go": (
        Segment(vx=0.5, seconds=2),
        Segment(seconds=1.5),
        Segment(wz=np.pi / 4, seconds=2),
        Segment(vx=0.5, seconds=2),
    ),
    "forward, then backward": (_FORWARD, _BACKWARD),
}


def check_drive_displacements(physics: OmniPhysics) -> dict[str, np.ndarray]:
    """The displacement (x, y, yaw in the start frame) of each of `CHECK_DRIVES` on `physics`."""
    return {name: drive_plan(physics, plan).displacement for name, plan in CHECK_DRIVES.items()}


def _stretches(physics: OmniPhysics, segments: Sequence[Segment]) -> list[tuple[np.ndarray | None, int]]:
    """The (twist to command, or None: keep; steps) stretches of `drive_plan` over `segments`."""
    dt = physics.model.opt.timestep
    return [
        (None, int(round(0.5 / dt))),
        *((np.asarray(s.twist, dtype=float), int(round(s.seconds / dt))) for s in segments),
        (np.zeros(3), int(round(SETTLE_SECONDS / dt))),
    ]


def drive_plans_together(
    worlds: Sequence[OmniPhysics], plans: Sequence[Sequence[Segment]]
) -> list[np.ndarray]:
    """The displacement (x, y, yaw in the start frame) of each world driving its plan as `drive_plan`
    drives it, every stretch of all the worlds in one batched call (`batch_rollout`: on MuJoCo Warp,
    one lockstep batch). Each world steps exactly the stretches `drive_plan` steps, so on MuJoCo C each
    displacement is the same bits as `drive_plan`'s. PhysicsFailure if a world's simulation fails."""
    rollout = batch_rollout(worlds)
    try:
        stretches = [_stretches(w, plan) for w, plan in zip(worlds, plans)]
        for world in worlds:
            world.place_robot()
        starts: list[np.ndarray] = []
        for r in range(max(len(s) for s in stretches)):
            which = [i for i, s in enumerate(stretches) if r < len(s)]
            if r == 1:
                starts = [w.base_pose() for w in worlds]
            for i in which:
                twist = stretches[i][r][0]
                if twist is not None:
                    worlds[i].command_twist(twist)
            ctrl = [plan_steps(worlds[i], stretches[i][r][1]).ctrl for i in which]
            failed = [s for s in rollout.run(which, ctrl) if isinstance(s, PhysicsFailure)]
            if failed:
                raise failed[0]
    finally:
        rollout.close()
    return [_in_frame(w.base_pose(), start) for w, start in zip(worlds, starts)]


def check_drives_together(worlds: Sequence[OmniPhysics]) -> dict[str, np.ndarray]:
    """`check_drive_displacements` with one world a drive (len(CHECK_DRIVES) of them), in one batch."""
    if len(worlds) != len(CHECK_DRIVES):
        raise ValueError(f"one world a check drive: {len(CHECK_DRIVES)} worlds, got {len(worlds)}")
    return dict(zip(CHECK_DRIVES, drive_plans_together(worlds, list(CHECK_DRIVES.values()))))
