"""Smoothness per method with whole-policy intervals, and which of the paper's claims each measure tests.

Input: the `paths` of each `SetRecord` (`omniq.study.paths.log_measures` of its evaluation log).
Each measure is one number per (seed, test set); a method's value is the mean over them with the
whole-policy bootstrap interval of `omniq.study.analysis.scores`, and fuzzy is compared with conventional
by the difference of those means, with both samples resampled by whole policies.

The paper makes two claims about smoothness. "Abrupt transitions of action" (of crisp states) is
about the decisions: it is tested by the command changes per control step and by the
back-and-forth cycles of the dominant state. "Smoother paths" is about the driven path: tested by
corners per metre (split into forced corners, within 2 s of moving after a new target appeared,
which any method makes, and mid-leg corners, which the paper's claim is about), reversals and
time turning in place. The older `abrupt_turns` of `omniq.study.smoothness` (45 deg within 0.5 s
of moving samples) counted the same turn twice or not at all depending on speed, and is replaced
here by corners along the path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from omniq.study.analysis import statistics as st
from omniq.study.analysis.scores import BOOTSTRAP_REPS, BOOTSTRAP_SEED, policy_interval, rounded, set_matrix
from omniq.study.base.records import JobRecord

DECISIONS = '"abrupt transitions of action"'
PATHS = '"smoother paths"'


def _per_metre(key: str) -> Callable[[dict], float]:
    def value(paths: dict) -> float:
        length = paths["path_length_m"]
        return paths[key] / length if length > 0 else 0.0

    return value


def _per_step(paths: dict) -> float:
    steps = paths.get("control_steps") or 0
    return (paths.get("command_changes") or 0) / steps if steps else 0.0


@dataclass(frozen=True)
class Measure:
    """One smoothness measure: its key, how it reads, what it is per, the claim it tests."""

    key: str
    label: str
    unit: str
    claim: str
    value: Callable[[dict], float]


MEASURES = (
    Measure("command_changes_per_step", "command changes", "per control step", DECISIONS, _per_step),
    Measure(
        "back_and_forth",
        "back-and-forth cycles",
        "per test run",
        DECISIONS,
        lambda p: p.get("back_and_forth") or 0,
    ),
    Measure("corners_per_m", "corners", "per metre", PATHS, _per_metre("corners")),
    Measure("forced_corners_per_m", "forced corners", "per metre", PATHS, _per_metre("forced_corners")),
    Measure("midleg_corners_per_m", "mid-leg corners", "per metre", PATHS, _per_metre("midleg_corners")),
    Measure("reversals", "reversals", "per test run", PATHS, lambda p: p["reversals"]),
    Measure("turn_in_place_s", "turning in place", "s per test run", PATHS, lambda p: p["turn_in_place_s"]),
)


def _matrix(runs: list[JobRecord], measure: Measure) -> np.ndarray:
    return set_matrix(runs, lambda s: measure.value(s.paths))


def _measured(runs: list[JobRecord]) -> bool:
    return bool(runs) and all(s.paths for run in runs for s in run.sets)


def smoothness_summary(runs: list[JobRecord]) -> dict[str, dict[str, float]]:
    """Mean per (seed, test set) of every measure with its interval; empty for results without paths."""
    if not _measured(runs):
        return {}
    return {m.key: policy_interval(_matrix(runs, m)) for m in MEASURES}


def smoothness_difference(runs: list[JobRecord], baseline: list[JobRecord]) -> dict[str, dict[str, float]]:
    """Mean of `runs` minus mean of `baseline` for every measure, with a whole-policy interval."""
    if not (_measured(runs) and _measured(baseline)):
        return {}
    return {
        m.key: rounded(
            st.difference_ci(
                _matrix(runs, m),
                _matrix(baseline, m),
                reps=BOOTSTRAP_REPS,
                rng=BOOTSTRAP_SEED,
                whole_policies=True,
            )
        )
        for m in MEASURES
    }


def _verdict(difference: dict[str, float], seeds: int) -> str:
    if seeds < 2:
        return "a single policy per method, so no interval"
    if difference["high"] < 0:
        return "lower for fuzzy: supports the claim"
    if difference["low"] > 0:
        return "higher for fuzzy: against the claim"
    return "no difference at this number of seeds"


def smoothness_reading(analysis: dict, method: str = "fuzzy", baseline: str = "conventional") -> list[str]:
    """Generated lines: per measure, the claim it tests, both methods' values and what follows."""
    variants = analysis["variants"]
    difference = analysis["versus_conventional"].get(method, {}).get("smoothness_difference")
    if not difference:
        return []
    seeds = min(variants[method]["seeds"], variants[baseline]["seeds"])
    lines = []
    for m in MEASURES:
        a, b, d = (
            variants[method]["smoothness"][m.key],
            variants[baseline]["smoothness"][m.key],
            difference[m.key],
        )
        lines.append(
            f"- {m.claim}, {m.label} ({m.unit}): {method} {a['point']:.3f} [{a['low']:.3f}, {a['high']:.3f}], "
            f"{baseline} {b['point']:.3f} [{b['low']:.3f}, {b['high']:.3f}]; difference {d['point']:+.3f} "
            f"[{d['low']:+.3f}, {d['high']:+.3f}]: {_verdict(d, seeds)}."
        )
    return lines


def smoothness_table(variants: dict) -> list[str]:
    """Markdown rows: one per method, one column per measure (mean with interval)."""
    header = "| method | " + " | ".join(f"{m.label} ({m.unit})" for m in MEASURES) + " |"
    lines = [header, "|---|" + "---|" * len(MEASURES)]
    for name, v in variants.items():
        if v.get("smoothness"):
            cells = [v["smoothness"][m.key] for m in MEASURES]
            lines.append(
                f"| {name} | "
                + " | ".join(f"{c['point']:.3f} [{c['low']:.3f}, {c['high']:.3f}]" for c in cells)
                + " |"
            )
    return lines
