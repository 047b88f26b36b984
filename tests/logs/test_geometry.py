"""Geometric smoothness (omniq.logs.geometry), on paths with known answers: a circle of radius r has
curvature 1/r, a line none; a sharp turn counts more than a gradual one through the same angle; the
turn right after a target appears is not mid-leg."""

from __future__ import annotations

import numpy as np
import pytest

from omniq.logs.measures import path_measures

SPEED = 0.5  # m/s


def _timed(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)]) / SPEED, xy


def geometry_measures(t: np.ndarray, xy: np.ndarray, appeared_s: list[float] | None = None) -> dict:
    """The geometric measures of a path, as `path_measures` gives them."""
    measured = path_measures(t, np.column_stack([xy, np.zeros(len(t))]), target_appeared_s=appeared_s)
    return {key: getattr(measured, key) for key in ("curvature_per_m", "midleg_heading_change_per_m")}


def _circle(radius: float, turns: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    angle = np.linspace(0, 2 * np.pi * turns, int(4000 * turns * radius) + 2)
    return _timed(np.column_stack([radius * np.cos(angle), radius * np.sin(angle)]))


def _turn(arc_m: float, total: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Straight, a 90 degree left turn over `arc_m` of path, straight again: `total` m in all."""
    ds = 0.002
    n = int(total / ds)
    heading = np.clip((np.arange(n) * ds - (total - arc_m) / 2) / arc_m, 0, 1) * np.pi / 2
    xy = np.cumsum(np.column_stack([np.cos(heading), np.sin(heading)]) * ds, axis=0)
    return _timed(xy)


@pytest.mark.parametrize("radius", [0.5, 1.0, 2.0])
def test_a_circle_of_radius_r_has_curvature_one_over_r(radius: float) -> None:
    t, xy = _circle(radius)
    assert geometry_measures(t, xy)["curvature_per_m"] == pytest.approx(1 / radius, rel=0.03)


def test_a_straight_line_has_none_and_a_sharp_turn_more_than_a_gradual_one() -> None:
    t = np.linspace(0, 4, 400)
    line = np.column_stack([t * SPEED, 0.2 * t * SPEED])
    assert geometry_measures(t, line)["curvature_per_m"] == pytest.approx(0.0, abs=1e-9)
    sharp, gradual = geometry_measures(*_turn(0.1)), geometry_measures(*_turn(1.0))
    assert sharp["curvature_per_m"] > 2.5 * gradual["curvature_per_m"]  # sqrt(10) for the ideal turns
    # the heading change per metre cannot tell them apart: both turn 90 degrees in 3 m
    heading = [
        path_measures(t, np.column_stack([xy, 0 * t])).heading_change_rad_per_m
        for t, xy in (_turn(0.1), _turn(1.0))
    ]
    assert heading[0] == pytest.approx(heading[1], rel=0.05)


def test_the_turn_after_a_target_appears_is_not_mid_leg() -> None:
    t, xy = _turn(0.5, total=4.0)  # the turn is at 1.75-2.25 m (2.35 m for the 10 cm chord): 3.5-4.7 s
    early = geometry_measures(t, xy, appeared_s=[2.8])  # turn within 2 s of the appearance
    late = geometry_measures(t, xy, appeared_s=[0.0])  # turn long after it
    assert early["midleg_heading_change_per_m"] == pytest.approx(0.0, abs=1e-6)
    assert late["midleg_heading_change_per_m"] > 0.3  # 90 degrees over the 3 m mid-leg
    assert geometry_measures(t, xy)["midleg_heading_change_per_m"] is None


def test_path_measures_carry_them() -> None:
    t, xy = _circle(1.0)
    poses = np.column_stack([xy, np.zeros(len(t))])
    measured = path_measures(t, poses, target_appeared_s=[0.0])
    assert measured.curvature_per_m == pytest.approx(1.0, rel=0.03)
    assert measured.midleg_heading_change_per_m == pytest.approx(1.0, rel=0.05)  # a circle turns 1/r a metre
    assert type(measured).from_dict(measured.as_dict()) == measured
