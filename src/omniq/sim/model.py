"""Where the robot's MJCF comes from.

The model lives at `models/omni_robot.xml` in the repository. A non-editable install carries a
copy inside the package (`omniq/models/`, put there by the build: see setup.py); an editable
install reads the repository's file. `$OMNIQ_MODEL` or an explicit path overrides both.
"""

from __future__ import annotations

import os
import stat
from importlib import resources
from pathlib import Path
from xml.etree import ElementTree

from omniq.errors import OmniqError
from omniq.inputs import read_bytes

MODEL_FILE = "omni_robot.xml"
_REPOSITORY_MODEL = Path(__file__).resolve().parents[3] / "models" / MODEL_FILE


def default_model() -> Path:
    """The shipped robot model: the package's copy, else the repository checkout's."""
    packaged = Path(str(resources.files("omniq").joinpath("models", MODEL_FILE)))
    return packaged if packaged.is_file() else _REPOSITORY_MODEL


def model_path(path: str | os.PathLike[str] | None = None) -> Path:
    """The robot model to load: `path`, else $OMNIQ_MODEL, else `default_model()`; OmniqError naming
    what the path is where it is no usable MJCF file: missing, a folder, a pipe or a device, empty,
    or a model of more bodies than `MAX_BODIES` (counted in the text, before MuJoCo compiles it)."""
    chosen = Path(path or os.environ.get("OMNIQ_MODEL") or default_model())
    try:
        mode = os.stat(chosen).st_mode
    except (FileNotFoundError, NotADirectoryError):
        raise OmniqError(f"model file not found: {chosen}") from None
    except OSError as exc:
        raise OmniqError(f"cannot read model {chosen}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(mode):
        raise OmniqError(f"model {chosen} is a folder, not an MJCF file; give the .xml file in it")
    if not stat.S_ISREG(mode):
        raise OmniqError(f"model {chosen} is not a regular file (a device or a pipe); give an MJCF .xml file")
    seen = os.stat(chosen)
    key = (str(chosen), seen.st_ino, seen.st_mtime_ns, seen.st_size)
    if key not in _CHECKED:  # a sweep's jobs ask for the same file thousands of times
        _check_text(chosen, read_bytes(chosen, "model"))
        _CHECKED.add(key)
    return chosen


# 15 times the shipped robot's 65 bodies; MuJoCo compiles 1,000 rollers in about 5 s, not 20,000 in 2 min
MAX_BODIES = 1000
_CHECKED: set[tuple[str, int, int, int]] = set()  # files (path, inode, time, size) whose text passed


def _check_text(chosen: Path, text: bytes) -> None:
    if not text.strip():
        raise OmniqError(f"model file {chosen} is empty; give an MJCF .xml file")
    bodies = count_bodies(text)
    if bodies > MAX_BODIES:
        raise OmniqError(
            f"model {chosen} has {bodies:,} bodies, more than {MAX_BODIES:,}; MuJoCo would take minutes to compile it"
        )


def count_bodies(text: bytes) -> int:
    """The bodies the MJCF `text` declares, each `<replicate count="N">` multiplying those inside it;
    0 for text that is not XML (MuJoCo's compiler says what is wrong with it)."""
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError:
        return 0

    def count(element: ElementTree.Element, factor: int) -> int:
        if element.tag == "replicate":
            try:
                factor *= max(1, int(element.get("count", "1")))
            except ValueError:
                pass  # MuJoCo refuses it
        own = factor if element.tag == "body" else 0
        return own + sum(count(child, factor) for child in element)

    return count(root, 1)
