"""`omniq train`: one policy, trained with the paper's curriculum."""

from __future__ import annotations

import argparse
import json

from omniq import inputs
from omniq.cli.common import (
    MAX_EPISODES,
    SEED,
    Bounded,
    backend_option,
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

CHECKPOINT_EVERY = bounded(int, 1, 10**9)  # control steps between checkpoints (train --checkpoint-every)
CHECKPOINT_SETS = bounded(int, 1, 16)  # validation sets per checkpoint (train --checkpoint-sets)
BUDGET_STEPS = Bounded.of(inputs.BUDGET_STEPS)  # control steps of the whole training (train --budget-steps)


def _cmd_train(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from omniq.logs.recording import run_folder, training_log_factory
    from omniq.sim.physics import OmniPhysics
    from omniq.task.env import TaskConfig
    from omniq.task.trainer import train
    from omniq.task.training import POLICY_OUTPUT, save_policy, training_metadata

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
    config = _training_config(args, task)
    log_factory = None
    if not args.no_log:
        folder = run_folder(args.logdir, f"train-{args.method}-seed{args.seed}")
        log_factory = training_log_factory(folder, training_metadata(config))

    with tqdm(
        total=config.max_episodes + config.continuation_episodes if config.budget_steps is None else None,
        unit="episode",
        desc=f"train {args.method} seed {args.seed}",
        disable=args.quiet or args.json,
    ) as bar:

        def progress(done: int, total: int) -> None:
            bar.update(done - bar.n)

        with output_lock(args.out):
            result = train(config, progress=progress, log_factory=log_factory)
            bar.total = result.episodes
            bar.refresh()
            out = save_policy(result, args.out)
    _print_training(args, config, result, out, None if args.no_log else folder)
    return 0


def _training_config(args: argparse.Namespace, task):  # -> TrainingConfig (imported late)
    """The training the command line asks for."""
    from dataclasses import replace

    from omniq.task.training import TrainingConfig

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
    return config


def _print_training(args: argparse.Namespace, config, result, out, logs) -> None:
    """What train did, as lines or (--json) one object: its episodes, why it ended, where it wrote."""
    state = "converged" if result.converged else "hit the episode cap"
    curriculum = sum(h.phase == "curriculum" for h in result.history)
    if not result.converged and curriculum < config.max_episodes:
        state = "the budget ended it"
    steps = sum(h.steps for h in result.history)
    if args.json:
        curve = None if result.curve is None else [p.as_dict() for p in result.curve]
        done = {
            "method": args.method,
            "seed": args.seed,
            "episodes": result.episodes,
            "sweeps": result.sweeps,
        }
        done |= {
            "ended": state,
            "control_steps": steps,
            "wall_time_s": result.wall_time_s,
            "policy": str(out),
        }
        print(json.dumps({**done, "curve": curve, "logs": None if logs is None else str(logs)}))
        return
    budget = "" if config.budget_steps is None else f", {steps} control steps"
    print(
        f"{args.method} seed {args.seed}: {result.episodes} episodes, {result.sweeps} curriculum sweeps "
        f"({state}){budget}, {result.wall_time_s:.1f} s -> {out}"
    )
    if result.curve is not None:
        last = f", the last: score {result.curve[-1].score:.3f}" if result.curve else ""
        print(
            f"{len(result.curve)} checkpoints ({result.checkpoint_steps} physics steps){last} -> {out}/curve.json"
        )
    if logs is not None:
        print(f"episode logs: {logs}")


def _budget_arguments(p: argparse.ArgumentParser) -> None:
    """train's --checkpoint-every/-at/-sets and --budget-steps."""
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


def add_train(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        parents=[model_option(), backend_option(), log_options(), fault_option(), ramp_option()],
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
        "--seed",
        type=SEED,
        default=0,
        help=f"the training seed (its draws, sensor noise included), in {SEED} (default 0)",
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
    _budget_arguments(p)
    p.add_argument(
        "--json", action="store_true", help="print one JSON object (the curve's points too) instead of text"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_train)
