"""`omniq smoothness`: corners, reversals, turning in place and command changes of logged paths."""

from __future__ import annotations

import argparse
import json
import sys

from omniq.cli.common import damaged_logs
from omniq.errors import OmniqError


def _cell(value: object, digits: int = 2) -> str:
    if value is None:
        return "-"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def _cmd_smoothness(args: argparse.Namespace) -> int:
    from omniq.logs.measures import measure_logs

    with damaged_logs() as notes:
        rows = measure_logs(args.logs)
    if notes and not args.partial:
        more = f" (and {len(notes) - 1} more damaged logs)" if len(notes) > 1 else ""
        raise OmniqError(f"{notes[0]}{more}; --partial measures what is there")
    for note in notes:
        print(f"omniq: warning: {note}; measured what is there", file=sys.stderr)
    if args.json:
        keep = ("corner_times_s", "reversal_times_s")
        print(json.dumps([{k: v for k, v in row.items() if k not in keep or args.times} for row in rows]))
        return 0
    columns = (
        ("corners", "corners"),
        ("forced_corners", "forced"),
        ("midleg_corners", "mid-leg"),
        ("reversals", "reversals"),
        ("turn_in_place_s", "in place (s)"),
        ("heading_change_rad_per_m", "rad/m"),
        ("command_changes", "command changes"),
        ("path_length_m", "path (m)"),
    )
    print("| log | " + " | ".join(title for _, title in columns) + " |")
    print("|---|" + "---:|" * len(columns))
    for row in rows:
        print(f"| {row['log']} | " + " | ".join(_cell(row.get(key)) for key, _ in columns) + " |")
    return 0


def add_smoothness(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "smoothness",
        help="corners, reversals, turning in place and command changes of logged trajectories",
        description="Measure logged trajectories along their path: corners (the direction of travel changes "
        "by 45-135 deg within 0.6 m of path; a stop and go compares the directions either side of the stop), "
        "reversals (more than 135 deg), time turning in place, heading change per metre, and command changes "
        "(control steps whose command changes by one unit action or more; episode logs only). In episode "
        "logs a corner within 2 s of moving after a new target appeared is forced, any other mid-leg. "
        "Definitions: docs/measures.md: Smoothness along the path.",
    )
    p.add_argument("logs", nargs="+", metavar="LOG", help=".mcap episode logs (drive, train or evaluate)")
    p.add_argument("--json", action="store_true", help="print a JSON array, one object per log")
    p.add_argument(
        "--times", action="store_true", help="with --json, also the time of each corner and reversal"
    )
    p.add_argument(
        "--partial",
        action="store_true",
        help="measure a damaged log (cut short, or a chunk lost) as far as it reads, with a warning; "
        "without it a damaged log is an error (exit 2)",
    )
    p.set_defaults(run=_cmd_smoothness)
