"""The factorial resolution study read as a whole (issue 36, `omniq reproduce --plan`): what
results.json's `planned` holds.

- `contrasts`: the plan's confirmatory family (Holm-corrected, each with its size and coverage at n),
  then every exploratory contrast, marked so (`omniq.study.analysis.planned`);
- `scores`: each variant's mean per-seed score on each primary measure, the dips' two measures and the
  share of seeds that reached success 0.9 within the budget (`planned.REACHED`), with a t interval over
  its seeds (the unit is the policy);
- `effects`: the main effects of states, actions and method and their interactions on each primary
  measure (`omniq.study.analysis.effects`), over the cells `<crisp|fuzzy>-<states>-<actions>a` at the
  lowest and highest state and action counts the study has (all eight needed, 2 seeds or more each),
  exploratory; `carriers`: per measure, the factor whose main effect is largest among those whose
  interval excludes 0;
- `dips`: each `-decay` variant against its constant-rate twin on the late score and the number of
  dips (exploratory; issue 36, item 5).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from omniq.study.analysis import inference
from omniq.study.analysis.effects import Effect, Factor, factorial_effects
from omniq.study.analysis.planned import (
    DIP_MEASURES,
    REACHED,
    Contrast,
    Pair,
    contrasts_markdown,
    planned_contrasts,
    seed_score,
)
from omniq.study.base.records import StudyRecord

CELL = re.compile(r"^(crisp|fuzzy)-(\d+)-(\d+)a$")  # a factorial cell's name: method, states, actions
DECAY = "-decay"  # a decaying learning rate's variant: its twin is the name without it
METHODS = ("crisp", "fuzzy")  # low, high: the method's effect is fuzzy minus crisp
MAIN = ("states", "actions", "method")
NO_CARRIER = "none"  # no main effect's interval excludes 0
PROCEDURE = {
    "test": inference.TEST_NAME,
    "interval": inference.DIFFERENCE_INTERVAL,
    "correction": "Holm over the plan's confirmatory family; exploratory p-values uncorrected",
    "effects": "Welch t on the linear contrast of cell means (Welch-Satterthwaite df), coverage measured at n",
    "scores": "t interval on the per-seed scores",
}


@dataclass(frozen=True)
class CellScore:
    """A variant's mean per-seed score on one measure, with its 95 % t interval over seeds."""

    seeds: int
    point: float
    low: float
    high: float

    @classmethod
    def of(cls, values: Sequence[float]) -> CellScore | None:
        """Of the finite `values` (None where there are none; the point alone for one)."""
        x = np.asarray(values, dtype=float)
        x = x[np.isfinite(x)]
        if x.size == 0:
            return None
        mean = float(x.mean())
        if x.size == 1 or x.std() == 0:
            return cls(int(x.size), mean, mean, mean)
        half = float(stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
        return cls(int(x.size), mean, mean - half, mean + half)

    def to_dict(self) -> dict:
        """{"seeds", "point", "low", "high"}: an interval for the findings templates."""
        return dict(vars(self))


def effect_key(name: str) -> str:
    """An effect's key in results.json: "states x method" -> "states_x_method"."""
    return name.replace(" ", "_")


@dataclass(frozen=True)
class PlannedAnalysis:
    """A planned study's contrasts, per-variant scores, factorial effects and dips."""

    plan_sha256: str
    measures: tuple[str, ...]
    contrasts: list[Contrast]
    scores: dict[str, dict[str, CellScore]]  # variant -> measure -> its score
    effects: dict[str, list[Effect]] = field(default_factory=dict)  # measure -> its effects
    effects_note: str = ""  # why there are none ("" where there are)
    dips: list[Contrast] = field(default_factory=list)

    def family_reachable(self) -> bool:
        """Whether the confirmatory family can decide anything at its seeds: the smallest attainable
        permutation p of its best-seeded contrast, times the family's size (Holm's first step), below
        ALPHA, as `Contrast.decided` reads it (no family: False)."""
        family = [c for c in self.contrasts if c.confirmatory]
        if not family:
            return False
        smallest = min(inference.smallest_p_value(c.n_a, c.n_b) for c in family)
        return smallest * len(family) < inference.ALPHA

    def carrier(self, measure: str) -> str:
        """The main effect on `measure` with the largest |estimate| among those whose interval excludes
        0, or NO_CARRIER."""
        main = [e for e in self.effects.get(measure, []) if e.name in MAIN and e.excludes_zero]
        return max(main, key=lambda e: abs(e.estimate)).name if main else NO_CARRIER

    def to_dict(self) -> dict:
        """results.json's `planned`."""
        return {
            "plan_sha256": self.plan_sha256,
            "measures": list(self.measures),
            "procedure": PROCEDURE,
            "contrasts": [c.to_dict() for c in self.contrasts],
            "family_size": sum(c.confirmatory for c in self.contrasts),
            "family_reachable": self.family_reachable(),
            "exploratory_count": sum(not c.confirmatory for c in self.contrasts),
            "scores": {v: {m: s.to_dict() for m, s in by.items()} for v, by in self.scores.items()},
            "effects": {
                m: {effect_key(e.name): e.to_dict() for e in found} for m, found in self.effects.items()
            },
            "effects_note": self.effects_note,
            "carriers": {m: self.carrier(m) for m in self.effects},
            "dips": [c.to_dict() for c in self.dips],
        }

    @classmethod
    def from_dict(cls, data: Mapping) -> PlannedAnalysis:
        """Inverse of `to_dict` (what the figure reads back from results.json)."""
        return cls(
            data["plan_sha256"],
            tuple(data.get("measures", ())),
            [Contrast.from_dict(c) for c in data.get("contrasts", [])],
            {v: {m: CellScore(**s) for m, s in by.items()} for v, by in data.get("scores", {}).items()},
            {
                m: [Effect.from_dict(e) for e in found.values()]
                for m, found in data.get("effects", {}).items()
            },
            data.get("effects_note", ""),
            [Contrast.from_dict(c) for c in data.get("dips", [])],
        )


def cells(variants: Sequence[str]) -> dict[tuple, str]:
    """The factorial cells among `variants`: (method, states, actions) -> name."""
    found = {}
    for name in variants:
        match = CELL.match(name)
        if match:
            found[(match[1], int(match[2]), int(match[3]))] = name
    return found


def cell_effects(study: StudyRecord, measures: Sequence[str]) -> tuple[dict[str, list[Effect]], str]:
    """The factorial effects on each of `measures`, and "" (or, where there are none, why)."""
    by_cell = cells(list(study.by_variant()))
    states, actions = sorted({k[1] for k in by_cell}), sorted({k[2] for k in by_cell})
    if len(states) < 2 or len(actions) < 2 or {k[0] for k in by_cell} != set(METHODS):
        return {}, "no effects: the study lacks two state counts, two action sets or both methods"
    factors = (Factor("states", states[0], states[-1]), Factor("actions", actions[0], actions[-1]))
    factors += (Factor("method", *METHODS),)
    runs = study.by_variant()
    effects = {}
    for measure in measures:
        scores = {
            (k[1], k[2], k[0]): [seed_score(r, measure) for r in runs.get(name, [])]
            for k, name in by_cell.items()
        }
        try:
            effects[measure] = factorial_effects(scores, factors, measure)
        except ValueError as exc:
            return {}, f"no effects: {exc}"
    extremes = len(states) > 2 or len(actions) > 2
    return effects, "over the extreme levels only" if extremes else ""


def dip_pairs(variants: Sequence[str]) -> list[Pair]:
    """Each decaying-rate variant against its constant-rate twin on the dips' measures."""
    twins = [(name, name.removesuffix(DECAY)) for name in variants if name.endswith(DECAY)]
    pairs = [(a, b, m) for a, b in twins if b in variants for m in DIP_MEASURES]
    return [(f"D{k + 1}", a, b, m) for k, (a, b, m) in enumerate(pairs)]


def planned_analysis(
    study: StudyRecord,
    plan_sha256: str,
    family: Sequence[Pair],
    exploratory: Sequence[Pair],
    measures: Sequence[str],
) -> PlannedAnalysis:
    """The whole reading of a study run under a plan (see the module docstring)."""
    runs = study.by_variant()
    scores = {}
    for name in runs:
        by = {
            m: CellScore.of([seed_score(r, m) for r in runs.get(name, [])])
            for m in (*measures, *DIP_MEASURES, REACHED)
        }
        scores[name] = {m: s for m, s in by.items() if s is not None}
    effects, note = cell_effects(study, measures)
    contrasts = planned_contrasts(study, family, exploratory)
    dips = planned_contrasts(study, [], dip_pairs(list(runs)))
    return PlannedAnalysis(plan_sha256, tuple(measures), contrasts, scores, effects, note, dips)


def planned_markdown(planned: PlannedAnalysis) -> str:
    """planned.md: the contrasts (confirmatory, then exploratory), the factorial effects and the dips."""
    family = sum(c.confirmatory for c in planned.contrasts)
    unreachable = (
        f"The confirmatory family of {family} cannot reach significance at these seeds (the smallest "
        f"attainable permutation p times {family} is above {inference.ALPHA}): its p-values decide nothing.\n"
    )
    lines = [
        contrasts_markdown(planned.contrasts, planned.plan_sha256),
        *([unreachable] if family and not planned.family_reachable() else []),
        "## Factorial effects (exploratory)",
        "",
    ]
    if not planned.effects:
        lines += [planned.effects_note, ""]
    for measure, found in planned.effects.items():
        lines += [
            f"### {measure}" + (f" ({planned.effects_note})" if planned.effects_note else ""),
            "",
            "| effect | estimate [95 % Welch t] | df | coverage at n |",
            "|---|---|---:|---:|",
        ]
        for e in found:
            coverage = "-" if e.coverage_at_n is None else f"{e.coverage_at_n:.3f}"
            lines.append(
                f"| {e.name} | {e.estimate:.4g} [{e.low:.4g}, {e.high:.4g}] | {e.df:.1f} | {coverage} |"
            )
        lines += ["", f"Carried by: {planned.carrier(measure)}.", ""]
    if planned.dips:
        lines += [
            "## The dips: a decaying learning rate against the constant one (exploratory)",
            "",
            "| id | a | b | measure | a - b [95 % Welch] | permutation p |",
            "|---|---|---|---|---|---|",
        ]
        lines += [
            f"| {c.id} | {c.a} | {c.b} | {c.measure} | {c.difference:.4g} [{c.low:.4g}, {c.high:.4g}] | {c.p_value:.4f} |"
            for c in planned.dips
        ]
        lines.append("")
    return "\n".join(lines)
