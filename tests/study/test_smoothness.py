"""Smoothness of synthetic trajectories (omniq.study.smoothness)."""

from __future__ import annotations

import numpy as np
import pytest

from omniq.study.smoothness import Smoothness, mean_smoothness, trajectory_smoothness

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


def _smoothness(t: np.ndarray, poses: np.ndarray, target: tuple[float, float]) -> Smoothness:
    return trajectory_smoothness(t, poses, [t[0]], np.array([target]))


def test_straight_line_at_constant_speed() -> None:
    t, poses = _along([(0.0, 0.0), (2.0, 0.0)])
    s = _smoothness(t, poses, (2.0, 0.0))
    assert s.path_length_m == pytest.approx(2.0, abs=DT * SPEED)
    assert s.path_ratio == pytest.approx(1.0, abs=0.01)
    assert s.heading_change_rad == pytest.approx(0.0, abs=1e-9)
    assert s.yaw_change_rad == 0.0
    assert s.rms_jerk == pytest.approx(0.0, abs=1e-6)
    assert s.abrupt_turns == 0


def test_l_shaped_path_left_then_forward() -> None:
    # Facing +x: 1 m to the left (+y), then 1 m forward (+x). The target at the far corner is
    # sqrt(2) away in a straight line, the path is 2 m: path_ratio = 2 / sqrt(2) = sqrt(2).
    t, poses = _along([(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)])
    s = _smoothness(t, poses, (1.0, 1.0))
    assert s.straight_line_m == pytest.approx(np.sqrt(2.0))
    assert s.path_ratio == pytest.approx(np.sqrt(2.0), abs=0.02)
    assert s.heading_change_rad == pytest.approx(np.pi / 2, abs=1e-6)
    assert s.heading_change_per_m == pytest.approx(s.heading_change_rad / s.path_length_m)
    assert s.abrupt_turns == 1


def test_straight_line_is_measured_per_target_from_where_the_robot_was() -> None:
    # The same L with a target at each corner, the second appearing when the first is reached.
    t, poses = _along([(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)])
    s = trajectory_smoothness(t, poses, [0.0, 1.0 / SPEED], np.array([[0.0, 1.0], [1.0, 1.0]]))
    assert s.straight_line_m == pytest.approx(2.0, abs=0.01)  # the samples cut the corner by < 1 cm
    assert s.path_ratio == pytest.approx(1.0, abs=0.01)


def test_quarter_arc_turns_as_much_as_the_l_but_smoothly() -> None:
    t, poses = _quarter_arc()
    arc = _smoothness(t, poses, (1.0, 1.0))
    corner = _smoothness(*_along([(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)]), (1.0, 1.0))
    assert arc.path_ratio == pytest.approx((np.pi / 2) / np.sqrt(2.0), abs=0.02)
    # The direction is seen on the smoothed path: N - 4 averaged positions give N - 5 velocities,
    # N - 6 intervals apart, and the (shrunk, same-phase) circle turns at v / r = 0.5 rad/s.
    assert arc.heading_change_rad == pytest.approx(SPEED * (t.size - 6) * DT)
    assert arc.heading_change_rad == pytest.approx(np.pi / 2, abs=0.1)
    assert arc.abrupt_turns == 0
    assert arc.rms_jerk == pytest.approx(SPEED**3 / 1.0**2, rel=0.05)  # |jerk| = v^3 / r^2 on a circle
    assert arc.rms_jerk < 0.1 * corner.rms_jerk


def test_zigzag_has_one_abrupt_turn_per_corner() -> None:
    t, poses = _along([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (2.0, 1.0), (2.0, 0.0)])
    s = _smoothness(t, poses, (2.0, 0.0))
    assert s.abrupt_turns == 3
    assert s.heading_change_rad == pytest.approx(3 * np.pi / 2, abs=1e-6)


