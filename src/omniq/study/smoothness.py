"""How smooth a robot trajectory is: path ratio, turning, jerk and abrupt changes of direction.

Input is a sampled trajectory (times `t`, poses x, y, yaw in the world frame, metres / radians;
the simulator logs one every 0.032 s) and the targets the robot was sent to, with the time each
appeared. Position derivatives are taken from a lightly smoothed copy of the path: a centred
moving average over `window` samples (default 5, about 0.16 s), kept only where the whole window
fits, then divided differences of successive order. The direction of travel is the direction of
that velocity and counts only where the speed exceeds `MIN_SPEED` (at rest it is noise).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

MIN_SPEED = 0.05  # m/s: below this the direction of travel is not defined
ABRUPT_ANGLE = np.pi / 4  # rad: a change of direction larger than this ...
ABRUPT_WITHIN = 0.5  # s: ... within this time is an abrupt turn


@dataclass(frozen=True)
class Smoothness:
    """Smoothness measures of one trajectory (nan where undefined, see `trajectory_smoothness`)."""

    path_length_m: float  # length of the travelled (x, y) path
    straight_line_m: float  # sum over targets of the distance from the robot, when the target appeared, to it
    path_ratio: float  # path_length / straight_line; below 1 is possible: a target counts as reached up to 0.6 m short of it
    heading_change_rad: float  # total absolute change of the direction of travel
    heading_change_per_m: float  # heading_change_rad / path_length_m
    yaw_change_rad: float  # total absolute change of the chassis yaw (unwrapped)
    rms_jerk: float  # RMS of the third time-derivative of the smoothed position, m/s^3
    abrupt_turns: int  # changes of travel direction by more than 45 deg within 0.5 s

    @classmethod
    def undefined(cls) -> Smoothness:
        """The measures of a run whose path was not logged (`--no-log`): all nan, no turns."""
        nan = float("nan")
        return cls(nan, nan, nan, nan, nan, nan, nan, 0)


def _moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0 where the whole window fits (len - window + 1 rows)."""
    kernel = np.ones(window) / window
    if values.ndim == 1:
        return np.convolve(values, kernel, mode="valid")
    return np.stack([np.convolve(col, kernel, mode="valid") for col in values.T], axis=1)


def _derivative(times: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Divided difference of `values` over `times`, placed at the interval midpoints."""
    return 0.5 * (times[1:] + times[:-1]), np.diff(values, axis=0) / np.diff(times)[:, None]


def _abrupt_turns(times: np.ndarray, direction: np.ndarray) -> int:
    """Separate episodes in which the unwrapped direction changes by > ABRUPT_ANGLE within ABRUPT_WITHIN."""
    first = np.searchsorted(times, times - ABRUPT_WITHIN, side="left")
    turning = np.zeros(times.size, dtype=bool)
    for j in range(1, times.size):
        window = direction[first[j] : j]
        if window.size:
            turning[j] = max(direction[j] - window.min(), window.max() - direction[j]) > ABRUPT_ANGLE
    return int(np.count_nonzero(turning[1:] & ~turning[:-1]))


def trajectory_smoothness(
    t: np.ndarray,
    poses: np.ndarray,
    segment_starts: Sequence[float],
    targets: np.ndarray,
    *,
    window: int = 5,
) -> Smoothness:
    """Smoothness of `poses` (N, 3: x, y, yaw) at increasing times `t` (N,), sent to `targets` (K, 2).

    `segment_starts[k]` is when target k appeared; the robot's position then is interpolated
    (clamped to the first / last sample). Direction changes are summed between consecutive
    moving samples, also across a stop. The smoothing window shrinks (odd sizes) so that at least
    four smoothed samples remain; with fewer than 4 samples rms_jerk is nan. path_ratio is nan for
    a zero straight-line distance, heading_change_per_m for a zero path length. An abrupt turn
    counts once however far it turns; abrupt turns less than 0.5 s apart merge into one.
    """
    t = np.asarray(t, dtype=float)
    poses = np.asarray(poses, dtype=float)
    starts = np.asarray(segment_starts, dtype=float).reshape(-1)
    goals = np.asarray(targets, dtype=float)
    goals = goals if goals.size else np.zeros((0, 2))
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array, got shape {t.shape}")
    if poses.shape != (t.size, 3):
        raise ValueError(f"poses must have shape ({t.size}, 3) to match t, got {poses.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(poses))):
        raise ValueError("t and poses must be finite")
    if np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing")
    if goals.ndim != 2 or goals.shape[1] != 2 or goals.shape[0] != starts.size:
        raise ValueError(
            f"targets must have shape ({starts.size}, 2), one per segment start, got {np.shape(targets)}"
        )
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be a positive odd number, got {window}")

    xy = poses[:, :2]
    path = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
    start_xy = np.column_stack([np.interp(starts, t, xy[:, 0]), np.interp(starts, t, xy[:, 1])])
    straight = float(np.linalg.norm(goals - start_xy, axis=1).sum())
    yaw_change = float(np.abs(np.diff(np.unwrap(poses[:, 2]))).sum())

    limit = t.size - 3  # the widest window that leaves 4 smoothed samples (enough for one jerk value)
    window = max(1, min(window, limit if limit % 2 else limit - 1))
    ts, ps = _moving_average(t, window), _moving_average(xy, window)
    tv, v = _derivative(ts, ps)
    moving = np.linalg.norm(v, axis=1) > MIN_SPEED
    direction = np.unwrap(np.arctan2(v[moving, 1], v[moving, 0]))
    heading = float(np.abs(np.diff(direction)).sum())
    if ts.size >= 4:
        ta, a = _derivative(tv, v)
        jerk = _derivative(ta, a)[1]
        rms_jerk = float(np.sqrt(np.mean(np.sum(jerk**2, axis=1))))
    else:
        rms_jerk = float("nan")

    return Smoothness(
        path_length_m=path,
        straight_line_m=straight,
        path_ratio=path / straight if straight > 0 else float("nan"),
        heading_change_rad=heading,
        heading_change_per_m=heading / path if path > 0 else float("nan"),
        yaw_change_rad=yaw_change,
        rms_jerk=rms_jerk,
        abrupt_turns=_abrupt_turns(tv[moving], direction),
    )


def mean_smoothness(items: Sequence[Smoothness]) -> dict[str, float]:
    """Field-wise mean for tables; nan entries are skipped (a field with no defined value is nan)."""
    if not items:
        raise ValueError("mean_smoothness of no trajectories")
    means = {}
    for f in fields(Smoothness):
        values = np.array([getattr(item, f.name) for item in items], dtype=float)
        defined = values[~np.isnan(values)]
        means[f.name] = float(defined.mean()) if defined.size else float("nan")
    return means
