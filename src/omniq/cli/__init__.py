"""The `omniq` command. Only this package parses arguments, prints, or names flags; each module holds
one command group and calls the library.

Errors a user can cause (bad numbers, missing or corrupt files, unusable models) end in one line
on stderr and exit code 2; nothing else is caught.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from omniq.cli import learning, logs, measures, robot, study
from omniq.cli.common import Parser
from omniq.errors import OmniqError
from omniq.version import __version__

SUBCOMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    robot.add_drive,
    learning.add_train,
    learning.add_evaluate,
    learning.add_policy_table,
    study.add_reproduce,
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
