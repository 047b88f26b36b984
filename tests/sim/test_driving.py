"""Physics, not formulas: the robot moves as commanded through real roller-floor contact."""

import numpy as np
import pytest

from omniq.sim.driving import drive
from omniq.sim.physics import OmniPhysics

SPEED = 0.5  # m/s
CASES = {
    "forward": (np.array([SPEED, 0.0, 0.0]), 2.0),
    "sideways": (np.array([0.0, SPEED, 0.0]), 2.0),
    "diagonal": (np.array([SPEED, SPEED, 0.0]) / np.sqrt(2.0), 2.0),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_one_metre_translation(physics: OmniPhysics, name: str) -> None:
    twist, seconds = CASES[name]
    result = drive(physics, twist, seconds)
    commanded = result.commanded_displacement[:2]
    assert np.linalg.norm(commanded) == pytest.approx(1.0, abs=1e-3)  # ramp up + hold + ramp down
    unit = commanded / np.linalg.norm(commanded)
    moved = result.displacement[:2]
    along = moved @ unit
    lateral = moved @ np.array([-unit[1], unit[0]])
    assert along == pytest.approx(1.0, rel=0.02)
    assert abs(lateral) < 0.01
    assert abs(np.degrees(result.displacement[2])) < 1.0
    assert result.max_tilt_deg < 1.0
    np.testing.assert_allclose(result.measured[:2], twist[:2], atol=0.02 * SPEED)


def test_quarter_pi_rotation(physics: OmniPhysics) -> None:
    result = drive(physics, np.array([0.0, 0.0, np.pi / 4]), 1.0)
    assert result.commanded_displacement[2] == pytest.approx(np.pi / 4, abs=1e-3)
    assert result.displacement[2] == pytest.approx(np.pi / 4, rel=0.02)
    assert np.linalg.norm(result.displacement[:2]) < 0.01
    assert result.max_tilt_deg < 1.0


def test_twist_above_the_wheel_limit_keeps_its_direction(physics: OmniPhysics) -> None:
    asked = np.array([1.5, 1.5, 0.0])  # m/s: needs about 50 rad/s at a wheel, the limit is 25
    result = drive(physics, asked, 4.0)
    assert np.max(np.abs(physics.ik.wheel_speeds(result.commanded))) == pytest.approx(25.0)
    np.testing.assert_allclose(
        result.commanded / np.linalg.norm(result.commanded), asked / np.linalg.norm(asked), atol=1e-12
    )
    # the robot really moves along the asked direction, at the scaled speed (not the asked one)
    measured = np.degrees(np.arctan2(result.measured[1], result.measured[0]))
    assert measured == pytest.approx(45.0, abs=2.0)
    # at the wheel limit the servos fall short (no headroom left to fight roller drag): measured
    # 0.941 of 1.022 m/s with the shipped PGS solver, 0.987 with Newton (models/README.md)
    assert np.linalg.norm(result.measured[:2]) == pytest.approx(
        np.linalg.norm(result.commanded[:2]), rel=0.10
    )
    assert result.max_tilt_deg < 1.0
