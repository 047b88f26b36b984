"""What a logged episode shows at each moment, for the video overlay: its targets (where, when
they appeared, how they ended, from ``/events``), the trail, the speed and the decision in force
(named by the log's metadata). Everything comes from the log; nothing here imports the learners.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from omniq.errors import OmniqError
from omniq.logs.plots import _describe_run
from omniq.logs.reader import EpisodeLog

__all__ = ["EpisodeStory", "Target", "chord_vertices", "episode_targets"]

TIME_TOLERANCE = 1e-6  # s
_TRAIL_STEP = 0.02  # m: a trail point every 2 cm travelled
_TRAIL_TOLERANCE = 0.002  # m: a trail vertex goes when the path it stands for stays this close to a chord
_TRAIL_MAX = 2000  # segments; longer trails are thinned
_SPEED_WINDOW = 0.25  # s over which the shown speed is averaged
_TARGET_AT = re.compile(r"target (\d+) at \(([-+0-9.eE]+), ([-+0-9.eE]+)\)")
_TARGET_END = re.compile(r"target (\d+) (reached|missed)")


def chord_vertices(points: np.ndarray, tolerance: float, longest: int = 256) -> np.ndarray:
    """Indices of the vertices of polyline ``points`` (k, 2) that a trail needs: a vertex goes when every
    point between the kept one before it and the next stays within ``tolerance`` of the chord joining
    them. Greedy from the start, so the vertices up to any point are the same however long the polyline
    grows (a replay's trail does not flicker); the first and the last are always kept, and one at least
    every ``longest`` points (a long straight run costs linear time, not quadratic)."""
    if len(points) <= 2:
        return np.arange(len(points))
    keep, anchor = [0], 0
    for j in range(2, len(points)):
        if j - anchor > longest:
            anchor = j - 1
            keep.append(anchor)
            continue
        chord = points[j] - points[anchor]
        between = points[anchor + 1 : j] - points[anchor]
        length2 = float(chord @ chord)
        along = np.clip(between @ chord / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(between))
        if np.max(np.hypot(*(between - along[:, None] * chord).T)) > tolerance:
            anchor = j - 1
            keep.append(anchor)
    keep.append(len(points) - 1)
    return np.array(keep)


def thinned(idx: np.ndarray, most: int) -> np.ndarray:
    """At most ``most`` (>= 2) of ``idx``: every stride-th from the first, and the last, the stride the
    least power of two that fits. As ``idx`` grows the kept ones change only where the stride doubles, so
    a long replay's trail does not flicker from frame to frame."""
    if len(idx) <= most:
        return idx
    stride = 1 << int(np.ceil(np.log2((len(idx) - 1) / (most - 1))))
    return np.append(idx[: len(idx) - 1 : stride], idx[-1])


@dataclass(frozen=True)
class Target:
    """One target of a logged episode: where, when it appeared, when and how it ended."""

    position: tuple[float, float]
    appeared: float
    ended: float | None = None
    reached: bool = False

    def status(self, t: float) -> str:
        if self.ended is not None and t >= self.ended - TIME_TOLERANCE:
            return "reached" if self.reached else "missed"
        return "current" if t >= self.appeared - TIME_TOLERANCE else "future"


def episode_targets(log: EpisodeLog) -> list[Target]:
    """The episode's targets from its ``/events`` ("target k at (x, y)", "target k reached|missed");
    a log without events falls back to the distinct target positions of ``/physics``."""
    appeared: dict[int, tuple[float, tuple[float, float]]] = {}
    ended: dict[int, tuple[float, bool]] = {}
    for when, message in log.events:
        if m := _TARGET_AT.match(message):
            appeared.setdefault(int(m[1]), (when, (float(m[2]), float(m[3]))))
        elif m := _TARGET_END.match(message):
            ended.setdefault(int(m[1]), (when, m[2] == "reached"))
    if not log.events and len(log.frame_times):
        finite = np.all(np.isfinite(log.targets), axis=1)
        times, targets = log.frame_times[finite], log.targets[finite]
        change = np.r_[True, np.any(np.abs(np.diff(targets, axis=0)) > 1e-9, axis=1)] if len(targets) else []
        for k, i in enumerate(np.flatnonzero(change), start=1):
            appeared[k] = (float(times[i]), (float(targets[i, 0]), float(targets[i, 1])))
    out = []
    for k in sorted(appeared):
        when, position = appeared[k]
        end, reached = ended.get(k, (None, False))
        out.append(Target(position, when, end, reached))
    return out


def _names(metadata: dict, key: str) -> list[str]:
    names = metadata.get(key)
    return [str(n) for n in names] if isinstance(names, list) else []


class EpisodeStory:
    """What one log shows at each moment: trail, targets, speed, decision; precomputed once."""

    def __init__(self, log: EpisodeLog, label: str | None = None) -> None:
        if not len(log.frame_times):
            raise OmniqError(f"{log.path or 'the log'} has no physics frames to replay")
        self.log = log
        self.label = label or str(
            log.metadata.get("label")
            or _describe_run(log.metadata)
            or (log.path.stem if log.path else "episode")
        )
        self.times = log.frame_times
        xy = log.base_poses[:, :2]
        keep, last = [0], xy[0]
        for i in range(1, len(xy)):
            if np.hypot(*(xy[i] - last)) >= _TRAIL_STEP:
                keep.append(i)
                last = xy[i]
        self._spaced = np.array(keep)
        self._trail_idx = self._spaced[chord_vertices(xy[self._spaced], _TRAIL_TOLERANCE)]
        before = np.clip(np.searchsorted(self.times, self.times - _SPEED_WINDOW), 0, len(self.times) - 1)
        dt = self.times - self.times[before]
        dist = np.hypot(*(xy - xy[before]).T)
        self.speeds = np.divide(dist, dt, out=np.zeros_like(dist), where=dt > 0)
        self.targets = episode_targets(log)
        self.state_names = _names(log.metadata, "state_names")
        self.action_names = _names(log.metadata, "action_names")
        self._step_times = np.array([s.time for s in log.steps], dtype=float)

    def frame_index(self, t: float) -> int:
        """The last logged physics frame at or before sim time ``t`` (the first before it starts)."""
        i = int(np.searchsorted(self.times, t + TIME_TOLERANCE, side="right")) - 1
        return min(max(i, 0), len(self.times) - 1)

    def trail(self, i: int) -> np.ndarray:
        """(k, 2) points of the path up to physics frame ``i`` (thinned to at most _TRAIL_MAX segments)."""
        idx = self._trail_idx[self._trail_idx <= i]
        head = self._spaced[np.searchsorted(self._spaced, i, side="right") - 1]
        if head > idx[-1]:  # the chord from the last vertex to here keeps the path within the tolerance
            idx = np.append(idx, head)
        idx = thinned(idx, _TRAIL_MAX)
        points = self.log.base_poses[idx, :2]
        return np.vstack([points, self.log.base_poses[i, :2]])

    def current_target(self, t: float) -> int:
        """1-based number of the target shown at ``t`` (0 before any)."""
        return sum(target.appeared <= t + TIME_TOLERANCE for target in self.targets)

    def decision(self, t: float) -> str | None:
        """'state S10  action FWD' of the control step in force at ``t``; None without /state."""
        if not len(self._step_times):
            return None
        k = int(np.searchsorted(self._step_times, t + TIME_TOLERANCE, side="right")) - 1
        if k < 0:
            return "state -  action -"
        step = self.log.steps[k]
        s, a = int(step.dominant_state), int(step.dominant_action)
        state = self.state_names[s] if 0 <= s < len(self.state_names) else f"#{s}"
        action = self.action_names[a] if 0 <= a < len(self.action_names) else ("-" if a < 0 else f"#{a}")
        return f"state {state}  action {action}"

    def lines(self, t: float, label: bool = True) -> list[str]:
        """The text overlay at sim time ``t``."""
        i = self.frame_index(t)
        shown = self.times[i]
        end = "  (end)" if t > self.times[-1] + TIME_TOLERANCE else ""
        lines = [self.label] if label else []
        info = f"t {shown:.1f} s{end}"
        if self.targets:
            info += f"  target {self.current_target(shown)}/{len(self.targets)}"
        lines.append(info)
        decision = self.decision(shown)
        lines.append(f"speed {self.speeds[i]:.2f} m/s" + (f"  {decision}" if decision else ""))
        return lines
