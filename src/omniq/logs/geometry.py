"""Geometric smoothness of a path, whatever the commands were (issue 36): how sharply it bends, and how
much it turns mid-leg.

Both read the path as `omniq.logs.measures` does (which computes them for every `PathMeasures`) (vertices 1 cm apart, resampled every 2 cm, the
direction of travel along a 10 cm chord), so speed and standing still do not matter:

- **Curvature per metre** (`curvature_per_m`, 1/m): the RMS curvature over the path's length,
  sqrt(integral of kappa^2 ds / L), with kappa = d(direction)/ds between consecutive points. A circle
  of radius r gives 1/r; a straight line 0. Unlike the heading change per metre (the mean |kappa|,
  which a sharp and a gradual turn through the same angle share), it grows as a turn of a given angle
  gets sharper: the same 90 degrees over a tenth of the path count about sqrt(10) times as much.
- **Mid-leg heading change per metre** (`midleg_heading_change_per_m`, rad/m): the heading change
  per metre over the path driven more than `FORCED_WITHIN` (2 s) of moving time after the latest
  target appeared, i.e. leaving out the turn towards a new target that every controller, the oracle
  included, must make. None where no path was driven mid-leg.

A study compares them against the oracle on the same sets as the floor (`omniq.study.analysis`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def curvature_per_m(s: np.ndarray, heading: np.ndarray) -> float | None:
    """RMS curvature (1/m) of the directions `heading` at arc lengths `s`; None for under 2 points or
    no length."""
    if s.size < 2 or s[-1] <= s[0]:
        return None
    ds, turn = np.diff(s), np.diff(heading)
    return float(np.sqrt(np.sum(turn * turn / ds) / (s[-1] - s[0])))


def midleg_heading_change(
    s: np.ndarray,
    times: np.ndarray,
    heading: np.ndarray,
    t: np.ndarray,
    clock: np.ndarray,
    appeared_s: Sequence[float],
    within: float,
) -> float | None:
    """Heading change per metre (rad/m) over the stretches between consecutive direction points that
    both lie mid-leg: more than `within` of moving time (`clock`, at the samples `t`) since the latest
    appearance."""
    if s.size < 2 or not len(appeared_s):
        return None
    at = np.interp(times, t, clock)
    appeared = np.asarray(sorted(appeared_s), dtype=float)
    latest = appeared[np.clip(np.searchsorted(appeared, times, side="right") - 1, 0, None)]
    mid = at - np.interp(latest, t, clock) > within
    both = mid[1:] & mid[:-1]
    length = float(np.diff(s)[both].sum())
    return float(np.abs(np.diff(heading))[both].sum()) / length if length > 0 else None


def geometry_measures(
    directions: tuple[np.ndarray, np.ndarray, np.ndarray],
    t: np.ndarray,
    clock: np.ndarray,
    appeared_s: Sequence[float] | None,
    within: float,
) -> dict[str, float | None]:
    """{"curvature_per_m", "midleg_heading_change_per_m"} of a path whose direction of travel is
    `directions` (arc length, time, heading of its defined points), sampled at `t` with moving time
    `clock` (the second None without target appearances)."""
    s, times, heading = directions
    midleg = (
        None if appeared_s is None else midleg_heading_change(s, times, heading, t, clock, appeared_s, within)
    )
    return {"curvature_per_m": curvature_per_m(s, heading), "midleg_heading_change_per_m": midleg}
