"""`omniq reproduce`: the paper's study end to end."""

from __future__ import annotations

import argparse

from omniq.cli.common import bounded, model_option

MAX_SEEDS = 100  # policies per method: 100 seeds of every job is days of work already


# -- reproduce --------------------------------------------------------------------------------
def _cmd_reproduce(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from omniq.study.jobs import StudyConfig
    from omniq.study.reproduce import check_output, reproduce

    check_output(args.out)
    seeds = args.seeds if args.seeds is not None else (1 if args.quick else 5)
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
        "smoothness), figures and results.json into --out. The defaults take 10-30 minutes on 2 cores, depending on the machine (BENCHMARKS.md).",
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
    p.add_argument("--out", default="results", help="output folder (default results/; replaced when done)")
    p.add_argument(
        "--workers",
        type=workers,
        default=None,
        help=f"worker processes, in {workers} (default: the CPU count)",
    )
    p.add_argument("--quick", action="store_true", help="a tiny configuration for a smoke test (minutes)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_reproduce)
