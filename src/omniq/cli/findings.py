"""`omniq findings`: regenerate the findings pages and the README's summary from findings/."""

from __future__ import annotations

import argparse
from pathlib import Path

from omniq.errors import OmniqError


def _cmd_findings(args: argparse.Namespace) -> int:
    from omniq.study.report.findings import drift, folder_problems, regenerate

    root = Path(args.root)
    if not (root / "docs" / "findings" / "findings.json").is_file():
        raise OmniqError(f"{root}: no docs/findings/findings.json (--root names the checkout)")
    problems = folder_problems(root)
    if args.check:
        problems += [d.problem for d in drift(root) if d.problem is not None]
        for line in problems:
            print(line)
        return 1 if problems else 0
    if problems:
        raise OmniqError(f"{problems[0]}" + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""))
    for line in regenerate(root):
        print(line)
    return 0


def add_findings(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "findings",
        help="regenerate every findings page and the README's findings summary from findings/",
        description="Fill docs/findings/_templates/<name>.md.in from findings/<name>/'s results file for "
        "every finding of docs/findings/findings.json whose results are shipped, give a finding that names its "
        "pre-registered plan and whose run is under way (findings/<name>/ with RUN.md and store/jobs, no results "
        "file yet) a page saying how many of the plan's jobs are stored, mark the others 'not regenerated', and rewrite the README's findings summary (docs/findings/index.md: How a finding is "
        "shipped). --check writes nothing: it prints what differs and exits 1 if anything does.",
    )
    p.add_argument("--root", default=".", help="the checkout (default: the working folder)")
    p.add_argument("--check", action="store_true", help="only say what differs from the shipped results")
    p.set_defaults(run=_cmd_findings)
