"""Shared fixtures: one loaded robot per test session (loading builds the IK with mink)."""

import signal

import pytest

from omniq.sim.physics import OmniPhysics


@pytest.fixture(scope="session")
def physics() -> OmniPhysics:
    return OmniPhysics.load()


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The slow tests first (stable otherwise): with the suite spread over workers file by file
    (pyproject's `-n auto --dist loadfile`), the long files start early and the workers end together."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


def pytest_configure(config: pytest.Config) -> None:
    """Ctrl-C reaches the commands the tests start, even when pytest itself was started with SIGINT
    ignored (a shell without job control does that to `cmd &`, and an ignored signal stays ignored
    in every child): the tests that interrupt a command would otherwise see it run to the end."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
