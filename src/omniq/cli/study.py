"""`omniq reproduce`: the paper's study end to end."""

from __future__ import annotations

import argparse

from omniq.cli.common import bounded, model_option

MAX_SEEDS = 100  # policies per method: 100 seeds of every job is days of work already


# -- reproduce --------------------------------------------------------------------------------
def _cmd_reproduce(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from omniq.study.engine import check_engine
    from omniq.study.jobs import StudyConfig
    from omniq.study.reproduce import check_output, plan, reproduce

    check_engine(args.engine, args.address)
    _, store = check_output(args.out, args.store)
    seeds = args.seeds if args.seeds is not None else (1 if args.quick else 5)
    config = StudyConfig.quick(seeds) if args.quick else StudyConfig(seeds=seeds)
    if args.workers:
        config = replace(config, workers=args.workers)
    if args.blend_seeds is not None:
        config = replace(config, blend_seeds=args.blend_seeds)
    if args.grid_seeds is not None:
        config = replace(config, grid_seeds=args.grid_seeds)
    config = replace(config, model=args.model, log=not args.no_log)
    if args.dry_run:
        print(_describe_plan(plan(config, store), config.workers, config.model))
        return 0
    total = len(config.specs())
    with tqdm(total=total, unit="job", desc="reproduce", disable=args.quiet) as bar:
        reused = 0

        def progress(done: int, total: int, what: str) -> None:
            nonlocal reused
            reused += what.endswith("(reused)")
            bar.set_description(f"reproduce ({reused} reused)" if reused else "reproduce")
            bar.set_postfix_str(what)
            bar.update(done - bar.n)

        out = reproduce(
            config, args.out, progress, store=args.store, engine=args.engine, address=args.address
        )
    print(f"report: {out / 'report.md'}")
    return 0


def _describe_plan(jobs: list[dict], workers: int, model: str | None) -> str:
    """--dry-run's table: every job, whether it is stored, and the estimated cost of the rest."""
    from omniq.sim.steprate import bare_step_rate

    rate = bare_step_rate(model, seconds=1.0)
    lines = [f"{'job':<48} {'stored':>6} {'est. steps':>12}"]
    for job in jobs:
        lines.append(f"{job['job']:<48} {'yes' if job['stored'] else 'no':>6} {job['estimated_steps']:>12,}")
    missing = [j for j in jobs if not j["stored"]]
    steps = sum(j["estimated_steps"] for j in missing)
    lines.append(
        f"{len(jobs)} jobs, {len(jobs) - len(missing)} already in the store; {len(missing)} to compute: "
        f"about {steps / 1e6:.1f} M physics steps, {steps / (rate * workers) / 60:.1f} min at the bound "
        f"({rate:.0f} bare steps/s measured now x {workers} worker(s); a study runs at 0.6-0.9 of it)"
    )
    return "\n".join(lines)


def add_reproduce(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        parents=[model_option()],
        help="the paper's study end to end: tables, figures, statistics",
        description="Train --seeds policies per method (conventional, fuzzy, fql, fixed-speed blend), "
        "--blend-seeds of the other blends of the weighted action (fuzzy and fql literal, fuzzy max-component) "
        "and --grid-seeds of conventional Q-learning on finer crisp grids of 64 and 256 states; evaluate each on "
        "the 4 test sets with MCAP logs, run the oracle, and write report.md (Tables V-VIII beside the paper's "
        "numbers, IQM with stratified bootstrap intervals, probability of improvement, success rates, "
        "smoothness), figures and results.json into --out. Every job is kept in a job store: a rerun of the same "
        "command reuses finished jobs, so an interrupted study continues where it stopped. The defaults take "
        "10-30 minutes on 2 cores, depending on the machine (BENCHMARKS.md).",
    )
    seeds, some, workers = bounded(int, 1, MAX_SEEDS), bounded(int, 0, MAX_SEEDS), bounded(int, 1, 256)
    p.add_argument(
        "--seeds",
        type=seeds,
        default=None,
        help=f"policies per main method, in {seeds} (default 5, as in the paper; 1 with --quick)",
    )
    p.add_argument(
        "--blend-seeds",
        type=seeds,
        default=None,
        help=f"policies per other blend, in {seeds} (default 2, at most --seeds)",
    )
    p.add_argument(
        "--grid-seeds",
        type=some,
        default=None,
        help=f"policies per finer crisp grid, in {some} (default 1, at most --seeds; 0 leaves them out)",
    )
    p.add_argument(
        "--out",
        default="results",
        help="output folder (default results/): report.md, results.json and figures, each replaced when "
        "the new one is complete, and the job store unless --store says otherwise",
    )
    p.add_argument(
        "--store",
        default=None,
        help="job store to read finished jobs from and add new ones to (default <out>/store); several "
        "studies and sweeps may share one, on a shared filesystem for a cluster",
    )
    p.add_argument(
        "--workers",
        type=workers,
        default=None,
        help=f"worker processes, or Ray tasks in flight, in {workers} (default: the CPU count)",
    )
    p.add_argument(
        "--engine",
        choices=("local", "ray"),
        default="local",
        help="local: a pool of worker processes on this machine (default); ray: Ray tasks (pip install "
        "-e '.[ray]'), on a private local Ray instance or the cluster --address names",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --engine ray: the Ray cluster to use (host:port, or auto for the one `ray start` "
        "started on this machine)",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the jobs, how many the store already holds, and an estimate of the rest; run nothing",
    )
    p.add_argument(
        "--no-log",
        action="store_true",
        help="write no episode logs (faster; the path smoothness measures need them and are left out)",
    )
    p.add_argument("--quick", action="store_true", help="a tiny configuration for a smoke test (minutes)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_reproduce)
