"""`omniq train`, `omniq evaluate` and `omniq policy-table`: one policy at a time."""

from __future__ import annotations

import argparse
import json

from omniq.cli.common import (
    MAX_EPISODES,
    SEED,
    bounded,
    check_logdir,
    fault_option,
    log_options,
    model_option,
    parse_faults,
)
from omniq.errors import OmniqError
from omniq.files import check_replaceable_dir, output_lock
from omniq.learning.agents import BLEND_NAMES, METHOD_NAMES


# -- train ------------------------------------------------------------------------------------
def _cmd_train(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from omniq.logs.recording import run_folder, training_log_factory
    from omniq.sim.physics import OmniPhysics
    from omniq.task.env import TaskConfig
    from omniq.task.training import TrainingConfig, save_policy, train, training_metadata

    task = TaskConfig(faults=parse_faults(args))
    check_replaceable_dir(args.out)
    check_logdir(args)
    OmniPhysics.load(args.model, faults=task.faults)  # an unusable model is refused before any work
    config = TrainingConfig(method=args.method, seed=args.seed, blend=args.blend, model=args.model, task=task)
    if args.episodes is not None:
        config = replace(config, max_episodes=args.episodes)
    if args.continuation is not None:
        config = replace(config, continuation_episodes=args.continuation)
    log_factory = None
    if not args.no_log:
        folder = run_folder(args.logdir, f"train-{args.method}-seed{args.seed}")
        log_factory = training_log_factory(folder, training_metadata(config))

    with tqdm(
        total=config.max_episodes + config.continuation_episodes,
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
    print(
        f"{args.method} seed {args.seed}: {result.episodes} episodes, {result.sweeps} curriculum sweeps "
        f"({state}), {result.wall_time_s:.1f} s -> {out}"
    )
    if not args.no_log:
        print(f"episode logs: {folder}")
    return 0


def add_train(sub: argparse._SubParsersAction) -> None:

    p = sub.add_parser(
        "train",
        parents=[model_option(), log_options(), fault_option()],
        help="train one policy with the paper's curriculum",
        description="Train a policy with the paper's curriculum (the target placed in one state relative to "
        "the robot until reached, then the next; until a sweep reaches every state's target on the first "
        "try, or the episode cap), then an optional continuation on random targets. Writes q_table.npz "
        "and policy.json into --out. The same seed gives the identical Q table.",
    )
    p.add_argument("--method", required=True, choices=METHOD_NAMES, help="learner")
    p.add_argument(
        "--seed", type=SEED, default=0, help=f"random seed, sensor noise included, in {SEED} (default 0)"
    )
    p.add_argument("--out", required=True, help="folder for q_table.npz and policy.json")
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
    metadata = {**loaded.metadata, "faults": faults.to_dict(), "noise_seed": args.seed}
    if args.targets and args.test_set is not None:
        raise OmniqError("give either --targets or --test-set, not both")
    try:
        sets = load_targets_file(args.targets) if args.targets else select_sets(args.test_set or "all")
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
        parents=[model_option(), log_options(), fault_option()],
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
    p.add_argument("--json", action="store_true", help="print one JSON object (and no progress bar)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_evaluate)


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
