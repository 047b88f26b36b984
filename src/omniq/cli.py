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
from omniq.agents import BLEND_NAMES
from omniq.errors import OmniqError


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and still exit code 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _positive(text: str) -> float:
    value = _finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _pixels(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number of pixels: {text!r}") from None
    if not 1 <= value <= 8192:
        raise argparse.ArgumentTypeError(f"must be between 1 and 8192 pixels, got {text!r}")
    return value


def _model_option() -> argparse.ArgumentParser:
    """Parent parser for the subcommands that load the robot model."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument("--model", default=None, metavar="MJCF",
                        help="robot model (default: models/omni_robot.xml, or $OMNIQ_MODEL)")
    return parent


def _log_options() -> argparse.ArgumentParser:
    """Parent parser for the subcommands that write MCAP episode logs."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument("--logdir", default="logs", help="where episode logs go (default: logs/)")
    parent.add_argument("--no-log", action="store_true", help="write no episode logs")
    return parent


# -- drive ------------------------------------------------------------------------------------
def _cmd_drive(args: argparse.Namespace) -> int:
    from omniq.driving import drive
    from omniq.robot import OmniPhysics

    physics = OmniPhysics.load(args.model)
    recorder = None
    if not args.no_log:
        from omniq.recording import PhysicsRecorder, run_folder

        path = run_folder(args.logdir, "drive") / "drive.mcap"
        recorder = PhysicsRecorder(path, {"command": "drive", "vx": args.vx, "vy": args.vy, "wz": args.wz,
                                          "seconds": args.seconds})
    result = drive(physics, np.array([args.vx, args.vy, args.wz]), args.seconds, recorder=recorder)
    if args.json:
        print(json.dumps(result.as_dict()))
        return 0
    c, m, d, cd = result.commanded, result.measured, result.displacement, result.commanded_displacement
    print(f"commanded twist   vx {c[0]:+.4f} m/s  vy {c[1]:+.4f} m/s  wz {c[2]:+.4f} rad/s")
    print(f"measured twist    vx {m[0]:+.4f} m/s  vy {m[1]:+.4f} m/s  wz {m[2]:+.4f} rad/s  (ramp settled)")
    print(f"commanded motion  x {cd[0]:+.4f} m  y {cd[1]:+.4f} m  yaw {np.degrees(cd[2]):+.2f} deg")
    print(f"displacement      x {d[0]:+.4f} m  y {d[1]:+.4f} m  yaw {np.degrees(d[2]):+.2f} deg  (start frame)")
    print(f"largest tilt      {result.max_tilt_deg:.3f} deg")
    if recorder is not None:
        print(f"episode log: {recorder.path}")
    return 0


def _add_drive(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "drive",
        parents=[_model_option(), _log_options()],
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


# -- logs -------------------------------------------------------------------------------------
def _cmd_logs_info(args: argparse.Namespace) -> int:
    from omniq.mcaplog import describe

    print(describe(args.file))
    return 0


def _cmd_logs_recover(args: argparse.Namespace) -> int:
    from omniq.mcaplog import recover

    count = recover(args.input, args.output)
    print(f"recovered {count} messages -> {args.output}")
    return 0


def _add_logs(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("logs", help="inspect and repair MCAP episode logs",
                       description="Inspect MCAP episode logs, or rebuild an indexed file from a truncated one.")
    logs = p.add_subparsers(title="log commands", dest="logs_command", required=True, parser_class=_Parser)
    info = logs.add_parser("info", help="channels, message counts, duration and metadata of a log",
                           description="Print a log's channels, message counts, duration, metadata and attachments.")
    info.add_argument("file", help="an .mcap episode log")
    info.set_defaults(run=_cmd_logs_info)
    rec = logs.add_parser("recover", help="rebuild an indexed log from a truncated one (after a crash)",
                          description="Read every complete chunk of a truncated log and write a finished, "
                          "indexed copy.")
    rec.add_argument("input", help="the truncated .mcap")
    rec.add_argument("output", help="the repaired .mcap to write")
    rec.set_defaults(run=_cmd_logs_recover)


# -- replay -----------------------------------------------------------------------------------
def _cmd_replay(args: argparse.Namespace) -> int:
    import warnings

    from omniq.mcaplog import TruncatedLogWarning, read_episode
    from omniq.replay import plot_trajectories, render_video

    if not args.video and not args.plot:
        raise OmniqError("nothing to do: give --video OUT.mp4 and/or --plot OUT.png")
    if args.video and len(args.logs) != 1:
        raise OmniqError("--video takes exactly one log")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", TruncatedLogWarning)
        logs = [read_episode(path) for path in args.logs]
    for warning in caught:
        print(f"omniq: warning: {warning.message}", file=sys.stderr)
    if args.video:
        frames = render_video(logs[0], args.video, camera=args.camera, fps=args.fps, width=args.width,
                              height=args.height, speed=args.speed, progress=not args.quiet)
        print(f"{frames} frames -> {args.video}")
    if args.plot:
        plot_trajectories(logs, args.plot, labels=args.label)
        print(f"trajectory plot -> {args.plot}")
    return 0


def _add_replay(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay",
        help="re-render a logged episode into a video, or plot trajectories",
        description="Replay MCAP episode logs: re-render one offscreen (EGL) into an mp4 from the logged states "
        "and the model attached to the log, and/or draw the trajectories of one or more logs in the plane with "
        "targets and headings (like the paper's Figs. 3 and 4). A truncated log replays up to its last complete "
        "chunk, with a warning.",
    )
    p.add_argument("logs", nargs="+", help=".mcap episode log(s); several only with --plot")
    p.add_argument("--video", default=None, metavar="OUT.mp4", help="write a video of the (single) log")
    p.add_argument("--plot", default=None, metavar="OUT.png", help="write a trajectory plot of the log(s)")
    p.add_argument("--label", action="append", default=None, help="legend label per log (repeat)")
    p.add_argument("--camera", default="track", help="camera for the video: track or top (default track)")
    p.add_argument("--fps", type=_positive, default=30, help="video frames per second (default 30)")
    p.add_argument("--width", type=_pixels, default=640, help="video width in pixels (default 640)")
    p.add_argument("--height", type=_pixels, default=480, help="video height in pixels (default 480)")
    p.add_argument("--speed", type=_positive, default=1.0, help="playback speed; 1 = real time (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_replay)


# -- snapshot ---------------------------------------------------------------------------------
def _cmd_snapshot(args: argparse.Namespace) -> int:
    from omniq.snapshot import snapshot

    print(snapshot(args.out, args.camera, args.width, args.height, args.model))
    return 0


def _add_snapshot(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "snapshot",
        parents=[_model_option()],
        help="render the robot offscreen into a PNG",
        description="Render the robot model offscreen (MUJOCO_GL=egl unless set otherwise) into a PNG file.",
    )
    p.add_argument("--out", required=True, help="output .png file")
    p.add_argument("--camera", default="track", help="camera name: track or top (default track)")
    p.add_argument("--width", type=_pixels, default=640, help="pixels (default 640)")
    p.add_argument("--height", type=_pixels, default=480, help="pixels (default 480)")
    p.set_defaults(run=_cmd_snapshot)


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


# -- train ------------------------------------------------------------------------------------
def _cmd_train(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from omniq.recording import EpisodeRecorder, run_folder
    from omniq.training import TrainingConfig, save_policy, train, training_metadata

    config = TrainingConfig(method=args.method, seed=args.seed, blend=args.blend, model=args.model)
    if args.episodes is not None:
        config = replace(config, max_episodes=args.episodes)
    if args.continuation is not None:
        config = replace(config, continuation_episodes=args.continuation)
    config.validate()
    log_factory = None
    if not args.no_log:
        folder = run_folder(args.logdir, f"train-{args.method}-seed{args.seed}")
        meta = training_metadata(config)

        def episode_log(phase: str, episode: int) -> EpisodeRecorder:
            return EpisodeRecorder(folder / f"episode_{episode:05d}.mcap", {**meta, "phase": phase}, episode)

        log_factory = episode_log

    with tqdm(total=config.max_episodes + config.continuation_episodes, unit="episode",
              desc=f"train {args.method} seed {args.seed}", disable=args.quiet) as bar:
        def progress(done: int, total: int) -> None:
            bar.update(done - bar.n)

        result = train(config, progress=progress, log_factory=log_factory)
        bar.total = result.episodes
        bar.refresh()
    out = save_policy(result, args.out)
    state = "converged" if result.converged else "hit the episode cap"
    print(f"{args.method} seed {args.seed}: {result.episodes} episodes, {result.sweeps} curriculum sweeps "
          f"({state}), {result.wall_time_s:.1f} s -> {out}")
    if not args.no_log:
        print(f"episode logs: {folder}")
    return 0


def _add_train(sub: argparse._SubParsersAction) -> None:
    from omniq.training import METHODS

    p = sub.add_parser(
        "train",
        parents=[_model_option(), _log_options()],
        help="train one policy with the paper's curriculum",
        description="Train a policy with the paper's curriculum (the target placed in one state relative to "
        "the robot until reached, then the next; until a sweep reaches every state's target on the first "
        "try, or the episode cap), then an optional continuation on random targets. Writes q_table.npz "
        "and policy.json into --out. The same seed gives the identical Q table.",
    )
    p.add_argument("--method", required=True, choices=METHODS, help="learner")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--out", required=True, help="folder for q_table.npz and policy.json")
    p.add_argument("--blend", default="fixed-speed", choices=BLEND_NAMES,
                   help="how the weighted actions become one command (fuzzy and fql): fixed-speed (default) "
                   "rescales a_F to the length of one action, literal keeps eq. (2)'s a_F, max-component "
                   "rescales its largest component to full speed (diagonals up to 1.41x faster)")
    p.add_argument("--episodes", type=int, default=None, help="curriculum episode cap (default 600)")
    p.add_argument("--continuation", type=int, default=None,
                   help="random-target episodes after the curriculum (default 100)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_train)


# -- evaluate ---------------------------------------------------------------------------------
def _cmd_evaluate(args: argparse.Namespace) -> int:
    from omniq.evaluation import evaluate, load_targets_file, select_sets
    from omniq.oracle import Oracle
    from omniq.recording import EpisodeRecorder, run_folder
    from omniq.task import TargetReaching, TaskConfig
    from omniq.training import load_policy

    if args.policy == "oracle":
        controller, label, meta = Oracle(), "oracle", {"method": "oracle"}
        task = TaskConfig()
    else:
        policy = load_policy(args.policy)
        controller = policy.agent(args.blend)
        label = f"{policy.config.method}-seed{policy.config.seed}"
        meta = {k: v for k, v in policy.metadata.items() if k != "history"}
        meta["blend"] = controller.blend.value
        task = policy.config.task
    if args.targets and args.test_set is not None:
        raise OmniqError("give either --targets or --test-set, not both")
    sets = load_targets_file(args.targets) if args.targets else select_sets(args.test_set or "all")
    for test_set in sets:  # fail fast on a target outside the arena, before running anything
        TargetReaching(test_set.targets, task)
    folder = None if args.no_log else run_folder(args.logdir, f"evaluate-{label}")
    results = []
    for test_set in sets:
        log = None if folder is None else EpisodeRecorder(folder / f"{test_set.name}.mcap",
                                                           {**meta, "test_set": test_set.name})
        results.append(evaluate(controller, test_set, task=task, model=args.model, log=log))
    if args.json:
        print(json.dumps({"policy": args.policy, "sets": [r.as_dict() for r in results]}))
        return 0
    for r in results:
        missed = f", missed {list(r.missed)}" if r.missed else ""
        print(f"{r.name}: {r.elapsed_s:.2f} s, reached {r.reached}/{r.targets}{missed}; per target "
              + " ".join(f"{t:.2f}" for t in r.per_target_s))
    if folder is not None:
        print(f"episode logs: {folder}")
    return 0


def _add_evaluate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        parents=[_model_option(), _log_options()],
        help="run a policy (or the oracle) through the test sets",
        description="Run a trained policy greedily (or the oracle) through test sets: the robot starts at rest "
        "at the origin facing +x; each target appears when the previous one is reached or missed (not "
        "reached within the per-target time limit). Reports elapsed time per set.",
    )
    p.add_argument("policy", help="a folder written by `omniq train`, or 'oracle'")
    p.add_argument("--test-set", default=None, help="1..4 or all (default all)")
    p.add_argument("--targets", default=None,
                   help='JSON file {"targets": [[x, y], ...]} in metres, world frame (instead of --test-set)')
    p.add_argument("--blend", default=None, choices=BLEND_NAMES,
                   help="override the policy's blend")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=_cmd_evaluate)


# -- reproduce --------------------------------------------------------------------------------
def _cmd_reproduce(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from omniq.reproduce import reproduce
    from omniq.study import StudyConfig

    seeds = args.seeds if args.seeds is not None else (1 if args.quick else 5)
    counts = {"--seeds": seeds, "--workers": args.workers, "--blend-seeds": args.blend_seeds,
              "--grid-seeds": args.grid_seeds}
    for flag, value in counts.items():
        if value is not None and value < (0 if flag == "--grid-seeds" else 1):
            raise OmniqError(f"{flag} must be at least {0 if flag == '--grid-seeds' else 1}, got {value}")
    config = StudyConfig.quick(seeds) if args.quick else StudyConfig(seeds=seeds)
    if args.workers:
        config = replace(config, workers=args.workers)
    if args.blend_seeds is not None:
        config = replace(config, blend_seeds=args.blend_seeds)
    if args.grid_seeds is not None:
        config = replace(config, grid_seeds=args.grid_seeds)
    config = replace(config, model=args.model)
    with tqdm(total=len(config.jobs()) + 1, unit="policy", desc="reproduce", disable=args.quiet) as bar:
        def progress(done: int, total: int, what: str) -> None:
            bar.set_postfix_str(what)
            bar.update(done - bar.n)

        out = reproduce(config, args.out, progress)
    print(f"report: {out / 'report.md'}")
    return 0


def _add_reproduce(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        parents=[_model_option()],
        help="the paper's study end to end: tables, figures, statistics",
        description="Train --seeds policies per method (conventional, fuzzy, fql, fixed-speed blend), "
        "--blend-seeds of the other blends of the weighted action (fuzzy and fql literal, fuzzy max-component) "
        "and --grid-seeds of conventional Q-learning on finer crisp grids of 64 and 256 states; evaluate each on "
        "the 4 test sets with MCAP logs, run the oracle, and write report.md (Tables V-VIII beside the paper's "
        "numbers, IQM with stratified bootstrap intervals, probability of improvement, success rates, "
        "smoothness), figures and results.json into --out. The defaults take 10-30 minutes on 2 cores, depending on the machine (BENCHMARKS.md).",
    )
    p.add_argument("--seeds", type=int, default=None,
                   help="policies per main method (default 5, as in the paper; 1 with --quick)")
    p.add_argument("--blend-seeds", type=int, default=None,
                   help="policies per other blend (default 2, at most --seeds)")
    p.add_argument("--grid-seeds", type=int, default=None,
                   help="policies per finer crisp grid (default 1, at most --seeds; 0 leaves them out)")
    p.add_argument("--out", default="results", help="output folder (default results/; replaced when done)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: the CPU count)")
    p.add_argument("--quick", action="store_true", help="a tiny configuration for a smoke test (minutes)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_reproduce)


# -- policy-table -----------------------------------------------------------------------------
def _cmd_policy_table(args: argparse.Namespace) -> int:
    from omniq.reporting import policy_table
    from omniq.training import load_policy

    policies = [load_policy(folder) for folder in args.policies]
    print(policy_table(policies))
    return 0


def _add_policy_table(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "policy-table",
        help="print the greedy action per state of several policies (Tables V and VI)",
        description="Print, per fuzzified state, the greedy action of each policy side by side, like the "
        "paper's Tables V and VI (FIN for the goal state S1).",
    )
    p.add_argument("policies", nargs="+", help="folders written by `omniq train`")
    p.set_defaults(run=_cmd_policy_table)


SUBCOMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    _add_drive, _add_train, _add_evaluate, _add_policy_table, _add_reproduce, _add_replay, _add_logs, _add_snapshot,
    _add_bench,
)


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
