"""`omniq reproduce` (the paper's study end to end) and `omniq sweep` (many small studies)."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache
from typing import TYPE_CHECKING

from omniq.cli.common import (
    TARGET_TIME_LIMIT,
    bounded,
    checkpoint_steps,
    fault_option,
    model_option,
    parse_faults,
    ramp_option,
)
from omniq.cli.designs import add_plan_argument, load_design, with_design

if TYPE_CHECKING:
    from omniq.study.reproduce import PlannedJob
    from omniq.study.run.engine import EngineOptions

MAX_SEEDS = 100  # policies per method: 100 seeds of every job is days of work already
WORKERS = bounded(int, 1, 256)
WORLDS = bounded(int, 1, 256)  # policy jobs a worker trains at once
STEPS = bounded(int, 1, 10**9)  # control steps (reproduce --checkpoint-every, --budget-steps)
# omniq.study.design.study.POWERED_SEEDS, for the help (the study is not imported at start-up; a
# test keeps the two equal)
POWERED_SEEDS = 12


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    """--workers, --engine and --address: what runs a study's, a sweep's or a tuning's jobs."""
    parser.add_argument(
        "--workers",
        type=WORKERS,
        default=None,
        help=f"worker processes, or Ray tasks in flight, in {WORKERS} (default: the CPU count)",
    )
    parser.add_argument(
        "--worlds",
        type=WORLDS,
        default=1,
        help=f"policy jobs each worker trains at once, in lockstep, in {WORLDS} (default 1: one at a time); "
        "a job's numbers do not depend on it",
    )
    parser.add_argument(
        "--engine",
        choices=("local", "ray"),
        default="local",
        help="local: a pool of worker processes on this machine (default); ray: Ray tasks (pip install "
        "-e '.[ray]'), on a private local Ray instance or the cluster --address names",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="with --engine ray: the Ray cluster to use (host:port, or auto for the one `ray start` "
        "started on this machine)",
    )


def engine_options(args: argparse.Namespace, workers: int | None = None) -> EngineOptions:
    """The engine options of the command line (--engine, --address, --worlds; `workers`, default --workers
    or the CPU count), checked: ConfigError for an engine that cannot run here."""
    import os

    from omniq.study.run.engine import EngineOptions

    workers = workers or args.workers or os.cpu_count() or 1
    options = EngineOptions(workers, args.engine, args.address, worlds=args.worlds)
    options.check()
    return options


def _engine_options(default_out: str) -> argparse.ArgumentParser:
    """Where a study writes, where its jobs are kept, and what runs them (reproduce and sweep)."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(
        "--out",
        default=default_out,
        help=f"output folder (default {default_out}/): the report, its JSON and figures, each replaced when "
        "the new one is complete, and the job store unless --store says otherwise",
    )
    parent.add_argument(
        "--store",
        default=None,
        help="job store to read finished jobs from and add new ones to (default <out>/store); several "
        "studies and sweeps may share one, on a shared filesystem for a cluster",
    )
    add_engine_arguments(parent)
    parent.add_argument(
        "--dry-run",
        action="store_true",
        help="print the jobs, how many the store already holds, and an estimate of the rest; run nothing",
    )
    parent.add_argument(
        "--no-log",
        action="store_true",
        help="write no episode logs (faster; the path smoothness measures need them and are left out)",
    )
    parent.add_argument("--quiet", action="store_true", help="no progress bar")
    return parent


@contextmanager
def _job_bar(total: int, desc: str, quiet: bool) -> Iterator[Callable[[int, int, str], None]]:
    """A progress bar over jobs that counts the reused ones."""
    from tqdm import tqdm

    with tqdm(total=total, unit="job", desc=desc, disable=quiet) as bar:
        reused = 0

        def progress(done: int, total: int, what: str) -> None:
            nonlocal reused
            reused += what.endswith("(reused)")
            bar.set_description(f"{desc} ({reused} reused)" if reused else desc)
            bar.set_postfix_str(what)
            bar.update(done - bar.n)

        yield progress


@cache
def _bare_rate(model: str | None) -> float:
    """The bare step rate of `model` (steps/s), measured once a command."""
    from omniq.sim.steprate import bare_step_rate

    return bare_step_rate(model, seconds=1.0)


def cost_estimate(steps: int, workers: int, model: str | None) -> str:
    """Every dry run's estimate of the jobs left to compute (reproduce, sweep, tune): `steps` physics
    steps, and the minutes they take at the bound (the bare step rate of `model`, on `workers` workers)."""
    rate = _bare_rate(model)
    return (
        f"about {steps / 1e6:.1f} M physics steps, {steps / (rate * workers) / 60:.1f} min at the bound "
        f"({rate:.0f} bare steps/s measured now x {workers} worker(s); a study runs at 0.6-0.9 of it)"
    )


def _describe_plan(jobs: list[PlannedJob], workers: int, model: str | None) -> str:
    """--dry-run's table: every job, whether it is stored, and the estimated cost of the rest."""
    lines = [f"{'job':<60} {'stored':>6} {'est. steps':>12}"]
    for job in jobs:
        lines.append(f"{job.job:<60} {'yes' if job.stored else 'no':>6} {job.estimated_steps:>12,}")
    missing = [j for j in jobs if not j.stored]
    steps = sum(j.estimated_steps for j in missing)
    lines.append(
        f"{len(jobs)} jobs, {len(jobs) - len(missing)} already in the store; {len(missing)} to compute: "
        + cost_estimate(steps, workers, model)
    )
    return "\n".join(lines)


