"""What the study commands share (the engine options, the job bar, the dry-run estimate) and `omniq sweep`
(many small studies); `omniq reproduce` is in cli/reproduce.py."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache
from typing import TYPE_CHECKING

from omniq.cli.common import (
    backend_option,
    bounded,
    chosen_backend,
    model_option,
    ramp_option,
)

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
        help=f"worker processes, or Ray tasks in flight, in {WORKERS} (default: the CPU count; 1 with --device cuda)",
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


def default_workers(args: argparse.Namespace) -> int:
    """--workers where given; else one on a GPU (`--device cuda`: one CUDA context steps a batch of
    worlds, more processes would only share the device) and the CPU count on the CPU."""
    import os

    if args.workers:
        return args.workers
    if chosen_backend(args).device == "cuda":
        return 1
    return os.cpu_count() or 1


def engine_options(args: argparse.Namespace, workers: int | None = None) -> EngineOptions:
    """The engine options of the command line (--engine, --address, --worlds; `workers`, default
    `default_workers`), checked: ConfigError for an engine that cannot run here."""
    from omniq.study.run.engine import EngineOptions

    workers = workers or default_workers(args)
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
    lines = [f"{'job':<60} {'stored':>6} {'est. steps':>12}  backend"]
    for job in jobs:
        stored = "yes" if job.stored else "no"
        lines.append(f"{job.job:<60} {stored:>6} {job.estimated_steps:>12,}  {job.backend}")
    missing = [j for j in jobs if not j.stored]
    steps = sum(j.estimated_steps for j in missing)
    lines.append(
        f"{len(jobs)} jobs, {len(jobs) - len(missing)} already in the store; {len(missing)} to compute: "
        + cost_estimate(steps, workers, model)
    )
    if any(job.backend != "c" for job in jobs):
        lines.append(WARP_ESTIMATE)
    return "\n".join(lines)


WARP_ESTIMATE = (
    "(the estimate is at MuJoCo C's bare rate: MuJoCo Warp's speed is its device's, "
    "omniq bench --backend warp --device DEVICE --worlds K measures it)"
)


# -- sweep ------------------------------------------------------------------------------------
def _cmd_sweep(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from omniq.study.design.sweep import load_sweep
    from omniq.study.report.sweep import write_sweep
    from omniq.study.reproduce import check_output, plan, study_output
    from omniq.study.sweeping import SWEEP_OUTPUT, computing_sweep, run_sweep

    options = engine_options(args)
    _, store = check_output(args.out, args.store, SWEEP_OUTPUT)
    spec = load_sweep(args.spec, args.model)
    if args.ramp is not None:
        spec = replace(spec, fixed={**spec.fixed, "ramp": args.ramp})
    if args.no_log:
        spec = replace(spec, log=False)
    spec = replace(spec, backend=chosen_backend(args))
    specs = spec.all_specs()
    if args.dry_run:
        print(_describe_plan(plan(specs, store), options.workers, spec.model))
        return 0
    with _job_bar(len({s.key for s in specs}), f"sweep {spec.name}", args.quiet) as progress:
        with study_output(args.out, args.store, SWEEP_OUTPUT) as (out, jobs):
            earlier = computing_sweep(out, spec)  # before sweep.json is replaced
            results = run_sweep(spec, jobs, options.with_progress(progress), earlier)
            write_sweep(results, out)
    print(f"sweep: {out / 'sweep.md'}")
    return 0


def add_sweep(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        parents=[model_option(), backend_option(), _engine_options("sweep"), ramp_option(None)],
        help="many small studies over a grid of settings and faults",
        description="Run the sweep SPEC describes (JSON, or TOML on Python 3.11+): per cell of its grids a "
        "study of its methods and seeds, every job through the job store (an interrupted sweep resumes; "
        "cells an earlier sweep or study computed are reused), and write sweep.json, sweep.md (a table per "
        "grid: per method the normalised score, success rate and the ratio to conventional Q-learning with "
        "its interval) and a figure per swept pair. Shipped specs: experiments/sweeps/.",
    )
    p.add_argument("spec", help="the sweep spec file (docs/long-studies.md: Sweeps)")
    p.set_defaults(run=_cmd_sweep)
