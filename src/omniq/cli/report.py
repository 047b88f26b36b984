"""`omniq report`: a study's report re-rendered from its results.json (no training, no physics)."""

from __future__ import annotations

import argparse


def _cmd_report(args: argparse.Namespace) -> int:
    from omniq.study.reproduce import check_report_output, load_study, report

    load_study(args.dir)  # a bad folder is refused before anything is written
    check_report_output(args.out or args.dir)
    out, rendered = report(args.dir, args.out, video=args.video)
    for note in rendered.notes:
        print(f"omniq: {note}")
    print(f"report: {out / 'report.md'}, {out / 'report.html'} ({len(rendered.figures)} figures)")
    return 0


def add_report(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "report",
        help="re-render a study's report (report.md, report.html, figures) from its results.json",
        description="Re-render the report of the study in DIR (an `omniq reproduce --out` folder, or a "
        "findings folder): the figures, report.md and report.html, from its results.json and the records it "
        "holds, with no training and no physics (the analysis is recomputed from the records by this omniq). "
        "The trajectory figures and the side-by-side video need the study's MCAP logs (in its store); "
        "without them it says which it cannot draw.",
    )
    p.add_argument("dir", metavar="DIR", help="the study's folder, holding its results.json")
    p.add_argument(
        "--out",
        default=None,
        metavar="OUT",
        help="where to write the report (default: DIR itself, replacing its report files; another folder "
        "also gets a copy of results.json)",
    )
    p.add_argument(
        "--video",
        action="store_true",
        help="also render the side-by-side video of conventional and fuzzy on the first test set from the "
        "logs (about a CPU minute; without it an existing video in OUT is linked)",
    )
    p.set_defaults(run=_cmd_report)
