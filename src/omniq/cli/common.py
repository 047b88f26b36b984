"""What every `omniq` subcommand shares: the one-line-error parser, number types, common options."""

from __future__ import annotations

import argparse

import numpy as np

from omniq.errors import OmniqError
from omniq.files import check_writable_dir


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and still exit code 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def finite(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive(text: str) -> float:
    """argparse type: a finite float > 0."""
    value = finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def pixels(text: str) -> int:
    """argparse type: an image size, 1..8192 pixels."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number of pixels: {text!r}") from None
    if not 1 <= value <= 8192:
        raise argparse.ArgumentTypeError(f"must be between 1 and 8192 pixels, got {text!r}")
    return value


def model_option() -> argparse.ArgumentParser:
    """Parent parser for the subcommands that load the robot model."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(
        "--model",
        default=None,
        metavar="MJCF",
        help="robot model (default: models/omni_robot.xml, or $OMNIQ_MODEL)",
    )
    return parent


INSTALL_EGL = (
    "install EGL (Debian/Ubuntu: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri) and use MUJOCO_GL=egl"
)
_GL_BACKENDS = ("egl", "osmesa", "glfw")


def check_gl_backend() -> None:
    """Before a command that renders: refuse a MUJOCO_GL that MuJoCo cannot render offscreen with."""
    import os

    wanted = os.environ.get("MUJOCO_GL", "egl").strip().lower()
    if wanted not in _GL_BACKENDS:
        raise OmniqError(
            f"MUJOCO_GL={wanted} cannot render (the backends MuJoCo renders with: {', '.join(_GL_BACKENDS)}); "
            + INSTALL_EGL
        )
    try:
        import dm_control.mujoco  # noqa: F401 - dm_control loads the backend's GL library here
    except Exception as exc:  # noqa: BLE001 - ImportError, AttributeError from PyOpenGL, RuntimeError
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise OmniqError(
            f"MUJOCO_GL={wanted} does not load (tried {wanted}: {text}); {INSTALL_EGL}"
        ) from None


def check_logdir(args: argparse.Namespace) -> None:
    """Refuse, before any simulation, a --logdir that cannot be written (unless --no-log)."""
    if not args.no_log:
        check_writable_dir(args.logdir)


def log_options() -> argparse.ArgumentParser:
    """Parent parser for the subcommands that write MCAP episode logs."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument("--logdir", default="logs", help="where episode logs go (default: logs/)")
    parent.add_argument("--no-log", action="store_true", help="write no episode logs")
    return parent


def fault_option() -> argparse.ArgumentParser:
    """Parent parser for the subcommands that simulate a faulty robot (`--fault NAME=VALUE`, repeatable)."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="simulate a fault, repeatable: sensor_noise_m, sensor_noise_deg, floor_friction, payload_kg "
        "(with payload_offset_m=X,Y), wheel_torque_scale (with weak_wheel=1|2|3), latency_s "
        "(README: Faults)",
    )
    return parent


def parse_faults(
    args: argparse.Namespace,
):  # -> omniq.sim.faults.Faults (imported late: no mujoco at startup)
    """The `Faults` of `--fault`; ConfigError (exit 2, one line) for a bad name or value."""
    from omniq.sim.faults import Faults

    return Faults.parse(args.fault)