# -- reproduce --------------------------------------------------------------------------------
def _cmd_reproduce(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from omniq.cli.variants import at_best, only
    from omniq.errors import OmniqError
    from omniq.study.design.study import DEFAULT_SET, POWERED_SEEDS, QUICK_SEEDS, VARIANT_SETS, StudyConfig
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
    default_seeds = QUICK_SEEDS if args.quick else POWERED_SEEDS if args.variants == DEFAULT_SET else 5
    seeds = args.seeds if args.seeds is not None else default_seeds
    variants = VARIANT_SETS.get(args.variants, VARIANT_SETS[DEFAULT_SET])  # factorial: with_design's
    config = (
        StudyConfig.quick(seeds, variants=variants)
        if args.quick
        else StudyConfig(seeds=seeds, variants=variants)
    )
    if args.workers:
        config = replace(config, workers=args.workers)
    config = replace(config, worlds=args.worlds)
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
    if args.dry_run:
        print(_describe_plan(plan(config.specs(), store), config.workers, config.model))
        return 0
    with _job_bar(len(config.specs()), "reproduce", args.quiet) as progress:
        options = engine_options(args, config.workers).with_progress(progress)
        out = reproduce(config, args.out, store=args.store, options=options, study_plan=study_plan)
    print(f"report: {out / 'report.md'}, {out / 'report.html'}")
    return 0


def add_reproduce(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        parents=[model_option(), _engine_options("results"), fault_option(), ramp_option()],
        help="the paper's study end to end: tables, figures, statistics",
        description="The default study (--variants powered) answers the paper's question at the seeds that "
        f"decide a true fuzzy/conventional SCT ratio of 1.20 with 80 % power ({POWERED_SEEDS} a method): "
        "conventional, fuzzy and fql, their tables run by the other's rule (conventional-exec-blend, "
        "fuzzy-exec-crisp: no new training), and the oracle; --variants paper: the main methods, the other "
        "blends (--blend-seeds) and finer crisp grids (--grid-seeds). Each policy runs the 4 test sets (at "
        "the end of the curriculum and after the continuation, MCAP logs), the final one --generated-sets "
        "drawn sets, a miss again at --long-target-time-limit; report.md (SCT, SPL, success; Tables V-VIII; "
        "permutation tests and Welch intervals on per-seed scores with their size, coverage and minimum "
        "detectable effect measured at the study's seeds; smoothness, Holm), figures and results.json go "
        "into --out. A job store keeps every job: a rerun continues where it stopped (BENCHMARKS.md).",
    )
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
    p.add_argument(
        "--variants",
        choices=("powered", "paper", "main", "resolution", "factorial"),
        default="powered",
        help="the variants: powered (default: conventional, fuzzy and fql, and the conventional tables executed "
        "with the fuzzy blend, conventional-exec-blend, and the fuzzy tables executed crisply, fuzzy-exec-crisp, "
        "which train nothing), paper (the main methods, the blends and the finer crisp grids), main "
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
    p.add_argument(
        "--first-seed",
        type=bounded(int, 0, 10**6),
        default=0,
        metavar="S",
        help="every variant's seeds are S, S+1, ... (default 0): e.g. seeds that no tuning trial trained",
    )
    p.add_argument(
        "--tuned",
        default=None,
        metavar="TUNE_JSON",
        help="train each method `omniq tune` tuned at its best trial's Q-learning settings from this tune.json "
        "(the others at the defaults); the study's --budget-steps must be the tuning's",
    )
    add_plan_argument(p)
    p.add_argument("--quick", action="store_true", help="a tiny configuration for a smoke test (minutes)")
    p.set_defaults(run=_cmd_reproduce)


# -- sweep ------------------------------------------------------------------------------------
def _cmd_sweep(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from omniq.study.design.sweep import load_sweep
    from omniq.study.report.sweep import write_sweep
    from omniq.study.reproduce import check_output, plan, study_output
    from omniq.study.sweeping import SWEEP_OUTPUT, run_sweep

    options = engine_options(args)
    _, store = check_output(args.out, args.store, SWEEP_OUTPUT)
    spec = load_sweep(args.spec, args.model)
    if args.ramp is not None:
        spec = replace(spec, fixed={**spec.fixed, "ramp": args.ramp})
    if args.no_log:
        spec = replace(spec, log=False)
    specs = spec.all_specs()
    if args.dry_run:
        print(_describe_plan(plan(specs, store), options.workers, spec.model))
        return 0
    with _job_bar(len({s.key for s in specs}), f"sweep {spec.name}", args.quiet) as progress:
        with study_output(args.out, args.store, SWEEP_OUTPUT) as (out, jobs):
            results = run_sweep(spec, jobs, options.with_progress(progress))
            write_sweep(results, out)
    print(f"sweep: {out / 'sweep.md'}")
    return 0


def add_sweep(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        parents=[model_option(), _engine_options("sweep"), ramp_option(None)],
        help="many small studies over a grid of settings and faults",
        description="Run the sweep SPEC describes (JSON, or TOML on Python 3.11+): per cell of its grids a "
        "study of its methods and seeds, every job through the job store (an interrupted sweep resumes; "
        "cells an earlier sweep or study computed are reused), and write sweep.json, sweep.md (a table per "
        "grid: per method the normalised score, success rate and the ratio to conventional Q-learning with "
        "its interval) and a figure per swept pair. Shipped specs: experiments/sweeps/.",
    )
    p.add_argument("spec", help="the sweep spec file (docs/long-studies.md: Sweeps)")
    p.set_defaults(run=_cmd_sweep)
