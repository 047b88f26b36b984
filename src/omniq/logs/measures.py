"""The measures of a logged trajectory: corners, reversals, turning in place, heading change per
metre, path ratio, RMS jerk, and changes of the command and of the dominant state.

The path measures look at the path in the plane, parameterised by arc length, so that how fast
the robot went, and how long it stood, do not matter:

1. **Path.** A logged sample becomes a vertex of the path once it lies `VERTEX_STEP` (1 cm) or
   more from the previous vertex, so standing still (also while rotating in place) adds nothing;
   a stop is a single point of the path. The vertices are resampled every `SPACING` (2 cm).
2. **Direction of travel** at a point: the heading of the chord from the point `CHORD` (10 cm)
   of path earlier to it; undefined where that chord is shorter than half of `CHORD` (the path
   folded back on itself). Because stops are points, a stop followed by motion compares the
   direction before the stop with the direction after it; a final stop adds nothing.
3. **Turning.** At each point, the change of direction within the stretch of path `STRETCH`
   (0.6 m) before it is the largest difference between its direction and any direction in that
   stretch. A run of consecutive points where that change exceeds `CORNER_ANGLE` (45 deg) is one
   event, however many samples it spans; its size is the largest change in the run. An event of
   more than `REVERSAL_ANGLE` (135 deg) is a **reversal** (and not also a corner), any other a
   **corner**. A 0.6 m stretch of a 1 m radius arc turns 34 deg (45 deg would take 0.785 m), so
   an arc is no corner; a 90 deg switch of direction at full speed under the acceleration ramp
   takes about 0.55 m of path, so the whole switch fits in one stretch and counts as 90 deg.
4. **Forced corners.** Where targets are known, a corner is forced if its 45 deg point is
   reached at most `FORCED_WITHIN` (2 s) of moving time (time at `MIN_SPEED` or more) after a
   new target appeared, else mid-leg; reversals are split the same way.
5. **Turning in place**: the time the robot translates slower than `MIN_SPEED` (5 cm/s) while its
   yaw changes faster than `MIN_YAW_RATE` (0.1 rad/s), between consecutive samples.
6. **Heading change per metre**: the summed absolute change of the direction of travel (a
   reversal adds pi) over the path length; None for a path of length 0.
7. **Command changes** (from the control steps of a log's `/state`; a count over a threshold, so it
   sees a switch of unit actions and not a blend that swings a little at every step; the
   threshold-free `command_variation_per_m` / `_per_s` sum the norm of every change, in the same
   units, over the path length and over the run's time): the control steps whose
   commanded twist differs from the previous step's by a norm of `COMMAND_CHANGE` (1.0) or more,
   with vx, vy in units of the unit speed (0.5 m/s) and wz in units of the unit yaw rate (pi/4
   rad/s): switching between two unit actions (FWD to LEFT: 1.41, FWD to BWD: 2) counts, a
   blended command swinging by less than 60 deg does not. None where there are no control steps.
8. **Back-and-forth cycles** (from the dominant state of each control step in `/state`): the
   dominant state goes A -> B -> A and B lasted at most `BACK_AND_FORTH_WITHIN` (3 s), i.e. the
   robot crossed a state boundary and came back across the same boundary within 3 s. Consecutive
   equal states are one visit; A -> B -> A -> B holds two cycles (ABA and BAB). None where there
   are no control steps.
9. **Path ratio**: the path length over the straight-line distance, summed over the targets, from
   where the robot was when each target appeared to it (below 1 is possible: a target counts as
   reached up to the goal radius short of it). None without targets or for a zero distance.
10. **Yaw change**: the summed absolute change of the chassis yaw (unwrapped), turning in place
   included. **RMS jerk**: the RMS of the third time-derivative of the position, after a centred
   moving average over `JERK_WINDOW` samples (about 0.16 s at the 0.032 s logging interval; it
   shrinks, odd, to leave four smoothed samples), from divided differences; None for fewer than
   four samples. 11. **Curvature** and **mid-leg heading change** per metre: `omniq.logs.geometry`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from omniq.errors import OmniqError
from omniq.logs.geometry import geometry_measures
from omniq.logs.reader import EpisodeLog, read_episode

VERTEX_STEP = 0.01  # m: a sample this far from the last vertex starts a new one
SPACING = 0.02  # m: resampling of the path
CHORD = 0.10  # m: the direction of travel is that of a chord this long
STRETCH = 0.60  # m: changes of direction are compared across this much path
CORNER_ANGLE = np.pi / 4  # rad: a change larger than this within the stretch is a corner ...
REVERSAL_ANGLE = 3 * np.pi / 4  # rad: ... or, larger than this, a reversal
FORCED_WITHIN = 2.0  # s of moving time after a new target appeared: a corner then is forced
MIN_SPEED = 0.05  # m/s: slower counts as standing (for turning in place and moving time)
MIN_YAW_RATE = 0.1  # rad/s: faster counts as turning
COMMAND_CHANGE = 1.0  # norm of a command change in unit actions that counts
UNIT_SPEED = 0.5  # m/s of a unit translation (TaskConfig.max_speed)
UNIT_YAW_RATE = np.pi / 4  # rad/s of a unit rotation (TaskConfig.max_yaw_rate)
BACK_AND_FORTH_WITHIN = 3.0  # s: a return to the previous dominant state within this is a cycle
JERK_WINDOW = 5  # samples of the moving average the jerk is taken from


@dataclass(frozen=True)
class PathMeasures:
    """The path measures of one trajectory (see the module docstring)."""

    path_length_m: float
    corners: int
    reversals: int
    turn_in_place_s: float
    heading_change_rad_per_m: float | None
    command_changes: int | None = None
    forced_corners: int | None = None
    midleg_corners: int | None = None
    forced_reversals: int | None = None
    midleg_reversals: int | None = None
    back_and_forth: int | None = None
    control_steps: int | None = None
    corner_times_s: tuple[float, ...] = ()  # when each corner reached 45 deg
    reversal_times_s: tuple[float, ...] = ()
    straight_line_m: float | None = None
    path_ratio: float | None = None
    yaw_change_rad: float = 0.0
    rms_jerk: float | None = None
    command_variation_per_m: float | None = None
    command_variation_per_s: float | None = None
    curvature_per_m: float | None = None  # RMS curvature, 1/m (omniq.logs.geometry)
    midleg_heading_change_per_m: float | None = None  # rad/m, mid-leg only (omniq.logs.geometry)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready (None stays None; forced/mid-leg only where targets were known)."""
        data = asdict(self)
        data["corner_times_s"] = [round(t, 3) for t in self.corner_times_s]
        data["reversal_times_s"] = [round(t, 3) for t in self.reversal_times_s]
        if self.forced_corners is None:
            for key in FORCED_KEYS:
                del data[key]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> PathMeasures:
        """Inverse of `as_dict` (the corner times as rounded there)."""
        values = {f.name: data[f.name] for f in fields(cls) if f.name in data}
        for key in ("corner_times_s", "reversal_times_s"):
            values[key] = tuple(values.get(key, ()))
        return cls(**values)


