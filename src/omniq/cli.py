"""The `omniq` command. Each subcommand parses its arguments here and calls the library.

Errors a user can cause (bad numbers, missing or corrupt files, unusable models) end in one line
on stderr and exit code 2; nothing else is caught.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

import numpy as np

from omniq import __version__
from omniq.errors import OmniqError


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and still exit code 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _positive(text: str) -> float:
    value = float(text)
    if not np.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _model_option() -> argparse.ArgumentParser:
    """Parent parser for the subcommands that load the robot model."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument("--model", default=None, metavar="MJCF",
                        help="robot model (default: models/omni_robot.xml, or $OMNIQ_MODEL)")
    return parent


# -- drive ------------------------------------------------------------------------------------
def _cmd_drive(args: argparse.Namespace) -> int:
    from omniq.driving import drive
    from omniq.robot import OmniPhysics

    physics = OmniPhysics.load(args.model)
    result = drive(physics, np.array([args.vx, args.vy, args.wz]), args.seconds)
    if args.json:
        print(json.dumps(result.as_dict()))
        return 0
    c, m, d, cd = result.commanded, result.measured, result.displacement, result.commanded_displacement
    print(f"commanded twist   vx {c[0]:+.4f} m/s  vy {c[1]:+.4f} m/s  wz {c[2]:+.4f} rad/s")
    print(f"measured twist    vx {m[0]:+.4f} m/s  vy {m[1]:+.4f} m/s  wz {m[2]:+.4f} rad/s  (ramp settled)")
    print(f"commanded motion  x {cd[0]:+.4f} m  y {cd[1]:+.4f} m  yaw {np.degrees(cd[2]):+.2f} deg")
    print(f"displacement      x {d[0]:+.4f} m  y {d[1]:+.4f} m  yaw {np.degrees(d[2]):+.2f} deg  (start frame)")
    print(f"largest tilt      {result.max_tilt_deg:.3f} deg")
    return 0


def _add_drive(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "drive",
        parents=[_model_option()],
        help="drive the robot with a constant body twist and report what it did",
        description="Drive the simulated robot from rest with a constant body twist through the IK layer "
        "(wheel-limit scaling and acceleration ramp included), then stop. Reports the commanded and measured "
        "steady twist, the displacement in the start frame (x forward, y left) and the largest chassis tilt.",
    )
    p.add_argument("--vx", type=_finite, default=0.0, help="forward speed, m/s (default 0)")
    p.add_argument("--vy", type=_finite, default=0.0, help="leftward speed, m/s (default 0)")
    p.add_argument("--wz", type=_finite, default=0.0, help="yaw rate, rad/s, counter-clockwise (default 0)")
    p.add_argument("--seconds", type=_positive, default=2.0, help="how long to hold the twist (default 2)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(run=_cmd_drive)


# -- bench ------------------------------------------------------------------------------------
def _cmd_bench(args: argparse.Namespace) -> int:
    from omniq.bench import report

    print(report(args.model))
    return 0


def _add_bench(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench",
        parents=[_model_option()],
        help="measure physics and control-loop speed",
        description="Measure, in one run: bare mj_step steps/s of the robot model, the full control step "
        "(ramp + IK + actuators + physics substeps) as a ratio to the same number of bare steps, and the "
        "cost of the IK. Prints Markdown for BENCHMARKS.md.",
    )
    p.set_defaults(run=_cmd_bench)


SUBCOMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (_add_drive, _add_bench)


def build_parser() -> argparse.ArgumentParser:
    """The full `omniq` argument parser."""
    parser = _Parser(
        prog="omniq",
        description="Q-learning with fuzzified states and weighted actions on a simulated three-omniwheel "
        "robot (MuJoCo): drive the robot, train and evaluate policies, log and replay episodes, and "
        "reproduce the paper's study.",
    )
    parser.add_argument("--version", action="version", version=f"omniq {__version__}")
    sub = parser.add_subparsers(title="commands", dest="command", required=True, parser_class=_Parser)
    for add in SUBCOMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `omniq` console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except OmniqError as exc:
        print(f"omniq: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("omniq: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
