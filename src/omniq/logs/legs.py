"""Per-leg totals of a logged run: what the study's smoothness rates divide.

A leg runs from a target's appearance to its end (reached or missed). Each piece of path, heading
change, squared jerk sample and command change (`omniq.logs.measures`) belongs to the leg its time
falls in, and the legs are summed in two groups, the reached and the missed, so that one dithering
failed leg does not weigh in the rates of the reached ones. What falls outside every leg (after the
last one ended) counts in neither.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from omniq.logs.measures import _directions, _jerk, _unit_sizes, _vertices, command_steps
from omniq.logs.reader import EpisodeLog


@dataclass(frozen=True)
class LegShape:
    """Totals over a group of legs of one run (the reached ones, or the missed ones)."""

    legs: int
    length_m: float
    duration_s: float
    heading_change_rad: float
    jerk_squared_sum: float  # the sum of the squared jerk samples that fall in these legs ...
    jerk_samples: int  # ... and how many there are
    command_variation: float | None = None  # None without control steps

    def rates(self) -> dict[str, float | None]:
        """command variation per metre and per second, heading change per metre and RMS jerk (None
        where undefined: no legs, no path, no time or no control steps)."""
        variation = self.command_variation
        return {
            "command_variation_per_m": None
            if variation is None or self.length_m <= 0
            else variation / self.length_m,
            "command_variation_per_s": None
            if variation is None or self.duration_s <= 0
            else variation / self.duration_s,
            "heading_change_rad_per_m": self.heading_change_rad / self.length_m
            if self.length_m > 0
            else None,
            "rms_jerk": float(np.sqrt(self.jerk_squared_sum / self.jerk_samples))
            if self.jerk_samples
            else None,
        }

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return asdict(self)


def leg_shapes(
    log: EpisodeLog, legs: Sequence[tuple[float, float]], reached: Sequence[bool]
) -> tuple[LegShape, LegShape]:
    """The totals of `log`'s reached legs and of its missed legs (see the module docstring):
    `legs`, when each target appeared and when its leg ended (reached or missed); `reached`, whether
    each was reached. What falls outside every leg (after the last one ended) counts in neither."""
    bounds = np.asarray(legs, dtype=float).reshape(-1, 2)
    starts, ends = bounds[:, 0], bounds[:, 1]
    hit = np.asarray(reached, dtype=bool).reshape(-1)
    if starts.size == 0 or starts.size != hit.size or not len(log.frame_times):
        raise ValueError(f"need one flag per leg and a log with frames, got {starts.size} and {hit.size}")
    keep = np.concatenate([[True], np.diff(log.frame_times) > 0])
    t, xy = log.frame_times[keep], log.base_poses[keep][:, :2]

    def per_leg(times: np.ndarray, amounts: np.ndarray) -> np.ndarray:
        index = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, starts.size - 1)
        inside = times <= ends[index]
        return np.bincount(index[inside], weights=amounts[inside], minlength=starts.size)

    tv, pv = _vertices(t, xy)
    length = per_leg(tv[1:], np.linalg.norm(np.diff(pv, axis=0), axis=1))
    duration = np.maximum(ends - starts, 0.0)
    _, _, times, heading = _directions(t, xy)
    heading_change = per_leg(times[1:], np.abs(np.diff(heading)))
    jerk = _jerk(t, xy)
    jerk_sum = per_leg(*jerk) if jerk is not None else np.zeros(starts.size)
    jerk_count = per_leg(jerk[0], np.ones(jerk[0].size)) if jerk is not None else np.zeros(starts.size)
    variation = None
    if log.steps:
        speed, yaw_rate = _unit_sizes(log.metadata)
        step_times = log.step_field("time")
        variation = per_leg(step_times[1:], command_steps(log.step_field("twist_command"), speed, yaw_rate))

    def group(mask: np.ndarray) -> LegShape:
        return LegShape(
            legs=int(mask.sum()),
            length_m=float(length[mask].sum()),
            duration_s=float(duration[mask].sum()),
            heading_change_rad=float(heading_change[mask].sum()),
            jerk_squared_sum=float(jerk_sum[mask].sum()),
            jerk_samples=int(round(jerk_count[mask].sum())),
            command_variation=None if variation is None else float(variation[mask].sum()),
        )

    return group(hit), group(~hit)