FORCED_KEYS = ("forced_corners", "midleg_corners", "forced_reversals", "midleg_reversals")


def _vertices(t: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times and positions of the path's vertices (samples VERTEX_STEP apart or more)."""
    keep = [0]
    for i in range(1, len(t)):
        if np.hypot(*(xy[i] - xy[keep[-1]])) >= VERTEX_STEP:
            keep.append(i)
    return t[keep], xy[keep]


def _directions(t: np.ndarray, xy: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Path length, and arc length, time and unwrapped direction of travel of the defined points."""
    tv, pv = _vertices(t, xy)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pv, axis=0), axis=1))])
    length = float(arc[-1])
    s = np.arange(0.0, length + 1e-12, SPACING)
    back = int(round(CHORD / SPACING))
    if s.size <= back:
        return length, np.zeros(0), np.zeros(0), np.zeros(0)
    points = np.column_stack([np.interp(s, arc, pv[:, 0]), np.interp(s, arc, pv[:, 1])])
    times = np.interp(s, arc, tv)
    chord = points[back:] - points[:-back]
    defined = np.linalg.norm(chord, axis=1) >= 0.5 * CHORD
    heading = np.unwrap(np.arctan2(chord[defined, 1], chord[defined, 0]))
    return length, s[back:][defined], times[back:][defined], heading


def _events(s: np.ndarray, heading: np.ndarray) -> list[tuple[int, float]]:
    """(index where the change first exceeded CORNER_ANGLE, largest change) of each turning event."""
    first = np.searchsorted(s, s - STRETCH - 1e-9, side="left")
    change = np.array([np.max(np.abs(heading[j] - heading[first[j] : j + 1])) for j in range(s.size)])
    turning = change > CORNER_ANGLE
    events = []
    j = 0
    while j < s.size:
        if turning[j]:
            end = j
            while end + 1 < s.size and turning[end + 1]:
                end += 1
            events.append((j, float(change[j : end + 1].max())))
            j = end + 1
        else:
            j += 1
    return events


def _moving_clock(t: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """At each sample, the time so far spent translating at MIN_SPEED or more."""
    dt = np.diff(t)
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=1) / dt
    return np.concatenate([[0.0], np.cumsum(np.where(speed >= MIN_SPEED, dt, 0.0))])


def _moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0 where the whole window fits (len - window + 1 rows)."""
    kernel = np.ones(window) / window
    if values.ndim == 1:
        return np.convolve(values, kernel, mode="valid")
    return np.stack([np.convolve(col, kernel, mode="valid") for col in values.T], axis=1)


def _derivative(times: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Divided difference of `values` over `times`, placed at the interval midpoints."""
    return 0.5 * (times[1:] + times[:-1]), np.diff(values, axis=0) / np.diff(times)[:, None]


def _jerk(t: np.ndarray, xy: np.ndarray, window: int = JERK_WINDOW) -> tuple[np.ndarray, np.ndarray] | None:
    """Times and squared norms of the third derivative of the smoothed positions (see `rms_jerk`)."""
    limit = t.size - 3  # the widest window that leaves 4 smoothed samples (enough for one jerk value)
    if limit < 1:
        return None
    window = max(1, min(window, limit if limit % 2 else limit - 1))
    ts, ps = _moving_average(t, window), _moving_average(xy, window)
    tv, v = _derivative(ts, ps)
    ta, a = _derivative(tv, v)
    tj, jerk = _derivative(ta, a)
    return tj, np.sum(jerk**2, axis=1)


def rms_jerk(t: np.ndarray, xy: np.ndarray, window: int = JERK_WINDOW) -> float | None:
    """RMS of the third derivative of the smoothed positions `xy` (N, 2) at times `t` (N,); the
    window shrinks (odd sizes) to leave four smoothed samples; None for fewer than four samples."""
    jerk = _jerk(t, xy, window)
    return None if jerk is None else float(np.sqrt(np.mean(jerk[1])))


def straight_line(t: np.ndarray, xy: np.ndarray, appeared_s: Sequence[float], targets: np.ndarray) -> float:
    """Sum over targets of the distance from the robot's position when the target appeared
    (interpolated, clamped to the first and last sample) to the target."""
    starts = np.asarray(appeared_s, dtype=float).reshape(-1)
    goals = np.asarray(targets, dtype=float).reshape(-1, 2)
    if goals.shape[0] != starts.size:
        raise ValueError(f"need one target per appearance, got {goals.shape[0]} and {starts.size}")
    start_xy = np.column_stack([np.interp(starts, t, xy[:, 0]), np.interp(starts, t, xy[:, 1])])
    return float(np.linalg.norm(goals - start_xy, axis=1).sum())


def _forced(t: np.ndarray, xy: np.ndarray, appeared_s: Sequence[float], times: list[float]) -> int:
    """How many of the events at `times` come at most FORCED_WITHIN of moving time after a target appeared."""
    clock = _moving_clock(t, xy)
    appeared = np.sort(np.asarray(appeared_s, dtype=float))

    def is_forced(when: float) -> bool:
        earlier = appeared[appeared <= when]
        moving = np.interp(when, t, clock) - np.interp(earlier[-1], t, clock) if earlier.size else np.inf
        return bool(moving <= FORCED_WITHIN)

    return sum(map(is_forced, times))


def command_changes(
    twists: np.ndarray, unit_speed: float = UNIT_SPEED, unit_yaw_rate: float = UNIT_YAW_RATE
) -> int:
    """Control steps whose command changed by COMMAND_CHANGE or more in unit actions (`command_steps`)."""
    return int(np.count_nonzero(command_steps(twists, unit_speed, unit_yaw_rate) >= COMMAND_CHANGE))


def command_steps(
    twists: np.ndarray, unit_speed: float = UNIT_SPEED, unit_yaw_rate: float = UNIT_YAW_RATE
) -> np.ndarray:
    """The norm of the command's change at each control step after the first, in unit actions
    (vx, vy / unit_speed, wz / unit_yaw_rate)."""
    twists = np.asarray(twists, dtype=float).reshape(-1, 3)
    scaled = twists / np.array([unit_speed, unit_speed, unit_yaw_rate])
    return np.linalg.norm(np.diff(scaled, axis=0), axis=1)


def command_variation(
    twists: np.ndarray, unit_speed: float = UNIT_SPEED, unit_yaw_rate: float = UNIT_YAW_RATE
) -> float:
    """The summed norm of the command's changes in unit actions (`command_steps`): threshold-free."""
    return float(command_steps(twists, unit_speed, unit_yaw_rate).sum())


def back_and_forth(times: np.ndarray, states: np.ndarray, within: float = BACK_AND_FORTH_WITHIN) -> int:
    """Cycles A -> B -> A of the dominant state `states` (one per control step at `times`) whose
    visit to B, from its first step to the first step back in A, lasted at most `within` seconds."""
    times = np.asarray(times, dtype=float).reshape(-1)
    states = np.asarray(states).reshape(-1)
    if times.shape != states.shape:
        raise ValueError(f"need one time per state, got {times.shape} and {states.shape}")
    starts = np.flatnonzero(np.concatenate([[True], states[1:] != states[:-1]]))
    visits, began = states[starts], times[starts]
    cycles = (visits[2:] == visits[:-2]) & (began[2:] - began[1:-1] <= within)
    return int(np.count_nonzero(cycles))


def path_measures(
    t: np.ndarray,
    poses: np.ndarray,
    *,
    target_appeared_s: Sequence[float] | None = None,
    targets: np.ndarray | None = None,
    twists: np.ndarray | None = None,
    decisions: tuple[np.ndarray, np.ndarray] | None = None,
    unit_speed: float = UNIT_SPEED,
    unit_yaw_rate: float = UNIT_YAW_RATE,
) -> PathMeasures:
    """The measures of `poses` (N, 3: x, y, yaw in the world) at increasing times `t` (N,).

    `target_appeared_s`: when each target appeared (gives forced / mid-leg corners) and `targets`
    (K, 2): where each of them was (with it, the path ratio); `twists`:
    the commanded twist of each control step (gives command_changes); `decisions`: the time and
    dominant state of each control step (gives back_and_forth and control_steps). See the module
    docstring.
    """
    t = np.asarray(t, dtype=float)
    poses = np.asarray(poses, dtype=float)
    if t.ndim != 1 or t.size == 0 or poses.shape != (t.size, 3):
        raise ValueError(f"need t (N,) and poses (N, 3), got {t.shape} and {poses.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(poses))) or np.any(np.diff(t) <= 0):
        raise ValueError("t and poses must be finite and t strictly increasing")
    xy = poses[:, :2]
    length, s, times, heading = _directions(t, xy)
    corners, reversals = [], []
    for index, size in _events(s, heading):
        (reversals if size > REVERSAL_ANGLE else corners).append(float(times[index]))

    dt = np.diff(t)
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=1) / dt
    yaw_rate = np.abs(np.diff(np.unwrap(poses[:, 2]))) / dt
    in_place = float(dt[(speed < MIN_SPEED) & (yaw_rate > MIN_YAW_RATE)].sum())

    forced = None if target_appeared_s is None else _forced(t, xy, target_appeared_s, corners)
    forced_reversals = None if target_appeared_s is None else _forced(t, xy, target_appeared_s, reversals)
    known = target_appeared_s is not None and targets is not None
    straight = straight_line(t, xy, target_appeared_s, targets) if known else None
    return PathMeasures(
        path_length_m=length,
        corners=len(corners),
        reversals=len(reversals),
        turn_in_place_s=in_place,
        heading_change_rad_per_m=float(np.abs(np.diff(heading)).sum()) / length if length > 0 else None,
        command_changes=None if twists is None else command_changes(twists, unit_speed, unit_yaw_rate),
        forced_corners=forced,
        midleg_corners=None if forced is None else len(corners) - forced,
        forced_reversals=forced_reversals,
        midleg_reversals=None if forced_reversals is None else len(reversals) - forced_reversals,
        back_and_forth=None if decisions is None else back_and_forth(*decisions),
        control_steps=None if decisions is None else len(decisions[1]),
        corner_times_s=tuple(corners),
        reversal_times_s=tuple(reversals),
        straight_line_m=straight,
        path_ratio=length / straight if straight else None,
        yaw_change_rad=float(np.abs(np.diff(np.unwrap(poses[:, 2]))).sum()),
        rms_jerk=rms_jerk(t, xy),
        **_variation_rates(twists, length, float(t[-1] - t[0]), unit_speed, unit_yaw_rate),
        **geometry_measures((s, times, heading), t, _moving_clock(t, xy), target_appeared_s, FORCED_WITHIN),
    )


def _variation_rates(
    twists: np.ndarray | None, length: float, duration: float, unit_speed: float, unit_yaw_rate: float
) -> dict[str, float | None]:
    """`command_variation` per metre of path and per second of the run (None without control steps,
    or over a path or a run of length 0)."""
    if twists is None:
        return {"command_variation_per_m": None, "command_variation_per_s": None}
    total = command_variation(twists, unit_speed, unit_yaw_rate)
    per_m, per_s = (total / length if length > 0 else None), (total / duration if duration > 0 else None)
    return {"command_variation_per_m": per_m, "command_variation_per_s": per_s}


def target_appearances(log: EpisodeLog) -> list[float]:
    """When each target of an episode log appeared: its first frame, and each change of target."""
    if not len(log.frame_times):
        return []
    moved = np.any(np.diff(log.targets, axis=0) != 0, axis=1)
    return [float(log.frame_times[0]), *log.frame_times[1:][moved].tolist()]


def _targets_at(log: EpisodeLog, times: Sequence[float]) -> np.ndarray:
    """The target of `log` at each of `times` (frame times of `log`), shape (K, 2)."""
    frames = np.searchsorted(log.frame_times, np.asarray(times, dtype=float))
    return log.targets[frames].reshape(-1, 2)


def _unit_sizes(metadata: dict[str, object]) -> tuple[float, float]:
    """The task's unit speed and yaw rate, from a training log's metadata if it has them."""
    config = metadata.get("config")
    task = config.get("task") if isinstance(config, dict) else None
    if isinstance(task, dict):
        speed, yaw_rate = task.get("max_speed"), task.get("max_yaw_rate")
        if isinstance(speed, (int, float)) and isinstance(yaw_rate, (int, float)):
            return float(speed), float(yaw_rate)
    return UNIT_SPEED, UNIT_YAW_RATE


def log_measures(log: EpisodeLog) -> PathMeasures:
    """The measures of an episode log. A log with control steps (`/state`, an episode with targets)
    also gets command_changes and forced / mid-leg corners; a drive log gets neither."""
    if not len(log.frame_times):
        raise OmniqError(f"{log.path}: no physics frames to measure")
    keep = np.concatenate([[True], np.diff(log.frame_times) > 0])  # a repeated frame time adds nothing
    episode = bool(log.steps)
    appeared = target_appearances(log)
    speed, yaw_rate = _unit_sizes(log.metadata)
    return path_measures(
        log.frame_times[keep],
        log.base_poses[keep],
        target_appeared_s=appeared if episode else None,
        targets=_targets_at(log, appeared) if episode else None,
        twists=log.step_field("twist_command") if episode else None,
        decisions=(log.step_field("time"), log.step_field("dominant_state")) if episode else None,
        unit_speed=speed,
        unit_yaw_rate=yaw_rate,
    )


def measure_logs(paths: Sequence[str | Path]) -> list[dict[str, object]]:
    """One JSON-ready object per log: {"log": path, "corners": ..., ...} (None where undefined)."""
    return [{"log": str(path), **log_measures(read_episode(path)).as_dict()} for path in paths]
