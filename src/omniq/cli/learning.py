"""`omniq evaluate`, `omniq policy-table` and `omniq targets`: one policy, or its targets (`omniq train`:
cli/train.py)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from omniq.cli.common import (
    SEED,
    TARGET_TIME_LIMIT,
    Deprecated,
    backend_option,
    bounded,
    check_logdir,
    fault_option,
    log_options,
    model_option,
    parse_faults,
    ramp_option,
)
from omniq.errors import OmniqError
from omniq.learning.agents import BLEND_NAMES
from omniq.sim.backends import backend_record  # light: no mujoco, no warp
from omniq.task.target_sets import MAX_SETS

SET_COUNT = bounded(int, 1, MAX_SETS)  # omniq targets --sets: as many as a file --targets reads


# -- evaluate ---------------------------------------------------------------------------------
def _evaluation_sets(args: argparse.Namespace, task) -> list:  # -> list[TestSet] (imported late)
    """The sets of --targets or --test-set (default all four), checked against the policy's arena."""
    from omniq.task.evaluation import check_targets, load_targets_file, select_sets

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
    check_targets(sets, task)
    return sets


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from omniq.logs.recording import evaluation_log, run_folder
    from omniq.task.evaluation import evaluate, load_controller

    faults = parse_faults(args)  # evaluated under these, whatever the policy was trained under
    check_logdir(args)
    loaded = load_controller(args.policy, args.blend)
    task = replace(loaded.task, faults=faults)
    if args.ramp is not None:
        task = replace(task, ramp=args.ramp)
    if args.target_time_limit is not None:
        task = replace(task, target_time_limit=args.target_time_limit)
    metadata = {**loaded.metadata, "faults": faults.to_dict(), "noise_seed": args.seed, **backend_record()}
    sets = _evaluation_sets(args, loaded.task)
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
        parents=[model_option(), backend_option(), log_options(), fault_option(), ramp_option(None)],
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
        "--noise-seed",
        dest="seed",
        type=SEED,
        default=0,
        help=f"seed of the sensor noise of --fault, in {SEED} (default 0)",
    )
    p.add_argument("--seed", dest="seed", type=SEED, action=Deprecated, new="--noise-seed")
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
    sets = draw_sets(args.sets, args.draw_seed)
    write_text(out, strict_json(sets_document(sets, args.draw_seed)) + "\n")
    if args.json:
        print(strict_json({"sets": len(sets), "seed": args.draw_seed, "out": str(out)}, indent=None))
    elif not args.silent:
        print(f"{len(sets)} target sets (seed {args.draw_seed}) -> {out}")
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
    p.add_argument("--draw-seed", type=SEED, default=0, help=f"seed of the draw, in {SEED} (default 0)")
    p.add_argument("--seed", dest="draw_seed", type=SEED, action=Deprecated, new="--draw-seed")
    p.add_argument("--out", required=True, help="the JSON file to write (for evaluate --targets)")
    p.add_argument("--silent", action="store_true", help="print nothing on success")
    p.add_argument("--quiet", dest="silent", action=Deprecated, new="--silent", nargs=0, const=True)
    p.add_argument(
        "--json", action="store_true", help="print one JSON object (sets, seed, out) instead of text"
    )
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
