"""Two or more `omniq reproduce` outputs side by side: per variant its SCT, success and SPL, its SCT
ratio to conventional Q-learning (the same study's), and its command variation per metre, each with
the study's own whole-policy 95 % interval ("n < 5" under 5 seeds). Used for the README's comparison
of every method at its tuned best against the shared defaults:

    omniq tune experiments/tune/at_best.json --out tune-at-best
    omniq reproduce --variants main --budget-steps 5000 --checkpoint-every 1000 --first-seed 100 \\
        --seeds 5 --out study-defaults
    omniq reproduce --variants main --budget-steps 5000 --checkpoint-every 1000 --first-seed 100 \\
        --seeds 5 --out study-at-best --tuned tune-at-best/tune.json
    python experiments/compare_studies.py defaults=study-defaults at-best=study-at-best

Each argument is LABEL=FOLDER (a folder holding results.json). Prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from omniq.study.analysis.statistics import Interval
from omniq.study.report.formatting import format_seeded_interval

COLUMNS = (
    "study",
    "variant",
    "seeds",
    "SCT",
    "success",
    "SPL",
    "SCT ratio to conventional",
    "command variation per m",
)


def _interval(data: dict | None) -> Interval | None:
    """An interval from results.json's {"point", "low", "high"} (None: not measured)."""
    return None if not data else Interval(data["point"], data["low"], data["high"])


def rows(label: str, results: dict) -> list[str]:
    """One markdown row per variant of one study's results.json."""
    analysis = results["analysis"]
    lines = []
    for name, v in analysis["variants"].items():
        seeds = 0 if name == "oracle" else v["seeds"]
        ratio = _interval(analysis["versus_conventional"].get(name, {}).get("sct_ratio"))
        variation = _interval(v["smoothness"].get("command_variation_per_m"))
        cells = [
            label,
            name,
            str(v["seeds"]) if seeds else "-",
            format_seeded_interval(_interval(v["sct"]), seeds),
            format_seeded_interval(_interval(v["success"]), seeds, 2),
            format_seeded_interval(_interval(v["spl"]), seeds),
            format_seeded_interval(ratio, seeds, 2) if ratio else "-",
            format_seeded_interval(variation, seeds, 2) if variation else "-",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("studies", nargs="+", metavar="LABEL=FOLDER", help="a label and a reproduce output")
    args = parser.parse_args(argv)
    table = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for item in args.studies:
        label, _, folder = item.partition("=")
        path = Path(folder) / "results.json"
        if not label or not path.is_file():
            print(
                f"{item}: give LABEL=FOLDER, FOLDER holding an omniq reproduce results.json", file=sys.stderr
            )
            return 2
        table += rows(label, json.loads(path.read_text()))
    print("\n".join(table))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
