"""Path ratio, heading change per metre, yaw change and RMS jerk of synthetic trajectories
(omniq.logs.measures.path_measures)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omniq.logs.measures import PathMeasures, path_measures

DT = 0.032  # the simulator's logging interval
SPEED = 0.5  # m/s


def _along(points: list[tuple[float, float]], speed: float = SPEED) -> tuple[np.ndarray, np.ndarray]:
    """Times and poses (yaw 0) moving at constant speed along a polyline through `points`."""
    corners = np.asarray(points, dtype=float)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(corners, axis=0), axis=1))])
    t = np.arange(0.0, arc[-1] / speed + 1e-9, DT)
    s = speed * t
    x, y = np.interp(s, arc, corners[:, 0]), np.interp(s, arc, corners[:, 1])
    return t, np.column_stack([x, y, np.zeros_like(t)])


def _quarter_arc(radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """From (0, 0) heading +y to (r, r) heading +x, clockwise about (r, 0) at constant speed."""
    t = np.arange(0.0, (np.pi / 2 * radius) / SPEED + 1e-9, DT)
    phi = np.pi - SPEED * t / radius
    return t, np.column_stack([radius + radius * np.cos(phi), radius * np.sin(phi), np.zeros_like(t)])


def _wrapped(angle: np.ndarray) -> np.ndarray:
    """Angles as a logger reports them, in (-pi, pi]."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def _measures(t: np.ndarray, poses: np.ndarray, target: tuple[float, float]) -> PathMeasures:
    return path_measures(t, poses, target_appeared_s=[t[0]], targets=np.array([target]))


def test_straight_line_at_constant_speed() -> None:
    t, poses = _along([(0.0, 0.0), (2.0, 0.0)])
    m = _measures(t, poses, (2.0, 0.0))
    assert m.path_length_m == pytest.approx(2.0, abs=DT * SPEED)
    assert m.straight_line_m == pytest.approx(2.0)
    assert m.path_ratio == pytest.approx(1.0, abs=0.01)
    assert m.heading_change_rad_per_m == pytest.approx(0.0, abs=1e-9)
    assert m.yaw_change_rad == 0.0
    assert m.rms_jerk == pytest.approx(0.0, abs=1e-6)


def test_l_shaped_path_has_the_ratio_of_its_legs_to_the_diagonal() -> None:
    # Facing +x: 1 m to the left (+y), then 1 m forward (+x). The target at the far corner is
    # sqrt(2) away in a straight line, the path is 2 m: path_ratio = 2 / sqrt(2) = sqrt(2).
    t, poses = _along([(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)])
    m = _measures(t, poses, (1.0, 1.0))
    assert m.straight_line_m == pytest.approx(np.sqrt(2.0))
    assert m.path_ratio == pytest.approx(np.sqrt(2.0), abs=0.02)
    assert m.heading_change_rad_per_m == pytest.approx(np.pi / 2 / m.path_length_m, abs=1e-6)
    assert m.corners == 1


def test_straight_line_is_measured_per_target_from_where_the_robot_was() -> None:
    # The same L with a target at each corner, the second appearing when the first is reached.
    t, poses = _along([(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)])
    m = path_measures(
        t, poses, target_appeared_s=[0.0, 1.0 / SPEED], targets=np.array([[0.0, 1.0], [1.0, 1.0]])
    )
    assert m.straight_line_m == pytest.approx(2.0, abs=0.01)  # the samples cut the corner by < 1 cm
    assert m.path_ratio == pytest.approx(1.0, abs=0.01)


def test_quarter_arc_turns_as_much_as_the_l_but_smoothly() -> None:
    t, poses = _quarter_arc()
    arc = _measures(t, poses, (1.0, 1.0))
    corner = _measures(*_along([(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)]), (1.0, 1.0))
    assert arc.path_ratio == pytest.approx((np.pi / 2) / np.sqrt(2.0), abs=0.02)
    assert arc.corners == 0 and corner.corners == 1
    assert arc.rms_jerk == pytest.approx(SPEED**3 / 1.0**2, rel=0.05)  # |jerk| = v^3 / r^2 on a circle
    assert arc.rms_jerk < 0.1 * corner.rms_jerk


def test_rotation_in_place_changes_yaw_only() -> None:
    t = np.arange(0.0, 2.0, DT)
    yaw = np.pi * t / t[-1]
    poses = np.column_stack([np.zeros_like(t), np.zeros_like(t), _wrapped(yaw)])
    m = _measures(t, poses, (0.0, 0.0))
    assert m.yaw_change_rad == pytest.approx(np.pi)
    assert m.path_length_m == 0.0
    assert m.path_ratio is None and m.heading_change_rad_per_m is None  # nothing to divide by
    assert m.rms_jerk == 0.0
    assert m.turn_in_place_s == pytest.approx(t[-1])


def test_yaw_is_unwrapped_across_pi() -> None:
    t = np.arange(0.0, 2.0, DT)
    yaw = 3.0 + 0.4 * t / t[-1]  # crosses +pi, so the logged angle jumps to about -pi
    poses = np.column_stack([np.zeros_like(t), np.zeros_like(t), _wrapped(yaw)])
    assert _measures(t, poses, (0.0, 0.0)).yaw_change_rad == pytest.approx(0.4)


def test_too_few_samples_leave_jerk_undefined() -> None:
    t, poses = (a[:3] for a in _along([(0.0, 0.0), (0.1, 0.0)]))
    assert _measures(t, poses, (0.1, 0.0)).rms_jerk is None
    single = _measures(t[:1], poses[:1], (0.1, 0.0))
    assert single.path_length_m == 0.0 and single.rms_jerk is None
    assert single.path_ratio == 0.0  # defined: it never left, 0.1 m short of its target


def test_short_trajectories_shrink_the_smoothing_window() -> None:
    t, poses = _along([(0.0, 0.0), (1.0, 0.0)])
    for n in (4, 5, 6, 7):  # window 1, 1, 3, 3: always at least one jerk value
        assert _measures(t[:n], poses[:n], (1.0, 0.0)).rms_jerk == pytest.approx(0.0, abs=1e-6)


def test_without_targets_there_is_no_path_ratio() -> None:
    t, poses = _along([(0.0, 0.0), (1.0, 0.0)])
    m = path_measures(t, poses)
    assert m.straight_line_m is None and m.path_ratio is None and m.forced_corners is None
    assert m.rms_jerk == pytest.approx(0.0, abs=1e-6)


def test_one_target_per_appearance() -> None:
    t, poses = _along([(0.0, 0.0), (1.0, 0.0)])
    with pytest.raises(ValueError, match="one target per appearance"):
        path_measures(t, poses, target_appeared_s=[0.0, 1.0], targets=np.array([[1.0, 0.0]]))


def test_measures_read_back_from_their_json_form() -> None:
    t, poses = _along([(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)])
    m = _measures(t, poses, (1.0, 1.0))
    again = PathMeasures.from_dict(m.as_dict())
    assert m.corners == 1 and again.corner_times_s == (round(m.corner_times_s[0], 3),)  # to the ms
    assert replace(again, corner_times_s=m.corner_times_s) == m
    bare = path_measures(t, poses)
    back = PathMeasures.from_dict(bare.as_dict())  # forced/mid-leg left out, read back as None
    assert back.forced_corners is None and replace(back, corner_times_s=bare.corner_times_s) == bare
