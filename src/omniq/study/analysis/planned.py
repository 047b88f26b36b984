"""A pre-registered plan's contrasts read from a study (experiments/factorial/plan.json, issue 36):
the confirmatory family, Holm-corrected, apart from everything else, marked exploratory.

Per seed (the unit is the policy) one score per primary measure (`seed_score`):
- `final_test_sct`: the final policy's mean SCT over the test sets;
- `command_variation_per_m`: its mean over the test sets (the reached legs' rate, as the smoothness
  summary reads it);
- `steps_to_success_0.9`: the first checkpoint whose validation success is 0.9 or more, the last
  checkpoint's control steps where none is (censored at the budget);
- `auc`: the validation score over the checkpoints, trapezoids on log10(control steps), over the
  log10 span (`log_auc`).

Two more, for the dips (issue 36, item 5), read from the same validation curve (`DIP_MEASURES`):
- `late_score`: the mean validation score over the last quarter of the checkpoints
  (`omniq.study.analysis.curves.late_window`);
- `dips`: how many checkpoints score more than `DIP_DROP` below the seed's running best before them.

And one that reads the censoring of `steps_to_success_0.9` (`REACHED`): `reached_success_0.9`, 1 where
the seed's validation success reached 0.9 at a checkpoint within the budget, else 0 (a variant's mean is
the share of its seeds that did; where it is below 1, a difference in steps to success against it is a
lower bound).

Each contrast (a against b) is the difference of per-seed means with the study's calibrated procedures
(`omniq.study.analysis.inference`): the two-sided permutation p-value (exact, every split, at up to
7 seeds a side) and the Welch t 95 % interval. The plan's family is Holm-corrected together, each of its
contrasts with the test's size and the interval's coverage measured at its seed counts on its own
per-seed scores (`omniq.study.analysis.calibration.calibrate`); an exploratory contrast carries its own
p-value, uncorrected, and says so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from omniq.study.analysis import inference
from omniq.study.analysis.calibration import calibrate
from omniq.study.analysis.curves import late_window
from omniq.study.analysis.resampling import holm
from omniq.study.analysis.smoothness import MEASURES
from omniq.study.base.records import JobRecord, StudyRecord

PRIMARY = ("final_test_sct", "command_variation_per_m", "steps_to_success_0.9", "auc")
DIP_MEASURES = ("late_score", "dips")
REACHED = "reached_success_0.9"
SUCCESS_LEVEL = 0.9
DIP_DROP = 0.2  # a dip: a checkpoint scoring more than this below the seed's running best
ALPHA = inference.ALPHA


def log_auc(steps: Sequence[float], scores: Sequence[float]) -> float:
    """Trapezoid area under `scores` over log10(`steps`), over the log10 span (a mean score)."""
    x, y = np.log10(np.asarray(steps, dtype=float)), np.asarray(scores, dtype=float)
    if x.size == 1:
        return float(y[0])
    return float(np.sum((y[1:] + y[:-1]) / 2 * np.diff(x)) / (x[-1] - x[0]))


def seed_score(run: JobRecord, measure: str) -> float:
    """`run`'s score on a primary measure (nan where undefined)."""
    if measure == "final_test_sct":
        values = [s.sct for s in run.sets if s.sct is not None]
    elif measure == "command_variation_per_m":
        value = {m.key: m for m in MEASURES}[measure].value
        values = [v for v in (value(s) for s in run.sets) if v is not None]
    elif measure in ("steps_to_success_0.9", "auc", REACHED, *DIP_MEASURES):
        curve = [] if run.training is None else run.training.curve
        if not curve:
            return math.nan
        scores = np.array([p.score for p in curve], dtype=float)
        if measure == "auc":
            return log_auc([p.control_steps for p in curve], scores)
        if measure == "late_score":
            return float(late_window(scores[None, :]).mean())
        if measure == "dips":
            return float(dips(scores))
        reached = [p.control_steps for p in curve if p.success >= SUCCESS_LEVEL]
        if measure == REACHED:
            return float(bool(reached))
        return float(reached[0] if reached else curve[-1].control_steps)
    else:
        known = ", ".join((*PRIMARY, *DIP_MEASURES, REACHED))
        raise ValueError(f"not a planned measure: {measure!r} (one of {known})")
    return float(np.mean(values)) if values else math.nan


def dips(scores: Sequence[float], drop: float = DIP_DROP) -> int:
    """How many of a curve's checkpoint `scores` lie more than `drop` below the best score before them."""
    values = np.asarray(scores, dtype=float)
    if values.size < 2:
        return 0
    best = np.maximum.accumulate(values)[:-1]
    return int(np.sum(values[1:] < best - drop))


