"""Which physics steps the robot: MuJoCo C (the default) or MuJoCo Warp, and on which device.

A process picks its backend once (`select`, which the command line calls from `--backend` and
`--device`); every robot loaded after that (`OmniPhysics.load`) steps on it, and so do the batches of
worlds built from them (`omniq.sim.batch.batch_rollout`). `Backend.check` refuses, in one line and
before any work, what cannot run here: a device for the C backend other than the CPU, the Warp backend
without its extra (`pip install "omniq[warp]"`), a CUDA device where Warp finds none.

Nothing here imports warp until a Warp backend is checked: omniq runs without the extra.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
from collections.abc import Iterator
from dataclasses import dataclass

from omniq.errors import ConfigError

BACKENDS = ("c", "warp")
DEVICES = ("cpu", "cuda")
WARP_INSTALL = 'pip install "omniq[warp]"'  # the extra: mujoco-warp and warp-lang


@dataclass(frozen=True)
class Backend:
    """A physics backend ("c": MuJoCo C; "warp": MuJoCo Warp, Newton, float32) and its device."""

    name: str = "c"
    device: str = "cpu"

    def check(self) -> None:
        """ConfigError (one line) unless this backend can run here, on this device."""
        if self.name not in BACKENDS:
            raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {self.name!r}")
        if self.device not in DEVICES:
            raise ConfigError(f"device must be one of {', '.join(DEVICES)}, got {self.device!r}")
        if self.name == "c":
            if self.device != "cpu":
                raise ConfigError(
                    f"--device {self.device} needs --backend warp (MuJoCo C runs on the CPU only)"
                )
            return
        if not warp_installed():
            raise ConfigError(
                "--backend warp needs the warp extra (mujoco-warp and warp-lang), which is not installed: "
                + WARP_INSTALL
            )
        if self.device == "cuda" and cuda_devices() == 0:
            raise ConfigError("--device cuda: Warp finds no CUDA GPU here (use --device cpu)")

    @property
    def is_c(self) -> bool:
        """Whether this is MuJoCo C (whose results the study's store holds)."""
        return self.name == "c"

    def describe(self) -> str:
        """E.g. "c" or "warp (cuda)", for logs and reports."""
        return "c" if self.is_c else f"{self.name} ({self.device})"

    def to_dict(self) -> dict[str, str]:
        """{"name", "device"}: what a study's job identity and records say of it."""
        return {"name": self.name, "device": self.device}


def backend_record(backend: Backend | None = None) -> dict[str, object]:
    """What a log or a policy file says of the physics `backend` (default: the selected one): nothing
    for MuJoCo C (every file before the Warp backend was one), else {"physics_backend": {name, device and
    the versions of mujoco-warp and warp-lang}}."""
    backend = backend or selected()
    if backend.is_c:
        return {}
    from importlib import metadata

    versions = {name: metadata.version(name) for name in ("mujoco-warp", "warp-lang")}
    return {"physics_backend": {"name": backend.name, "device": backend.device, **versions}}


def warp_installed() -> bool:
    """Whether the warp extra (the `warp` and `mujoco_warp` packages) can be imported."""
    return all(importlib.util.find_spec(name) is not None for name in ("warp", "mujoco_warp"))


@contextlib.contextmanager
def _stderr_silenced() -> Iterator[None]:
    """Within: file descriptor 2 goes to /dev/null (Warp's native library warns there at start-up when
    it finds no CUDA driver, which is what a CPU-only machine is)."""
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def start_warp():  # -> the warp module, started
    """Import and start Warp quietly (its banner and load messages off; warnings and errors on)."""
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    with _stderr_silenced():
        wp.init()
    return wp


def cuda_devices() -> int:
    """How many CUDA devices Warp finds (0 without a GPU or its driver)."""
    return int(start_warp().get_cuda_device_count())


_SELECTED = [Backend()]


def select(backend: Backend) -> None:
    """Check `backend` (ConfigError if it cannot run here) and make it the one robots load onto."""
    backend.check()
    _SELECTED[0] = backend


def selected() -> Backend:
    """The backend robots load onto in this process (MuJoCo C unless `select` chose another)."""
    return _SELECTED[0]


@contextlib.contextmanager
def using(backend: Backend) -> Iterator[None]:
    """Within: `backend` selected (checked, as `select` does); the one selected before, after."""
    before = selected()
    select(backend)
    try:
        yield
    finally:
        _SELECTED[0] = before
