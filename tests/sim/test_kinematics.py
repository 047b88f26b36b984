"""The IK layer against the closed-form kiwi formula, and its limits."""

import numpy as np
import pytest

from omniq.errors import OmniqError
from omniq.sim.kinematics import TwistRamp, WheelIK, saturate_rows, wheel_geometry
from omniq.sim.physics import OmniPhysics

# The oracle: the textbook kiwi-drive formula with the layout written in models/README.md,
# typed here independently of the model: wheels at 90/210/330 deg, 0.13 m from the centre.
ANGLES = np.radians([90.0, 210.0, 330.0])
CENTRE_DISTANCE = 0.13


def closed_form(twist: np.ndarray, radius: float) -> np.ndarray:
    vx, vy, wz = twist
    return (-np.sin(ANGLES) * vx + np.cos(ANGLES) * vy + CENTRE_DISTANCE * wz) / radius


def test_geometry_comes_from_the_model(physics: OmniPhysics) -> None:
    g = physics.ik.geometry
    expected = CENTRE_DISTANCE * np.column_stack([np.cos(ANGLES), np.sin(ANGLES), np.zeros(3)])
    np.testing.assert_allclose(g.positions, expected, atol=1e-6)
    # hinge axes point from each wheel towards the chassis centre
    np.testing.assert_allclose(g.axles, -expected / CENTRE_DISTANCE, atol=1e-6)
    np.testing.assert_allclose(g.speed_limits, 25.0)


def test_mink_solve_and_matrix_match_closed_form(physics: OmniPhysics) -> None:
    radius = physics.ik.geometry.radii[0]
    rng = np.random.default_rng(7)
    for twist in rng.uniform(-1.0, 1.0, size=(25, 3)):
        expected = closed_form(twist, radius)
        np.testing.assert_allclose(physics.ik.solve(twist), expected, atol=1e-4)
        np.testing.assert_allclose(physics.ik.wheel_speeds(twist), expected, atol=1e-4)


def test_rolling_radius_falls_back_to_geometry_without_calibration(tmp_path) -> None:
    from omniq.sim.physics import model_path

    xml = model_path().read_text()
    start, end = xml.index("<custom>"), xml.index("</custom>") + len("</custom>")
    stripped = tmp_path / "robot.xml"
    stripped.write_text(xml[:start] + xml[end:])
    import mujoco

    geometry = wheel_geometry(mujoco.MjModel.from_xml_path(str(stripped)))
    np.testing.assert_allclose(geometry.radii, 0.04, atol=1e-9)  # 0.03 m to roller centre + 0.01


def test_saturation_keeps_direction_and_respects_limits(physics: OmniPhysics) -> None:
    ik = physics.ik
    twist = np.array([2.0, -1.5, 3.0])
    scaled = ik.saturate(twist)
    assert np.max(np.abs(ik.wheel_speeds(scaled))) == pytest.approx(25.0)
    np.testing.assert_allclose(np.cross(scaled, twist), 0.0, atol=1e-12)
    assert scaled @ twist > 0
    small = np.array([0.1, 0.0, 0.1])
    np.testing.assert_array_equal(ik.saturate(small), small)


def test_saturating_rows_at_once_gives_each_rows_own_saturation(physics: OmniPhysics) -> None:
    ik = physics.ik
    twists = np.random.default_rng(5).uniform(-3.0, 3.0, size=(40, 3))  # many beyond the wheels' limits
    twists[:3] = [(0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.0, 0.0, -0.2)]  # at rest, and within the limits
    speeds = np.array([ik.wheel_speeds(twist) for twist in twists])
    limits = np.tile(ik.geometry.speed_limits, (len(twists), 1))
    rows = saturate_rows(twists, speeds, limits)
    expected = np.array([ik.saturate(twist) for twist in twists])
    assert np.array_equal(rows, expected)  # bit for bit
    assert np.array_equal(rows[:3], twists[:3]) and not np.array_equal(rows, twists)


def test_ramp_limits_acceleration_and_keeps_the_change_direction() -> None:
    ramp = TwistRamp(linear_accel=0.5, angular_accel=3.0)
    target = np.array([0.3, 0.4, 0.0])
    first = ramp.advance(target, 0.1)
    assert np.hypot(first[0], first[1]) == pytest.approx(0.05)
    np.testing.assert_allclose(first / np.linalg.norm(first), target / np.linalg.norm(target))
    for _ in range(20):
        ramp.advance(target, 0.1)
    assert ramp.settled(target)
    spin = TwistRamp(0.5, 3.0)
    assert spin.advance(np.array([0.0, 0.0, 1.0]), 0.1)[2] == pytest.approx(0.3)
    with pytest.raises(OmniqError):
        TwistRamp(0.0, 1.0)


def test_model_without_wheels_is_refused(tmp_path) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text(
        '<mujoco><worldbody><body name="base"><freejoint/><geom size=".1"/></body></worldbody></mujoco>'
    )
    import mujoco

    with pytest.raises(OmniqError, match="wheel actuator"):
        WheelIK(mujoco.MjModel.from_xml_path(str(bad)))


def test_ramp_steps_are_those_of_the_array_arithmetic() -> None:
    """The ramp computes in Python floats: the very values numpy's 3-vector arithmetic gives."""
    rng = np.random.default_rng(1)
    ramp, reference = TwistRamp(0.5, 3.0), np.zeros(3)
    for _ in range(2000):
        target = rng.choice([-0.5, 0.0, 0.25, 0.5], 3) * rng.choice([1.0, np.pi / 2, 1 / 3])
        for dt in rng.choice([0.004, 0.008, 0.012, 0.016], rng.integers(1, 40)):
            change = target - reference
            linear, angular = float(np.hypot(change[0], change[1])), abs(float(change[2]))
            scale = min([1.0, *(a * dt / v for a, v in ((0.5, linear), (3.0, angular)) if v > a * dt)])
            reference = reference + scale * change
            np.testing.assert_array_equal(ramp.advance(target, dt), reference)
            assert ramp.settled(target) == bool(np.array_equal(reference, target))
