"""What every `omniq` subcommand shares: the one-line-error parser, number types, common options."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from omniq import inputs
from omniq.errors import OmniqError
from omniq.files import check_writable_dir
from omniq.inputs import Bound
from omniq.learning.config import MAX_EPISODES  # noqa: F401 - the bound of every episode count option
from omniq.sim.plans import MAX_SECONDS, MAX_SPEED, MAX_YAW_RATE


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and still exit code 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


class Deprecated(argparse.Action):
    """An old spelling of a flag, kept for one release: stores into the new flag's dest (a switch, given
    `nargs=0`, stores its `const`) and says on stderr, in one line, what to write instead."""

    def __init__(self, option_strings: list[str], dest: str, *, new: str, **kwargs: object) -> None:
        self.new = new
        kwargs.setdefault("default", argparse.SUPPRESS)  # the new flag's default stands
        kwargs.setdefault("help", argparse.SUPPRESS)
        super().__init__(option_strings, dest, **kwargs)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option_string: str | None = None,
    ) -> None:
        same = "the same meaning" if self.nargs == 0 else "the same value"
        print(f"omniq: {option_string} is deprecated here: write {self.new} ({same})", file=sys.stderr)
        setattr(namespace, self.dest, self.const if self.nargs == 0 else values)


class Bounded(Bound):
    """argparse `type=`: a `Bound` (omniq.inputs: the one table of bounds) read from the command line;
    `str()` gives the range for the option's help, e.g. "(0, 600]". Values outside are a one-line
    usage error (exit 2)."""

    def __init__(self, kind: type, low: float, high: float, *, open_low: bool = False) -> None:
        super().__init__(kind, low, high, open_low=open_low)
        self.__name__ = kind.__name__  # argparse names the type in some of its messages

    @classmethod
    def of(cls, bound: Bound) -> Bounded:
        """The option type of `bound`."""
        return cls(bound.kind, bound.low, bound.high, open_low=bound.open_low)

    def __call__(self, text: str) -> int | float:
        what = "a whole number" if self.kind is int else "a number"
        try:
            value = self.kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        if not np.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if not self.contains(value):
            raise argparse.ArgumentTypeError(f"must lie in {self}, got {text!r}")
        return value


def bounded(kind: type, low: float, high: float, *, open_low: bool = False) -> Bounded:
    """An argparse type for `kind` values in [low, high] (or (low, high] with `open_low`)."""
    return Bounded(kind, low, high, open_low=open_low)


SPEED = bounded(
    float, -MAX_SPEED, MAX_SPEED
)  # m/s: any twist is scaled down to the wheel limits (about 1 m/s)
YAW_RATE = bounded(float, -MAX_YAW_RATE, MAX_YAW_RATE)  # rad/s
PIXELS = bounded(int, 16, 4096)
SECONDS = bounded(float, 0, MAX_SECONDS, open_low=True)
SEED = Bounded.of(inputs.SEED)


def checkpoint_steps(text: str) -> tuple[int, ...]:
    """argparse type of --checkpoint-at: comma-separated, increasing, positive control steps."""
    try:
        steps = tuple(int(part) for part in text.split(","))
    except ValueError:
        steps = ()
    if not steps or steps[0] < 1 or any(b <= a for a, b in zip(steps, steps[1:])) or steps[-1] > 10**9:
        raise argparse.ArgumentTypeError(
            f"must be increasing positive control steps, comma-separated (e.g. 500,1000,2000), got {text!r}"
        )
    return steps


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


def backend_option() -> argparse.ArgumentParser:
    """Parent parser for the subcommands that can step the robot on MuJoCo Warp (--backend, --device)."""
    from omniq.sim.backends import BACKENDS, DEVICES, WARP_INSTALL

    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(
        "--backend",
        choices=BACKENDS,
        default=None,
        help="the physics: c, MuJoCo C with the model as it is (default), or warp, MuJoCo Warp with the "
        f"Newton solver in float32 (the warp extra: {WARP_INSTALL}; models/README.md says how far they differ)",
    )
    parent.add_argument(
        "--device",
        choices=DEVICES,
        default=None,
        help="with --backend warp: where Warp runs, cpu (default; slow, for checking) or cuda (a GPU)",
    )
    return parent


def chosen_backend(args: argparse.Namespace):  # -> omniq.sim.backends.Backend
    """The backend of --backend/--device (MuJoCo C on the CPU where not given), unchecked: what a
    study command's jobs step on (their keys name it where it is not MuJoCo C)."""
    from omniq.sim.backends import Backend

    return Backend(getattr(args, "backend", None) or "c", getattr(args, "device", None) or "cpu")


@contextmanager
def command_backend(args: argparse.Namespace) -> Iterator[None]:
    """Within: --backend/--device the backend every robot of this command loads onto
    (`chosen_backend`; ConfigError, exit 2 and one line, for one that cannot run here); after: the
    backend the caller had selected, so that `omniq.cli.main` leaves a library user's process as it
    found it."""
    from omniq.sim.backends import using

    with using(chosen_backend(args)):
        yield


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

        from omniq import gl

        gl.load_now()  # egl: loaded at the first render, so load it now (omniq.gl)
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
        "(docs/faults.md)",
    )
    return parent


def ramp_option(default: str | None = "bang") -> argparse.ArgumentParser:
    """Parent parser for --ramp: the drive's ramp model (omniq.sim.lag); `default` None: keep what the
    policy (or the spec) has."""
    parent = argparse.ArgumentParser(add_help=False)
    keep = " (default: the policy's or the spec's own)" if default is None else f" (default {default})"
    parent.add_argument(
        "--ramp",
        choices=("bang", "lag"),
        default=default,
        help="the drive's ramp model: bang, today's bang-bang acceleration limit on every command change, or "
        "lag, a first-order lag whose unit step settles in the bang ramp's time (tau = unit / (4 accel))"
        + keep,
    )
    return parent


def parse_faults(
    args: argparse.Namespace,
):  # -> omniq.sim.faults.Faults (imported late: no mujoco at startup)
    """The `Faults` of `--fault`; ConfigError (exit 2, one line) for a bad name or value."""
    from omniq.sim.faults import Faults

    return Faults.parse(args.fault)


@contextmanager
def damaged_logs() -> Iterator[list[str]]:
    """Within: a log read cut short or with a lost chunk adds its note to the list yielded (filled when
    the block ends) instead of warning."""
    from omniq.logs import TruncatedLogWarning

    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", TruncatedLogWarning)
        yield notes
    notes.extend(str(w.message) for w in caught if issubclass(w.category, TruncatedLogWarning))


TARGET_TIME_LIMIT = Bounded.of(inputs.TARGET_TIME_LIMIT)  # s a target may stay (--target-time-limit)
