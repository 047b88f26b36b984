"""Shared fixtures: one loaded robot per test session (loading builds the IK with mink)."""

import pytest

from omniq.sim.physics import OmniPhysics


@pytest.fixture(scope="session")
def physics() -> OmniPhysics:
    return OmniPhysics.load()


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The slow tests first (stable otherwise): with the suite spread over workers file by file
    (pyproject's `-n auto --dist loadfile`), the long files start early and the workers end together."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
