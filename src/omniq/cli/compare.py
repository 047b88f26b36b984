"""`omniq compare`: studies side by side, or pairs of variants within one study (Holm-corrected)."""

from __future__ import annotations

import argparse
from pathlib import Path

from omniq.errors import OmniqError
from omniq.files import strict_json


def _labelled(item: str) -> tuple[str, str]:
    """LABEL=FOLDER, or FOLDER alone (labelled by its name)."""
    label, sep, folder = item.partition("=")
    if not sep:
        return Path(item).name or item, item
    if not label or not folder:
        raise OmniqError(f"{item!r}: give LABEL=FOLDER or FOLDER")
    return label, folder


def _pairs(args: argparse.Namespace) -> list[tuple[str, str]]:
    if len(args.studies) != 1:
        raise OmniqError(
            f"--pairs compares variants within one study: name one folder, got {len(args.studies)}"
        )
    if len(args.pairs) % 2:
        raise OmniqError(f"--pairs come in pairs (A B ...), got {len(args.pairs)} names")
    return list(zip(args.pairs[::2], args.pairs[1::2]))


def _cmd_compare(args: argparse.Namespace) -> int:
    from omniq.study.analysis.comparison import study_variants
    from omniq.study.analysis.contrasts import check_pairs, contrast_variants
    from omniq.study.report.compare import contrast_tables, studies_table
    from omniq.study.reproduce import load_results, load_study

    studies = [_labelled(item) for item in args.studies]
    if args.pairs is not None:
        pairs, folder = _pairs(args), studies[0][1]
        record = load_study(folder)
        problem = check_pairs(record, pairs)
        if problem is not None:
            raise OmniqError(f"{Path(folder) / 'results.json'}: {problem}")
        found = contrast_variants(record, pairs)
        out = found.to_dict() if args.json else contrast_tables(found)
    else:
        results = [(label, folder, load_results(folder)) for label, folder in studies]
        rows = [
            r
            for label, folder, data in results
            for r in study_variants(label, data, f"{folder}/results.json")
        ]
        out = [r.to_dict() for r in rows] if args.json else studies_table(rows)
    print(strict_json(out, indent=None) if args.json else "\n".join(out))
    return 0


def add_compare(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compare",
        help="studies side by side, or pairs of variants of one study with the Holm correction",
        description="With one or more `omniq reproduce` outputs: per variant of each its SCT, success, SPL, "
        "SCT ratio to the same study's conventional Q-learning and command variation per metre, each with "
        "the study's own whole-policy 95 % interval ('n < 5' under 5 seeds). With --pairs A B ... and one "
        "output: A minus B on seven measures (test SCT, final, mean, late and worst validation score, "
        "control steps to success 0.9, censored at the budget, and command variation per metre), each with "
        "a Welch 95 % interval over seeds and a two-sided permutation p-value, Holm-adjusted over every "
        "pair's measures.",
    )
    p.add_argument(
        "studies", nargs="+", metavar="[LABEL=]FOLDER", help="an omniq reproduce output (with results.json)"
    )
    p.add_argument(
        "--pairs",
        nargs="+",
        metavar="A B",
        help="pairs of variants of the one study: each A against its B (the reference)",
    )
    p.add_argument("--json", action="store_true", help="print a JSON array instead of markdown tables")
    p.set_defaults(run=_cmd_compare)