def test_rotation_in_place_changes_yaw_only() -> None:
    t = np.arange(0.0, 2.0, DT)
    yaw = np.pi * t / t[-1]
    poses = np.column_stack([np.zeros_like(t), np.zeros_like(t), _wrapped(yaw)])
    s = _smoothness(t, poses, (0.0, 0.0))
    assert s.yaw_change_rad == pytest.approx(np.pi)
    assert s.path_length_m == 0.0
    assert s.heading_change_rad == 0.0 and s.abrupt_turns == 0
    assert np.isnan(s.path_ratio) and np.isnan(s.heading_change_per_m)  # nothing to divide by
    assert s.rms_jerk == 0.0


def test_yaw_is_unwrapped_across_pi() -> None:
    t = np.arange(0.0, 2.0, DT)
    yaw = 3.0 + 0.4 * t / t[-1]  # crosses +pi, so the logged angle jumps to about -pi
    poses = np.column_stack([np.zeros_like(t), np.zeros_like(t), _wrapped(yaw)])
    assert _smoothness(t, poses, (0.0, 0.0)).yaw_change_rad == pytest.approx(0.4)


def test_jitter_at_rest_counts_no_heading_change() -> None:
    t = np.arange(0.0, 3.0, DT)
    noise = np.random.default_rng(0).normal(0.0, 0.0005, size=(t.size, 2))
    poses = np.column_stack([1.0 + noise, np.zeros_like(t)])
    s = _smoothness(t, poses, (2.0, 0.0))
    assert s.heading_change_rad == 0.0
    assert s.abrupt_turns == 0


def test_too_few_samples_leave_jerk_undefined() -> None:
    t, poses = (a[:3] for a in _along([(0.0, 0.0), (0.1, 0.0)]))
    s = _smoothness(t, poses, (0.1, 0.0))
    assert np.isnan(s.rms_jerk)
    assert s.path_length_m == pytest.approx(2 * DT * SPEED)
    single = _smoothness(t[:1], poses[:1], (0.1, 0.0))
    assert single.path_length_m == 0.0 and single.heading_change_rad == 0.0 and np.isnan(single.rms_jerk)


def test_short_trajectories_shrink_the_smoothing_window() -> None:
    t, poses = _along([(0.0, 0.0), (1.0, 0.0)])
    for n in (4, 5, 6, 7):  # window 1, 1, 3, 3: always at least one jerk value
        assert _smoothness(t[:n], poses[:n], (1.0, 0.0)).rms_jerk == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize(
    ("t", "poses", "starts", "targets"),
    [
        (np.array([]), np.zeros((0, 3)), [0.0], [[1.0, 0.0]]),
        (np.arange(3.0), np.zeros((3, 2)), [0.0], [[1.0, 0.0]]),
        (np.array([0.0, 1.0, 1.0]), np.zeros((3, 3)), [0.0], [[1.0, 0.0]]),
        (np.arange(3.0), np.full((3, 3), np.nan), [0.0], [[1.0, 0.0]]),
        (np.arange(3.0), np.zeros((3, 3)), [0.0, 1.0], [[1.0, 0.0]]),
        (np.arange(3.0), np.zeros((3, 3)), [0.0], [[1.0, 0.0, 0.0]]),
    ],
    ids=["empty", "poses without yaw", "time not increasing", "nan poses", "starts vs targets", "3-D target"],
)
def test_bad_inputs_are_rejected(t, poses, starts, targets) -> None:
    with pytest.raises(ValueError):
        trajectory_smoothness(t, poses, starts, np.array(targets))


def test_mean_smoothness_is_field_wise_and_skips_undefined_values() -> None:
    line = _smoothness(*_along([(0.0, 0.0), (2.0, 0.0)]), (2.0, 0.0))
    corner = _smoothness(*_along([(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)]), (1.0, 1.0))
    spin = Smoothness(0.0, 0.0, float("nan"), 0.0, float("nan"), np.pi, 0.0, 0)
    means = mean_smoothness([line, corner, spin])
    assert set(means) == set(Smoothness.__dataclass_fields__)
    assert means["abrupt_turns"] == pytest.approx(1 / 3)
    assert means["path_ratio"] == pytest.approx((line.path_ratio + corner.path_ratio) / 2)
    assert means["yaw_change_rad"] == pytest.approx(np.pi / 3)
    with pytest.raises(ValueError):
        mean_smoothness([])
