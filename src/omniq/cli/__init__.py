"""The `omniq` command. Only this package parses arguments, prints, or names flags; each module holds
one command group and calls the library.

Every fault ends in one line on stderr (no traceback unless OMNIQ_DEBUG=1):

- exit 2: what a user can cause or meet (bad numbers, missing or corrupt files, unusable models,
  an output that cannot be written, a full disk, running out of memory, unstable physics);
- exit 130: interrupted (Ctrl-C); exit 143: terminated (SIGTERM), after the same cleanup;
- exit 141 (128 + SIGPIPE), silently: the reader of the output went away (``omniq ... | head``);
- exit 1: anything else, which is a bug in omniq (rerun with OMNIQ_DEBUG=1 for the traceback).
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from collections.abc import Callable, Sequence

from omniq.cli import (
    compare,
    findings,
    learning,
    logs,
    measures,
    report,
    reproduce,
    robot,
    study,
    train,
    tuning,
)
from omniq.cli.common import Parser, check_gl_backend, command_backend
from omniq.errors import OmniqError
from omniq.interrupts import Terminated, sigterm_raises
from omniq.version import __version__

SUBCOMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    robot.add_drive,
    train.add_train,
    learning.add_evaluate,
    learning.add_policy_table,
    learning.add_targets,
    reproduce.add_reproduce,
    report.add_report,
    study.add_sweep,
    tuning.add_tune,
    findings.add_findings,
    compare.add_compare,
    logs.add_replay,
    logs.add_logs,
    measures.add_smoothness,
    robot.add_snapshot,
    robot.add_bench,
)


def build_parser() -> argparse.ArgumentParser:
    """The full `omniq` argument parser."""
    parser = Parser(
        prog="omniq",
        description="Q-learning with fuzzified states and weighted actions on a simulated three-omniwheel "
        "robot (MuJoCo): drive the robot, train and evaluate policies, log and replay episodes, and "
        "reproduce the paper's study.",
    )
    parser.add_argument("--version", action="version", version=f"omniq {__version__}")
    sub = parser.add_subparsers(title="commands", dest="command", required=True, parser_class=Parser)
    for add in SUBCOMMANDS:
        add(sub)
    return parser


def headless() -> None:
    """For a command that renders nothing: MuJoCo's GL backend off unless it is omniq's default (egl),
    so that an unusable MUJOCO_GL (dm_control picks and checks it when first imported) cannot fail it."""
    wanted = os.environ.get("MUJOCO_GL", "egl").strip().lower()
    if wanted != "egl" and "dm_control.mujoco" not in sys.modules:  # egl: omniq's default, left as it is
        os.environ["MUJOCO_GL"] = "disable"


def _physics_error(exc: BaseException) -> bool:
    """Whether `exc` is dm_control's PhysicsError (MuJoCo went unstable), without importing dm_control."""
    control = sys.modules.get("dm_control.rl.control")
    return control is not None and isinstance(exc, control.PhysicsError)


def _describe(exc: BaseException) -> tuple[str, int]:
    """The one line and the exit code for an exception that reached the top."""
    if isinstance(exc, OmniqError):
        return str(exc), 2
    if isinstance(exc, OSError):
        where = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
        what = exc.strerror or str(exc) or type(exc).__name__
        return (f"{where}: {what}" if where else what), 2
    if isinstance(exc, MemoryError):
        return "out of memory (try smaller values: --seconds, --fps, --speed, --width/--height)", 2
    if _physics_error(exc):
        return f"the simulation became unstable: {str(exc).strip().splitlines()[0]}", 2
    return f"internal error: {type(exc).__name__}: {exc} (rerun with OMNIQ_DEBUG=1 for the traceback)", 1


def _silence_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so the interpreter's final flush stays quiet."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `omniq` console script: runs one command, turns every fault into one line."""
    debug = os.environ.get("OMNIQ_DEBUG", "") not in ("", "0")
    if not debug:  # MuJoCo's warnings (logged through absl) reach the user as a PhysicsFailure's one line
        logging.getLogger("absl").setLevel(logging.ERROR)
        logging.getLogger("matplotlib").setLevel(logging.ERROR)  # e.g. its cache when HOME is not writable
    any_locale()
    with sigterm_raises():
        return _run(argv, debug)


class _Warnings(logging.Handler):
    """omniq's own warnings (the "omniq" logger) as one line each on the current stderr."""

    def emit(self, record: logging.LogRecord) -> None:
        print(f"omniq: warning: {record.getMessage()}", file=sys.stderr)


def any_locale() -> None:
    """Text the terminal's encoding cannot show (a set name in an ASCII locale) printed escaped, never
    an error; omniq's warnings as one line."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.reconfigure(errors="backslashreplace")
        except (AttributeError, ValueError, OSError):  # not a text stream of its own (a test's capture)
            pass
    logger = logging.getLogger("omniq")
    if not any(isinstance(h, _Warnings) for h in logger.handlers):
        logger.addHandler(_Warnings())
        logger.propagate = False


def _run(argv: Sequence[str] | None, debug: bool) -> int:
    try:
        args = build_parser().parse_args(argv)
        with command_backend(args):  # before any work: a backend that cannot run here is one line, exit 2
            if getattr(args, "renders", False):
                check_gl_backend()
            else:
                headless()
            code = int(args.run(args) or 0)
            sys.stdout.flush()
        return code
    except SystemExit:
        raise
    except Terminated:
        if debug:
            raise
        print("omniq: terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        if debug:
            raise
        print("omniq: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        if debug:
            raise
        _silence_stdout()
        return 128 + signal.SIGPIPE
    except Exception as exc:  # noqa: BLE001 - the one top-level handler
        if debug:
            raise
        message, code = _describe(exc)
        print(f"omniq: error: {message}", file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
