"""`omniq train`, `omniq evaluate`, `omniq policy-table` and `omniq targets`: one policy, or its targets."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from omniq import inputs
from omniq.cli.common import (
    MAX_EPISODES,
    SEED,
    TARGET_TIME_LIMIT,
    Bounded,
    bounded,
    check_logdir,
    checkpoint_steps,
    fault_option,
    log_options,
    model_option,
    parse_faults,
    ramp_option,
)
from omniq.errors import OmniqError
from omniq.files import check_output_dir, check_outside, output_lock
from omniq.learning.agents import BLEND_NAMES, METHOD_NAMES
from omniq.task.target_sets import MAX_SETS

SET_COUNT = bounded(int, 1, MAX_SETS)  # omniq targets --sets: as many as a file --targets reads
CHECKPOINT_EVERY = bounded(int, 1, 10**9)  # control steps between checkpoints (train --checkpoint-every)
CHECKPOINT_SETS = bounded(int, 1, 16)  # validation sets per checkpoint (train --checkpoint-sets)
BUDGET_STEPS = Bounded.of(inputs.BUDGET_STEPS)  # control steps of the whole training (train --budget-steps)


# -- train ------------------------------------------------------------------------------------
def _cmd_train(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from omniq.logs.recording import run_folder, training_log_factory
    from omniq.sim.physics import OmniPhysics
    from omniq.task.env import TaskConfig
    from omniq.task.trainer import train
    from omniq.task.training import POLICY_OUTPUT, TrainingConfig, save_policy, training_metadata

    task = TaskConfig(faults=parse_faults(args), ramp=args.ramp)
    if args.checkpoint_sets is not None and args.checkpoint_every is None and args.checkpoint_at is None:
        raise OmniqError("--checkpoint-sets needs --checkpoint-every or --checkpoint-at")
    if args.checkpoint_every is not None and args.checkpoint_at is not None:
        raise OmniqError("--checkpoint-every and --checkpoint-at exclude each other: give one")
    check_output_dir(args.out, POLICY_OUTPUT)
    check_logdir(args)
    if not args.no_log:
        check_outside(args.logdir, args.out, ("--logdir", "--out"))
    OmniPhysics.load(args.model, faults=task.faults)  # an unusable model is refused before any work
    config = TrainingConfig(
        method=args.method,
        seed=args.seed,
        blend=args.blend,
        model=args.model,
        task=task,
        n_actions=args.actions,
        checkpoint_every=args.checkpoint_every,
        checkpoint_at=args.checkpoint_at,
        checkpoint_sets=args.checkpoint_sets or 4,
        budget_steps=args.budget_steps,
    )
    if args.episodes is not None:
        config = replace(config, max_episodes=args.episodes)
    if args.continuation is not None:
        config = replace(config, continuation_episodes=args.continuation)
    log_factory = None
    if not args.no_log:
        folder = run_folder(args.logdir, f"train-{args.method}-seed{args.seed}")
        log_factory = training_log_factory(folder, training_metadata(config))

    with tqdm(
        total=config.max_episodes + config.continuation_episodes if config.budget_steps is None else None,
        unit="episode",
        desc=f"train {args.method} seed {args.seed}",
        disable=args.quiet,
    ) as bar:

        def progress(done: int, total: int) -> None:
            bar.update(done - bar.n)

        with output_lock(args.out):
            result = train(config, progress=progress, log_factory=log_factory)
            bar.total = result.episodes
            bar.refresh()
            out = save_policy(result, args.out)
    state = "converged" if result.converged else "hit the episode cap"
    curriculum = sum(h.phase == "curriculum" for h in result.history)
    if not result.converged and curriculum < config.max_episodes:
        state = "the budget ended it"
    budget = "" if config.budget_steps is None else f", {sum(h.steps for h in result.history)} control steps"
    print(
        f"{args.method} seed {args.seed}: {result.episodes} episodes, {result.sweeps} curriculum sweeps "
        f"({state}){budget}, {result.wall_time_s:.1f} s -> {out}"
    )
    if result.curve is not None:
        last = f", the last: score {result.curve[-1].score:.3f}" if result.curve else ""
        print(
            f"{len(result.curve)} checkpoints ({result.checkpoint_steps} physics steps){last} -> {out}/curve.json"
        )
    if not args.no_log:
        print(f"episode logs: {folder}")
    return 0


def add_train(sub: argparse._SubParsersAction) -> None:

    p = sub.add_parser(
        "train",
        parents=[model_option(), log_options(), fault_option(), ramp_option()],
        help="train one policy with the paper's curriculum",
        description="Train a policy with the paper's curriculum (the target placed in one state relative to "
        "the robot until reached, then the next; until a sweep reaches every state's target on the first "
        "try, or the episode cap), then an optional continuation on random targets. Writes q_table.npz "
        "(tile_weights.npz for --method tiles) and policy.json into --out, and curve.json with "
        "--checkpoint-every. The same seed gives the identical Q table, with or without checkpoints.",
    )
    p.add_argument(
        "--method",
        required=True,
        choices=METHOD_NAMES,
        help="learner: conventional (Table I), fuzzy (Table II), fql, or tiles (linear Q over tile-coded "
        "distance and angle, docs/learners.md: Tile coding)",
    )
    p.add_argument(
        "--actions",
        type=int,
        default=6,
        help="the action set: 6 (Table IV, default), 10 (the eight unit translations 45 degrees apart "
        "and the two rotations) or 18 (sixteen translations 22.5 degrees apart and the two rotations)",
    )
    p.add_argument(
        "--seed", type=SEED, default=0, help=f"random seed, sensor noise included, in {SEED} (default 0)"
    )
    p.add_argument(
        "--out", required=True, help="folder for q_table.npz (or tile_weights.npz) and policy.json"
    )
    p.add_argument(
        "--blend",
        default="fixed-speed",
        choices=BLEND_NAMES,
        help="how the weighted actions become one command (fuzzy and fql): fixed-speed (default) "
        "rescales a_F to the length of one action, literal keeps eq. (2)'s a_F, max-component "
        "rescales its largest component to full speed (diagonals up to 1.41x faster)",
    )
    cap, more = bounded(int, 1, MAX_EPISODES), bounded(int, 0, MAX_EPISODES)
    p.add_argument(
        "--episodes", type=cap, default=None, help=f"curriculum episode cap, in {cap} (default 600)"
    )
    p.add_argument(
        "--continuation",
        type=more,
        default=None,
        help=f"random-target episodes after the curriculum, in {more} (default 100)",
    )
    p.add_argument(
        "--checkpoint-every",
        type=CHECKPOINT_EVERY,
        default=None,
        metavar="K",
        help=f"every K control steps of experience, in {CHECKPOINT_EVERY}, measure the greedy policy on "
        "validation sets without touching the training; the points go to curve.json",
    )
    p.add_argument(
        "--checkpoint-at",
        type=checkpoint_steps,
        default=None,
        metavar="STEPS",
        help="or measure it after these control steps of experience, comma-separated and increasing (e.g. "
        "log-spaced 500,1000,2000,4000), so that the first thousands of steps are seen",
    )
    p.add_argument(
        "--checkpoint-sets",
        type=CHECKPOINT_SETS,
        default=None,
        help=f"validation sets (of the 16 shipped, seed 2) each checkpoint runs, in {CHECKPOINT_SETS} "
        "(default 4)",
    )
    p.add_argument(
        "--budget-steps",
        type=BUDGET_STEPS,
        default=None,
        metavar="N",
        help=f"a budget of N control steps of experience, in {BUDGET_STEPS}: the curriculum until it "
        "converges, reaches --episodes or spends the budget, then random-target episodes until exactly N "
        "(--continuation is then ignored); the same seed gives the same Q table",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_train)


# -- evaluate ---------------------------------------------------------------------------------
def _cmd_evaluate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from omniq.logs.recording import evaluation_log, run_folder
    from omniq.task.evaluation import check_targets, evaluate, load_controller, load_targets_file, select_sets

    faults = parse_faults(args)  # evaluated under these, whatever the policy was trained under
    check_logdir(args)
    loaded = load_controller(args.policy, args.blend)
    task = replace(loaded.task, faults=faults)
    if args.ramp is not None:
        task = replace(task, ramp=args.ramp)
    if args.target_time_limit is not None:
        task = replace(task, target_time_limit=args.target_time_limit)
    metadata = {**loaded.metadata, "faults": faults.to_dict(), "noise_seed": args.seed}
    if args.targets and args.test_set is not None:
        raise OmniqError("give either --targets or --test-set, not both")
    try:
        sets = (
            load_targets_file(args.targets)
            if args.targets
            else select_sets("all" if args.test_set is None else args.test_set)
        )
    except OmniqError as exc:
        raise OmniqError(f"--targets: {exc}" if args.targets else f"--test-set: {exc}") from None
    check_targets(sets, loaded.task)
    folder = None if args.no_log else run_folder(args.logdir, f"evaluate-{loaded.label}")
    results = []
    bars: list[tqdm] = []  # started by the first frame: a model that fails to load stays one line

    def progress(ended: int, done: int) -> None:
        if not bars:
            total = sum(len(s.targets) for s in sets)
            bars.append(tqdm(total=total, unit="target", desc=f"evaluate {loaded.label}"))
        bars[0].update(done + ended - bars[0].n)

    try:
        for test_set in sets:
            log = None if folder is None else evaluation_log(folder, metadata, test_set.name)
            done = sum(r.targets for r in results)
            results.append(
                evaluate(
                    loaded.controller,
                    test_set,
                    task=task,
                    model=args.model,
                    log=log,
                    seed=args.seed,
                    progress=None
                    if args.quiet or args.json
                    else lambda ended, done=done: progress(ended, done),
                )
            )
    finally:
        for bar in bars:
            bar.close()
    if args.json:
        print(json.dumps({"policy": args.policy, "sets": [r.as_dict() for r in results]}))
        return 0
    for r in results:
        missed = f", missed {list(r.missed)}" if r.missed else ""
        print(
            f"{r.name}: {r.elapsed_s:.2f} s, reached {r.reached}/{r.targets}{missed}; per target "
            + " ".join(f"{t:.2f}" for t in r.per_target_s)
        )
    if folder is not None:
        print(f"episode logs: {folder}")
    return 0


def add_evaluate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        parents=[model_option(), log_options(), fault_option(), ramp_option(None)],
        help="run a policy (or the oracle) through the test sets",
        description="Run a trained policy greedily (or the oracle) through test sets: the robot starts at rest "
        "at the origin facing +x; each target appears when the previous one is reached or missed (not "
        "reached within the per-target time limit). Reports elapsed time per set.",
    )
    p.add_argument("policy", help="a folder written by `omniq train`, or 'oracle'")
    p.add_argument("--test-set", default=None, help="1..4 or all (default all)")
    p.add_argument(
        "--targets",
        default=None,
        help='JSON file {"targets": [[x, y], ...]} in metres, world frame (instead of --test-set)',
    )
    p.add_argument("--blend", default=None, choices=BLEND_NAMES, help="override the policy's blend")
    p.add_argument(
        "--seed", type=SEED, default=0, help=f"seed of the sensor noise of --fault, in {SEED} (default 0)"
    )
    p.add_argument(
        "--target-time-limit",
        type=TARGET_TIME_LIMIT,
        default=None,
        metavar="SECONDS",
        help=f"seconds a target stays before it counts as missed, in {TARGET_TIME_LIMIT} (default: the "
        "limit of the policy's task; not the episode's time limit)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object (and no progress bar): per set its elapsed "
        "time, success, SPL and SCT (docs/measures.md: Scores that count failures)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_evaluate)


# -- targets ----------------------------------------------------------------------------------
def _cmd_targets(args: argparse.Namespace) -> int:
    from omniq.files import check_writable_file, strict_json, write_text
    from omniq.task.target_sets import draw_sets, sets_document

    out = check_writable_file(args.out)
    if out.exists() and not _is_targets_output(out):
        raise OmniqError(f"--out {out} exists and is not a file `omniq targets` wrote; choose another name")
    sets = draw_sets(args.sets, args.seed)
    write_text(out, strict_json(sets_document(sets, args.seed)) + "\n")
    if not args.quiet:
        print(f"{len(sets)} target sets (seed {args.seed}) -> {out}")
    return 0


def _is_targets_output(path: Path) -> bool:
    """Whether the regular file `path` is a targets file `omniq targets` wrote (its format field)."""
    from omniq.inputs import read_json
    from omniq.task.target_sets import is_sets_document

    try:
        return is_sets_document(read_json(path, "--out"))
    except OmniqError:
        return False


def add_targets(sub: argparse._SubParsersAction) -> None:
    from omniq.task.target_sets import MAX_LEG, MIN_LEG, TARGETS_PER_SET, WALL_MARGIN

    p = sub.add_parser(
        "targets",
        help="draw random target sets (the format --targets reads)",
        description=f"Draw target sets of {TARGETS_PER_SET} targets each: uniform in the 4 m x 4 m arena less "
        f"{WALL_MARGIN:g} m at its edge, each {MIN_LEG:g}-{MAX_LEG:g} m from the previous one (the first from "
        "the origin, where the robot starts). The same seed gives the same sets. omniq ships 16 sets of "
        "seed 1 (the study's) and 16 of seed 2 (validation) in omniq/data/generated_sets.json.",
    )
    p.add_argument("--sets", type=SET_COUNT, required=True, help=f"how many sets, in {SET_COUNT}")
    p.add_argument("--seed", type=SEED, default=0, help=f"seed of the draw, in {SEED} (default 0)")
    p.add_argument("--out", required=True, help="the JSON file to write (for evaluate --targets)")
    p.add_argument("--quiet", action="store_true", help="print nothing")
    p.set_defaults(run=_cmd_targets)


# -- policy-table -----------------------------------------------------------------------------
def _cmd_policy_table(args: argparse.Namespace) -> int:
    from omniq.task.policy_table import policy_table
    from omniq.task.training import load_policy

    policies = [load_policy(folder) for folder in args.policies]
    print(policy_table(policies))
    return 0


def add_policy_table(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "policy-table",
        help="print the greedy action per state of several policies (Tables V and VI)",
        description="Print, per fuzzified state, the greedy action of each policy side by side, like the "
        "paper's Tables V and VI (FIN for the goal state S1).",
    )
    p.add_argument("policies", nargs="+", help="folders written by `omniq train`")
    p.set_defaults(run=_cmd_policy_table)
