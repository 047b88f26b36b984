"""Where the robot's MJCF comes from.

The model lives at `models/omni_robot.xml` in the repository. A non-editable install carries a
copy inside the package (`omniq/models/`, put there by the build: see setup.py); an editable
install reads the repository's file. `$OMNIQ_MODEL` or an explicit path overrides both.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from omniq.errors import OmniqError

MODEL_FILE = "omni_robot.xml"
_REPOSITORY_MODEL = Path(__file__).resolve().parents[3] / "models" / MODEL_FILE


def default_model() -> Path:
    """The shipped robot model: the package's copy, else the repository checkout's."""
    packaged = Path(str(resources.files("omniq").joinpath("models", MODEL_FILE)))
    return packaged if packaged.is_file() else _REPOSITORY_MODEL


def model_path(path: str | os.PathLike[str] | None = None) -> Path:
    """The robot model to load: `path`, else $OMNIQ_MODEL, else `default_model()`."""
    chosen = Path(path or os.environ.get("OMNIQ_MODEL") or default_model())
    if not chosen.is_file():
        raise OmniqError(f"model file not found: {chosen}")
    return chosen
