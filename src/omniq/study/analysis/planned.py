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

Each contrast (a against b) is the difference of per-seed means with the exact two-sided
permutation p-value (`scipy.stats.permutation_test`, every split, to `EXACT_SPLITS`) and a Welch t
95 % interval; the plan's family is Holm-corrected together; an exploratory contrast carries its own
p-value, uncorrected, and says so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

from omniq.study.analysis.resampling import holm
from omniq.study.analysis.smoothness import MEASURES
from omniq.study.base.records import JobRecord, StudyRecord

PRIMARY = ("final_test_sct", "command_variation_per_m", "steps_to_success_0.9", "auc")
SUCCESS_LEVEL = 0.9
EXACT_SPLITS = 200_000  # beyond this many splits the permutation test samples that many
ALPHA = 0.05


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
    elif measure in ("steps_to_success_0.9", "auc"):
        curve = [] if run.training is None else run.training.curve
        if not curve:
            return math.nan
        if measure == "auc":
            return log_auc([p.control_steps for p in curve], [p.score for p in curve])
        reached = [p.control_steps for p in curve if p.success >= SUCCESS_LEVEL]
        return float(reached[0] if reached else curve[-1].control_steps)
    else:
        raise ValueError(f"not a primary measure: {measure!r} (one of {', '.join(PRIMARY)})")
    return float(np.mean(values)) if values else math.nan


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

    @property
    def decided(self) -> bool:
        """Confirmatory: Holm-adjusted p below ALPHA; exploratory: its own p below ALPHA."""
        return (self.p_holm if self.confirmatory else self.p_value) < ALPHA

    def to_dict(self) -> dict:
        kind = "confirmatory" if self.confirmatory else "exploratory"
        return {**asdict(self), "kind": kind, "decided": self.decided}


def _welch(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    d = float(a.mean() - b.mean())
    if se == 0:
        return d, d
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    half = float(stats.t.ppf(0.975, df)) * se
    return d - half, d + half


def compare(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """(difference of means, Welch low, high, exact permutation p) of two samples of 2 or more."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size < 2 or y.size < 2:
        raise ValueError("a contrast needs at least 2 seeds a side")
    splits = math.comb(x.size + y.size, x.size)
    result = stats.permutation_test(
        (x, y),
        lambda u, v, axis: np.mean(u, axis=axis) - np.mean(v, axis=axis),
        permutation_type="independent",
        n_resamples=np.inf if splits <= EXACT_SPLITS else EXACT_SPLITS,
        alternative="two-sided",
        vectorized=True,
        random_state=0,
    )
    low, high = _welch(x, y)
    return float(x.mean() - y.mean()), low, high, float(result.pvalue)


def contrast(study: StudyRecord, id: str, a: str, b: str, measure: str, confirmatory: bool) -> Contrast:
    """One contrast of `study`'s per-seed scores (seeds with an undefined score left out)."""
    runs = study.by_variant()
    scores = []
    for name in (a, b):
        values = np.array([seed_score(r, measure) for r in runs.get(name, [])])
        scores.append(values[np.isfinite(values)])
    difference, low, high, p = compare(*scores)
    return Contrast(id, a, b, measure, scores[0].size, scores[1].size, difference, low, high, p, confirmatory)


Pair = tuple[str, str, str, str]  # (id, a, b, measure)


def planned_contrasts(
    study: StudyRecord, family: Sequence[Pair], exploratory: Sequence[Pair] = ()
) -> list[Contrast]:
    """The plan's contrasts `family` (confirmatory, Holm over them), then the `exploratory` ones, marked
    so; an exploratory contrast whose variants lack 2 scored seeds a side is left out (a confirmatory
    one is a ValueError: the family is the plan's)."""
    family = [contrast(study, *pair, True) for pair in family]
    adjusted = holm([c.p_value for c in family]) if family else []
    family = [Contrast(**{**asdict(c), "p_holm": p}) for c, p in zip(family, adjusted)]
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
            "| id | a | b | measure | seeds | a - b [95 % Welch] | exact p | Holm p | kind |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for c in chosen:
            holm_p = "-" if c.p_holm is None else f"{c.p_holm:.4f}"
            mark = ("**decided**, " if c.decided else "") + (
                "confirmatory" if confirmatory else "exploratory"
            )
            lines.append(
                f"| {c.id} | {c.a} | {c.b} | {c.measure} | {c.n_a}/{c.n_b} | {c.difference:.4g} [{c.low:.4g}, {c.high:.4g}] "
                f"| {c.p_value:.4f} | {holm_p} | {mark} |"
            )
        lines.append("")
    return "\n".join(lines)
