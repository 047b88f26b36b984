"""Shared fixtures: one loaded robot per test session (loading builds the IK with mink)."""

import pytest

from omniq.sim.physics import OmniPhysics


@pytest.fixture(scope="session")
def physics() -> OmniPhysics:
    return OmniPhysics.load()
