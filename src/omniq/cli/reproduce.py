"""`omniq reproduce`: the paper's study end to end."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from omniq.cli.common import (
    TARGET_TIME_LIMIT,
    backend_option,
    bounded,
    checkpoint_steps,
    chosen_backend,
    fault_option,
    model_option,
    parse_faults,
    ramp_option,
)
from omniq.cli.designs import add_plan_argument, load_design, with_design
from omniq.cli.study import (
    MAX_SEEDS,
    POWERED_SEEDS,
    STEPS,
    _describe_plan,
    _engine_options,
    _job_bar,
    default_workers,
    engine_options,
)
from omniq.files import strict_json

if TYPE_CHECKING:
    from omniq.sim.faults import Faults
    from omniq.study.design.plan import StudyPlan
    from omniq.study.design.study import StudyConfig


def _study_config(
    args: argparse.Namespace, faults: Faults, checkpoints: bool, study_plan: StudyPlan | None
) -> StudyConfig:
    """The study the command line asks for: every flag of reproduce mapped onto `StudyConfig`, here only."""
    from dataclasses import replace

    from omniq.cli.variants import at_best, only
    from omniq.errors import OmniqError
    from omniq.study.design.study import DEFAULT_SET, POWERED_SEEDS, QUICK_SEEDS, VARIANT_SETS, StudyConfig

    default_seeds = QUICK_SEEDS if args.quick else POWERED_SEEDS if args.variants == DEFAULT_SET else 5
    seeds = args.seeds if args.seeds is not None else default_seeds
    variants = VARIANT_SETS.get(args.variants, VARIANT_SETS[DEFAULT_SET])  # factorial: with_design's
    config = (
        StudyConfig.quick(seeds, variants=variants)
        if args.quick
        else StudyConfig(seeds=seeds, variants=variants)
    )
    config = replace(config, workers=default_workers(args), worlds=args.worlds)
    if args.blend_seeds is not None:
        config = replace(config, blend_seeds=args.blend_seeds)
    if args.grid_seeds is not None:
        config = replace(config, grid_seeds=args.grid_seeds)
    if study_plan is not None or args.variants == "factorial":
        config = with_design(config, args, study_plan)
    else:
        if args.only is not None:
            config = replace(config, variants=only(config.variants, args.only, args.variants))
        config = replace(
            config,
            checkpoint_every=args.checkpoint_every,
            checkpoint_at=args.checkpoint_at,
            budget_steps=args.budget_steps,
        )
        if args.checkpoint_sets is not None and not checkpoints:
            raise OmniqError("--checkpoint-sets needs --checkpoint-every or --checkpoint-at")
        config = replace(config, first_seed=args.first_seed)
    if args.checkpoint_sets is not None:
        config = replace(config, checkpoint_sets=args.checkpoint_sets)
    if args.tuned is not None:
        config = at_best(config, args.tuned)
    if args.generated_sets is not None:
        config = replace(config, generated_sets=args.generated_sets)
    task = replace(config.task, faults=faults, ramp=args.ramp)
    if args.target_time_limit is not None:
        task = replace(task, target_time_limit=args.target_time_limit)
    longer = (
        config.long_target_time_limit if args.long_target_time_limit is None else args.long_target_time_limit
    )
    if longer is not None and longer <= task.target_time_limit:
        longer = None  # nothing longer to run again at
    config = replace(config, model=args.model, log=not args.no_log, task=task, long_target_time_limit=longer)
    return replace(config, backend=chosen_backend(args))


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from omniq.errors import OmniqError
    from omniq.study.reproduce import check_output, plan, reproduce

    checkpoints = args.checkpoint_every is not None or args.checkpoint_at is not None
    if args.variants == "resolution" and (args.budget_steps is None or not checkpoints):
        raise OmniqError("--variants resolution needs --budget-steps and --checkpoint-every")
    if args.checkpoint_every is not None and args.checkpoint_at is not None:
        raise OmniqError("--checkpoint-every and --checkpoint-at exclude each other: give one")
    engine_options(args)
    _, store = check_output(args.out, args.store)
    study_plan = load_design(args)
    faults = parse_faults(args)
    config = _study_config(args, faults, checkpoints, study_plan)
    if args.dry_run:
        print(_describe_plan(plan(config.specs(), store), config.workers, config.model))
        return 0
    with _job_bar(len(config.specs()), "reproduce", args.quiet or args.json) as progress:
        options = engine_options(args, config.workers).with_progress(progress)
        out = reproduce(config, args.out, store=args.store, options=options, study_plan=study_plan)
    if args.json:
        print(strict_json(_summary(out), indent=None))
    else:
        print(f"report: {out / 'report.md'}, {out / 'report.html'}")
    return 0


def _summary(out: Path) -> dict[str, object]:
    """reproduce --json: where it wrote, and the engine's numbers at results.json's top level."""
    from omniq.study.reproduce import load_results

    results = load_results(out)
    engine = {k: v for k, v in results.items() if k not in ("analysis", "study", "planned")}
    paths = {"out": str(out), "report": str(out / "report.md"), "page": str(out / "report.html")}
    return {**paths, "results": str(out / "results.json"), **engine}


def _seed_arguments(p: argparse.ArgumentParser) -> None:
    """--seeds, --blend-seeds, --grid-seeds and --first-seed: which policies each variant trains."""
    seeds, some = bounded(int, 1, MAX_SEEDS), bounded(int, 0, MAX_SEEDS)
    p.add_argument(
        "--seeds",
        type=seeds,
        default=None,
        help=f"policies per main method, in {seeds} (default {POWERED_SEEDS} for the powered set, the count that "
        "decides a true SCT ratio of 1.20 with 80 %% power; 5, as in the paper, for the others; 3 with --quick)",
    )
    p.add_argument(
        "--blend-seeds",
        type=seeds,
        default=None,
        help=f"policies per other blend, in {seeds} (default 5, at most --seeds)",
    )
    p.add_argument(
        "--grid-seeds",
        type=some,
        default=None,
        help=f"policies per finer crisp grid, in {some} (default 1, at most --seeds; 0 leaves them out)",
    )
    p.add_argument(
        "--first-seed",
        type=bounded(int, 0, 10**6),
        default=0,
        metavar="S",
        help="every variant's seeds are S, S+1, ... (default 0): e.g. seeds that no tuning trial trained",
    )


def _test_set_arguments(p: argparse.ArgumentParser) -> None:
    """--generated-sets and the per-target time limits: what every policy runs."""
    p.add_argument(
        "--generated-sets",
        type=bounded(int, 0, 16),
        default=None,
        metavar="N",
        help="the first N of the 16 shipped generated test sets (omniq targets; seed 1) that every final policy "
        "also runs, without logs (default 16; 2 with --quick; 0 leaves them out)",
    )
    p.add_argument(
        "--target-time-limit",
        type=TARGET_TIME_LIMIT,
        default=None,
        metavar="SECONDS",
        help=f"seconds a target stays before it counts as missed, in {TARGET_TIME_LIMIT} (default 20, the "
        "paper's; not the episode's time limit)",
    )
    p.add_argument(
        "--long-target-time-limit",
        type=TARGET_TIME_LIMIT,
        default=None,
        metavar="SECONDS",
        help="the longer per-target limit at which the runs that missed a target are run again, to tell "
        "slowness from failure (default 60; 30 with --quick; a value not above --target-time-limit turns it off)",
    )


def _variant_arguments(p: argparse.ArgumentParser) -> None:
    """--variants, --only, --tuned and --plan: which variants, at which settings."""
    p.add_argument(
        "--variants",
        choices=("powered", "paper", "main", "resolution", "factorial"),
        default="powered",
        help="the variants: powered (default: conventional, fuzzy and fql, and the conventional tables executed "
        "with the fuzzy blend, conventional-exec-blend, and the fuzzy tables executed crisply, fuzzy-exec-crisp, "
        "which train nothing), paper (the main methods, the cross-execution variants, the blends and the finer "
        "crisp grids), main "
        "(conventional, fuzzy and fql alone) or resolution (crisp Q-learning on 16, 64 and 256 states and fuzzy on 16 and 64, each with --seeds "
        "seeds; needs --budget-steps and --checkpoint-every) or factorial (states 16/64/256 x actions 6/10/18 x crisp/fuzzy "
        "on random targets alone, tiles at 6 actions, the curriculum and a decaying learning rate at 16 states; "
        "--budget-steps default 100,000; log-spaced checkpoints of its own; issue 36)",
    )
    p.add_argument(
        "--only",
        default=None,
        metavar="NAMES",
        help="only these variants of the --variants set, comma-separated (e.g. crisp-256,fuzzy-16): their "
        "jobs are the same as in the whole set's study, so a later run of the whole set reuses them",
    )
    p.add_argument(
        "--tuned",
        default=None,
        metavar="TUNE_JSON",
        help="train each method `omniq tune` tuned at its best trial's Q-learning settings from this tune.json "
        "(the others at the defaults); the study's --budget-steps must be the tuning's",
    )
    add_plan_argument(p)


def _budget_arguments(p: argparse.ArgumentParser) -> None:
    """--checkpoint-every/-at/-sets and --budget-steps: how long each policy trains, how it is measured."""
    p.add_argument(
        "--checkpoint-every",
        type=STEPS,
        default=None,
        metavar="K",
        help=f"every policy measured on validation sets every K control steps of training, in {STEPS} "
        "(omniq train --checkpoint-every): the report's learning curves by experience",
    )
    p.add_argument(
        "--checkpoint-at",
        type=checkpoint_steps,
        default=None,
        metavar="STEPS",
        help="or every policy measured after these control steps of training, comma-separated and increasing "
        "(omniq train --checkpoint-at; e.g. log-spaced 500,1000,2000,4000): the first thousands of steps seen",
    )
    p.add_argument(
        "--checkpoint-sets",
        type=bounded(int, 1, 16),
        default=None,
        metavar="N",
        help="with --checkpoint-every: the first N of the 16 shipped validation sets each checkpoint runs "
        "(default 4; omniq train --checkpoint-sets)",
    )
    p.add_argument(
        "--budget-steps",
        type=STEPS,
        default=None,
        metavar="N",
        help=f"every policy trained for exactly N control steps, in {STEPS} (omniq train --budget-steps: "
        "the curriculum, then random-target episodes up to N)",
    )


def add_reproduce(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        parents=[model_option(), backend_option(), _engine_options("results"), fault_option(), ramp_option()],
        help="the paper's study end to end: tables, figures, statistics",
        description="The default study (--variants powered) answers the paper's question at the seeds that "
        f"decide a true fuzzy/conventional SCT ratio of 1.20 with 80 % power ({POWERED_SEEDS} a method): "
        "conventional, fuzzy and fql, their tables run by the other's rule (conventional-exec-blend, "
        "fuzzy-exec-crisp: no new training), and the oracle; --variants paper: the main methods, the two "
        "cross-execution variants, the other blends (--blend-seeds) and finer crisp grids (--grid-seeds). Each policy runs the 4 test sets (at "
        "the end of the curriculum and after the continuation, MCAP logs), the final one --generated-sets "
        "drawn sets, a miss again at --long-target-time-limit; report.md (SCT, SPL, success; Tables V-VIII; "
        "permutation tests and Welch intervals on per-seed scores with their size, coverage and minimum "
        "detectable effect measured at the study's seeds; smoothness, Holm), figures and results.json go "
        "into --out. A job store keeps every job: a rerun continues where it stopped (BENCHMARKS.md).",
    )
    _seed_arguments(p)
    _test_set_arguments(p)
    _variant_arguments(p)
    _budget_arguments(p)
    p.add_argument("--quick", action="store_true", help="a tiny configuration for a smoke test (minutes)")
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object (the paths, the engine's numbers) at the end",
    )
    p.set_defaults(run=_cmd_reproduce)
