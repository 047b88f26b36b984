"""Pairs of variants of one `omniq reproduce` output against each other: A minus B on the test-set
SCT, the final validation score, the area under the learning curve, the mean validation score over
the last quarter of the checkpoints and the worst one of their second half (how steady the greedy
policy stays while it keeps learning: the last checkpoint alone can fall in a dip), the experience
to validation success 0.9 and the command variation per metre. Each difference of mean per-seed
values has Welch's t 95 % interval and a two-sided permutation p-value (the seed is the unit;
`omniq.study.analysis.inference`, as the report's), Holm-adjusted; the seven measures of all the
named pairs together make one family. Where that family cannot reach 0.05 at its seeds (the exact
test's smallest p-value, 2/252 at 5 seeds a side, times the family's size above 0.05) it says so
in one line and prints no p-values. Used for the README's resolution study (5 pairs, a family of 35):

    omniq reproduce --variants resolution --seeds 5 --budget-steps 200000 \\
        --checkpoint-every 10000 --workers 2 --out study-resolution
    python experiments/contrast_variants.py study-resolution fuzzy-16 crisp-256 \\
        fuzzy-16 crisp-16 fuzzy-64 crisp-64 fuzzy-16 fuzzy-64 crisp-256 crisp-16

A seed that never reaches success 0.9 counts at the budget (censored, as in the report's learning
curves). Under 5 seeds a side it prints the differences without intervals. Prints markdown tables.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from omniq.study.analysis import inference as inf
from omniq.study.analysis.curves import LATE_SHARE, first_crossing, late_window
from omniq.study.analysis.resampling import holm
from omniq.study.analysis.scores import set_matrix
from omniq.study.analysis.smoothness import THRESHOLD_FREE
from omniq.study.base.records import JobRecord, SetRecord, StudyRecord

MIN_SEEDS = 5
SUCCESS = 0.9


def _steps_to_success(run: JobRecord) -> float:
    curve = run.training.curve
    steps = [point.control_steps for point in curve]
    reached = first_crossing(np.array([point.success for point in curve]), steps, SUCCESS)
    return min(reached, float(steps[-1]))  # censored at the budget, as in the report's curves


def _scores(run: JobRecord) -> list[float]:
    return [point.score for point in run.training.curve]


def _late(scores: list[float], share: float) -> np.ndarray:
    """The last `share` of the checkpoints (at least one), as the report's late score takes them."""
    return late_window(np.array([scores]), share)


def _per_seed(value: Callable[[JobRecord], float]) -> Callable[[list[JobRecord]], np.ndarray]:
    return lambda runs: np.array([[value(r)] for r in runs], dtype=float)


_VARIATION = next(m for m in THRESHOLD_FREE if m.key == "command_variation_per_m")


def _variation(record: SetRecord) -> float:
    value = _VARIATION.value(record)  # over the reached legs; None where no leg was reached
    return float("nan") if value is None else value


MEASURES: dict[str, Callable[[list[JobRecord]], np.ndarray]] = {
    "SCT on the test sets": lambda runs: set_matrix(runs, lambda s: s.sct),
    "final validation score": _per_seed(lambda r: r.training.curve[-1].score),
    "AUC (validation score)": _per_seed(lambda r: float(np.mean(_scores(r)))),
    "late validation score (last quarter)": _per_seed(
        lambda r: float(np.mean(_late(_scores(r), LATE_SHARE)))
    ),
    "worst validation score (second half)": _per_seed(lambda r: float(np.min(_late(_scores(r), 0.5)))),
    "control steps to success 0.9": _per_seed(_steps_to_success),
    "command variation per metre": lambda runs: set_matrix(runs, _variation),
}


def _fmt(value: float) -> str:
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3f}"


def contrast(study: StudyRecord, pairs: list[tuple[str, str]]) -> list[str]:
    """One markdown table of A minus B per pair, Holm over every pair's measures as one family."""
    runs = study.by_variant()
    tables, raw = [], []
    for a, b in pairs:
        x_runs, y_runs = runs[a], runs[b]
        rows = []
        for name, matrix in MEASURES.items():
            x, y = inf.per_seed(matrix(x_runs)), inf.per_seed(matrix(y_runs))
            interval = inf.difference_interval(x, y) if min(x.size, y.size) >= 2 else None
            point = float(np.mean(x) - np.mean(y))
            rows.append((name, float(np.mean(x)), float(np.mean(y)), point, interval))
            raw.append(inf.p_value(x, y) if interval is not None else 1.0)
        tables.append((a, b, min(len(x_runs), len(y_runs)), rows))
    adjusted = iter(holm(raw))
    family = len(raw)
    smallest = max(inf.smallest_p_value(t[2], t[2]) for t in tables)
    decidable = smallest * family <= 0.05
    lines = [
        f"Welch 95 % intervals over seeds; Holm over the {family} comparisons below ({len(MEASURES)} "
        f"measures x {len(pairs)} pairs) of two-sided permutation p-values"
        + (
            "."
            if decidable
            else f": it cannot reach 0.05 at these seeds (smallest attainable p {smallest:.4f} x {family} "
            f"= {smallest * family:.3f}), so no p-values are printed."
        )
    ]
    for a, b, seeds, rows in tables:
        lines += ["", f"{a} against {b}, {seeds} seeds a side:", ""]
        lines += [f"| measure | {a} | {b} | {a} minus {b} | Holm p |", "|---|---:|---:|---|---:|"]
        for name, mx, my, point, interval in rows:
            p_value = next(adjusted)
            if seeds < MIN_SEEDS or interval is None:
                cells = f"{_fmt(point)} (n < {MIN_SEEDS})", "-"
            else:
                cells = (
                    f"{_fmt(interval.point)} [{_fmt(interval.low)}, {_fmt(interval.high)}]",
                    f"{p_value:.3f}" if decidable else "-",
                )
            lines.append(f"| {name} | {_fmt(mx)} | {_fmt(my)} | {cells[0]} | {cells[1]} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", help="an omniq reproduce output folder (with results.json)")
    parser.add_argument(
        "variants",
        nargs="+",
        metavar="A B",
        help="pairs of its variants: each A against its B (the reference)",
    )
    args = parser.parse_args(argv)
    if len(args.variants) % 2:
        print(
            f"contrast_variants: variants come in pairs (A B ...), got {len(args.variants)}", file=sys.stderr
        )
        return 2
    path = Path(args.out) / "results.json"
    if not path.is_file():
        print(f"contrast_variants: {path} does not exist", file=sys.stderr)
        return 2
    study = StudyRecord.from_dict(json.loads(path.read_text())["study"])
    pairs = list(zip(args.variants[::2], args.variants[1::2]))
    known = study.by_variant()
    for a, b in pairs:
        if a == b:
            print(f"contrast_variants: {a!r} against itself: name two different variants", file=sys.stderr)
            return 2
        for name in (a, b):
            if name not in known:
                have = ", ".join(study.variant_order)
                print(f"contrast_variants: no variant {name!r} in {path} (it has {have})", file=sys.stderr)
                return 2
    print("\n".join(contrast(study, pairs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