@dataclass(frozen=True)
class Contrast:
    """a against b on one measure."""

    id: str
    a: str
    b: str
    measure: str
    n_a: int
    n_b: int
    difference: float  # mean(a) - mean(b)
    low: float  # Welch t 95 % interval
    high: float
    p_value: float  # exact permutation, two-sided
    confirmatory: bool
    p_holm: float | None = None  # the confirmatory family's Holm-adjusted p
    size_at_n: float | None = None  # the test's measured size at n_a, n_b (the family's contrasts)
    coverage_at_n: float | None = None  # the interval's measured coverage at n_a, n_b
    mde: float | None = None  # the smallest difference its test could decide here (see `planned_contrasts`)

    @property
    def decided(self) -> bool:
        """Confirmatory: Holm-adjusted p below ALPHA; exploratory: its own p below ALPHA."""
        return (self.p_holm if self.confirmatory else self.p_value) < ALPHA

    @property
    def verdict(self) -> str:
        """In words, for a on the measure against b: "decided higher", "decided lower" or "not decided"."""
        if not self.decided:
            return "not decided"
        return "decided higher" if self.difference > 0 else "decided lower"

    def to_dict(self) -> dict:
        """JSON-ready form, with `kind`, `decided`, `verdict` and the interval as {"point", "low", "high"}."""
        kind = "confirmatory" if self.confirmatory else "exploratory"
        interval = {"point": self.difference, "low": self.low, "high": self.high}
        return {
            **asdict(self),
            "kind": kind,
            "decided": self.decided,
            "verdict": self.verdict,
            "interval": interval,
        }

    @classmethod
    def from_dict(cls, data: dict) -> Contrast:
        """Inverse of `to_dict`."""
        return cls(**{k: data[k] for k in cls.__dataclass_fields__ if k in data})


def compare(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """(difference of means, Welch low, high, permutation p) of two samples of 2 or more: the study's
    procedures (`omniq.study.analysis.inference`)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size < 2 or y.size < 2:
        raise ValueError("a contrast needs at least 2 seeds a side")
    difference, low, high = (float(v) for v in inference.difference_bounds(x, y))
    return difference, low, high, float(inference.permutation_p_value(x, y))


def contrast(
    study: StudyRecord, id: str, a: str, b: str, measure: str, confirmatory: bool, family: int = 1
) -> Contrast:
    """One contrast of `study`'s per-seed scores (seeds with an undefined score left out), in a
    family of `family` contrasts (what its smallest decidable difference is corrected for)."""
    runs = study.by_variant()
    scores = []
    for name in (a, b):
        values = np.array([seed_score(r, measure) for r in runs.get(name, [])])
        scores.append(values[np.isfinite(values)])
    difference, low, high, p = compare(*scores)
    spreads = [inference.Spread.of(values) for values in scores]
    mde = inference.simulated_detectable_difference(*spreads, ALPHA / family)
    found = Contrast(
        id, a, b, measure, scores[0].size, scores[1].size, difference, low, high, p, confirmatory, mde=mde
    )
    if not confirmatory:
        return found
    measured = calibrate(*scores, scores[0].size, scores[1].size)
    return replace(found, size_at_n=measured.size, coverage_at_n=measured.difference_coverage)


Pair = tuple[str, str, str, str]  # (id, a, b, measure)


def planned_contrasts(
    study: StudyRecord, family: Sequence[Pair], exploratory: Sequence[Pair] = ()
) -> list[Contrast]:
    """The plan's contrasts `family` (confirmatory, Holm over them), then the `exploratory` ones, marked
    so; an exploratory contrast whose variants lack 2 scored seeds a side is left out (a confirmatory
    one is a ValueError: the family is the plan's). Each carries its smallest decidable difference
    (`inference.simulated_detectable_difference`): the difference decided with 80 % power at its seeds
    and spreads, at alpha over the family's size for a confirmatory contrast (the level of Holm's first
    step; later steps are looser) and at alpha for an exploratory one. A true difference that large
    would be decided in 4 studies out of 5."""
    family = [contrast(study, *pair, True, len(family)) for pair in family]
    adjusted = holm([c.p_value for c in family]) if family else []
    family = [replace(c, p_holm=p) for c, p in zip(family, adjusted)]
    extra = [c for c in (_maybe(study, pair, False) for pair in exploratory) if c is not None]
    return family + extra


def _maybe(study: StudyRecord, pair: Pair, confirmatory: bool) -> Contrast | None:
    try:
        return contrast(study, *pair, confirmatory)
    except ValueError:
        return None


def contrasts_markdown(contrasts: Sequence[Contrast], plan_sha256: str) -> str:
    """The report's section: the confirmatory family, then the exploratory contrasts, each marked."""
    lines = [f"## Planned contrasts (plan sha256 {plan_sha256})", ""]
    for confirmatory, title in (
        (True, "Confirmatory (the plan's family, Holm-corrected)"),
        (False, "Exploratory (not in the plan's family; uncorrected p)"),
    ):
        chosen = [c for c in contrasts if c.confirmatory == confirmatory]
        if not chosen:
            continue
        lines += [
            f"### {title}",
            "",
            "| id | a | b | measure | seeds | a - b [95 % Welch] | permutation p | Holm p | smallest decidable "
            "| size, coverage at n | kind |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for c in chosen:
            holm_p = "-" if c.p_holm is None else f"{c.p_holm:.4f}"
            measured = "-" if c.size_at_n is None else f"{c.size_at_n:.3f}, {c.coverage_at_n:.3f}"
            mde = "-" if c.mde is None else f"{c.mde:.4g}"
            mark = ("**decided**, " if c.decided else "") + (
                "confirmatory" if confirmatory else "exploratory"
            )
            lines.append(
                f"| {c.id} | {c.a} | {c.b} | {c.measure} | {c.n_a}/{c.n_b} | {c.difference:.4g} [{c.low:.4g}, {c.high:.4g}] "
                f"| {c.p_value:.4f} | {holm_p} | {mde} | {measured} | {mark} |"
            )
        lines.append("")
    return "\n".join(lines)
