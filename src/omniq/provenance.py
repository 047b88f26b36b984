"""Provenance: which code and which package versions produced a result."""

from __future__ import annotations

import platform
import subprocess
from functools import lru_cache
from importlib import metadata
from pathlib import Path

PACKAGES = ("omniq", "mujoco", "dm-control", "mink", "numpy", "mcap")


@lru_cache(maxsize=1)
def git_revision() -> str:
    """The HEAD commit of the checkout omniq runs from, or 'unknown' outside a git checkout."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


@lru_cache(maxsize=1)
def versions() -> dict[str, str]:
    """Installed versions of omniq and the packages its results depend on, and Python's."""
    found = {}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    found["python"] = platform.python_version()
    return found


def provenance() -> dict[str, object]:
    """The provenance record stored in policy files and logs: package versions and git revision."""
    return {"versions": dict(versions()), "git_revision": git_revision()}
