"""`omniq logs` and `omniq replay`: inspecting, repairing and replaying episode logs."""

from __future__ import annotations

import argparse
import sys

from omniq.cli.common import PIXELS, Parser, bounded, damaged_logs
from omniq.errors import OmniqError
from omniq.files import check_not_input, check_writable_file


# -- logs -------------------------------------------------------------------------------------
def _cmd_logs_info(args: argparse.Namespace) -> int:
    from omniq.logs import describe

    print(describe(args.file))
    return 0


def _cmd_logs_recover(args: argparse.Namespace) -> int:
    from omniq.logs import salvage

    check_writable_file(args.output)
    check_not_input(args.output, args.input, ("OUTPUT", "INPUT"))
    result = salvage(args.input, args.output)
    print(f"recovered {result.messages} messages -> {args.output}")
    if not result.complete:
        print(f"omniq: error: {args.input}: {result.loss()}", file=sys.stderr)
        return 1
    return 0


def _cmd_logs_layout(args: argparse.Namespace) -> int:
    from importlib import resources

    print(resources.files("omniq").joinpath("data/foxglove_layout.json").read_text(), end="")
    return 0


def add_logs(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "logs",
        help="inspect and repair MCAP episode logs",
        description="Inspect MCAP episode logs, rebuild an indexed file from a truncated one, or print the "
        "Foxglove layout for them.",
    )
    logs = p.add_subparsers(title="log commands", dest="logs_command", required=True, parser_class=Parser)
    info = logs.add_parser(
        "info",
        help="channels, message counts, duration and metadata of a log",
        description="Print a log's channels, message counts, duration, metadata and attachments.",
    )
    info.add_argument("file", help="an .mcap episode log")
    info.set_defaults(run=_cmd_logs_info)
    rec = logs.add_parser(
        "recover",
        help="rebuild an indexed log from a truncated one (after a crash)",
        description="Read every complete chunk of a truncated log and write a finished, indexed copy.",
    )
    rec.add_argument("input", help="the truncated .mcap")
    rec.add_argument("output", help="the repaired .mcap to write")
    rec.set_defaults(run=_cmd_logs_recover)
    layout = logs.add_parser(
        "layout",
        help="print omniq's Foxglove layout (JSON)",
        description="Print the Foxglove layout shipped with omniq: a 3D panel on /tf, plots of the commanded "
        "and measured twist and of the fuzzy memberships from /state, and the /events log. Save it (omniq logs "
        "layout > omniq-layout.json) and import it in Foxglove (Layouts > Import from file), then open an "
        "episode's .mcap.",
    )
    layout.set_defaults(run=_cmd_logs_layout)


# -- replay -----------------------------------------------------------------------------------
def _cmd_replay(args: argparse.Namespace) -> int:
    from omniq.logs import read_episode
    from omniq.logs.overlay import render_video
    from omniq.logs.plots import plot_trajectories

    if not args.video and not args.plot:
        raise OmniqError("nothing to do: give --video OUT.mp4 and/or --plot OUT.png")
    if args.video and len(args.logs) > 2:
        raise OmniqError("--video takes one log, or two side by side")
    for out in (args.video, args.plot):
        if out:
            check_writable_file(out)
    with damaged_logs() as notes:
        logs = [read_episode(path) for path in args.logs]
    for note in notes:
        print(f"omniq: warning: {note}", file=sys.stderr)
    if args.video:
        frames = render_video(
            logs,
            args.video,
            camera=args.camera,
            fps=args.fps,
            width=args.width,
            height=args.height,
            speed=args.speed,
            text=not args.no_overlay,
            labels=args.label,
            progress=not args.quiet,
        )
        print(f"{frames} frames -> {args.video}")
    if args.plot:
        plot_trajectories(logs, args.plot, labels=args.label)
        print(f"trajectory plot -> {args.plot}")
    return 0


def add_replay(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay",
        help="re-render a logged episode into a video, or plot trajectories",
        description="Replay MCAP episode logs: re-render one offscreen (EGL) into an mp4 from the logged states "
        "and the model attached to the log (the path so far drawn as a trail, every target numbered: current "
        "yellow, reached green, missed red, still to come violet; a text overlay with the run, sim time, target "
        "k of n, speed, dominant state and action), or two side by side, time-aligned; and/or draw the "
        "trajectories of one or more logs in the plane with targets and headings (like the paper's Figs. 3 and "
        "4). A truncated log replays up to its last complete chunk, with a warning.",
    )
    p.add_argument(
        "logs", nargs="+", help=".mcap episode log(s): one or two with --video, any number with --plot"
    )
    p.add_argument(
        "--video",
        default=None,
        metavar="OUT.mp4",
        help="write a video of the log (two logs: side by side, each panel --width x --height)",
    )
    p.add_argument(
        "--no-overlay",
        action="store_true",
        help="no text overlay in the video (the trail and numbered targets stay)",
    )
    p.add_argument("--plot", default=None, metavar="OUT.png", help="write a trajectory plot of the log(s)")
    p.add_argument(
        "--label", action="append", default=None, help="label per log, in the legend or video (repeat)"
    )
    p.add_argument("--camera", default="track", help="camera for the video: track or top (default track)")
    fps, speed = bounded(float, 1, 240), bounded(float, 0.01, 100)
    p.add_argument("--fps", type=fps, default=30, help=f"video frames per second, in {fps} (default 30)")
    p.add_argument(
        "--width", type=PIXELS, default=640, help=f"video width in pixels, in {PIXELS} (default 640)"
    )
    p.add_argument(
        "--height", type=PIXELS, default=480, help=f"video height in pixels, in {PIXELS} (default 480)"
    )
    p.add_argument(
        "--speed", type=speed, default=1.0, help=f"playback speed; 1 = real time; in {speed} (default 1)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_replay, renders=True)
