"""What one cell of a sweep found, as typed values: `cell_summary` analyses a cell's records like a
study (normalised by the oracle on the cell's own robot, intervals from the whole-policy bootstrap).

Per method and protocol a cell keeps the normalised score with its interval, the success rates, the
smoothness measures of `KEPT_SMOOTHNESS`, and against conventional Q-learning the ratio of normalised
IQMs with its interval and whether that interval decides (excludes 1), and P(faster), each percentile
bootstrap's size and coverage measured at the cell's seeds beside it (`ratio_to_conventional_calibration`,
`p_better_calibration`; `omniq.study.analysis.calibration`). Where a cell has fuzzy and conventional
runs whose logs measured their paths, it also decides the geometric "smoother paths" claim per
measure of `GEOMETRY` (`paths_claim`: TOST of fuzzy's excess over the oracle against conventional's,
within 15 % of conventional's excess), Holm-corrected over the measures. A cell whose
jobs failed says so and shows no numbers for what failed. `SweepResult.to_dict` is sweep.json's
content, these classes its schema, key for key.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from omniq.study.analysis.equivalence import Equivalence
from omniq.study.analysis.geometry import GEOMETRY, paths_claim
from omniq.study.analysis.resampling import holm
from omniq.study.analysis.results import Calibrated, Measures, Scores, interval_side
from omniq.study.analysis.scores import comparison, method_scores
from omniq.study.analysis.smoothness import smoothness_summary
from omniq.study.analysis.statistics import Interval
from omniq.study.analysis.summary import BASELINE, curriculum_runs
from omniq.study.base.records import JobRecord, RunSummary

SWEEP_FORMAT_VERSION = 1
KEPT_SMOOTHNESS = ("command_variation_per_m", "command_changes_per_step", "midleg_corners_per_m")
PROTOCOLS = ("continued", "curriculum")  # after the continuation episodes; at the end of the curriculum


def ratio_verdict(interval: Interval) -> str:
    """ "faster" or "slower" where a ratio's interval excludes 1, else "undecided"."""
    return {"below": "faster", "above": "slower"}.get(interval_side(interval, 1.0), "undecided")


@dataclass(frozen=True)
class Ratio:
    """A method's ratio of normalised IQMs to conventional's, and what its interval decides."""

    interval: Interval
    verdict: str  # `ratio_verdict`'s

    @property
    def decided(self) -> bool:
        """Whether the interval excludes 1."""
        return self.verdict != "undecided"

    def to_dict(self) -> dict:
        """JSON-ready form: the interval with its "decision"."""
        return {**self.interval.as_dict(), "decision": self.verdict}


@dataclass(frozen=True)
class CellScores:
    """One method in one protocol of a cell: its scores, the kept smoothness measures, and against
    conventional the ratio and P(faster) (None for conventional and the oracle)."""

    scores: Scores
    smoothness: Measures
    ratio_to_conventional: Ratio | None = None
    p_better: Interval | None = None
    ratio_calibration: Calibrated | None = None  # the two bootstraps' size and coverage at n
    p_better_calibration: Calibrated | None = None

    def to_dict(self) -> dict:
        """JSON-ready form (the scores at the top level)."""
        data = {
            **self.scores.to_dict(),
            "smoothness": {k: None if i is None else i.as_dict() for k, i in self.smoothness.items()},
        }
        if self.ratio_to_conventional is not None and self.p_better is not None:
            data["ratio_to_conventional"] = self.ratio_to_conventional.to_dict()
            data["p_better"] = self.p_better.as_dict()
        for key, calibrated in (
            ("ratio_to_conventional_calibration", self.ratio_calibration),
            ("p_better_calibration", self.p_better_calibration),
        ):
            if calibrated is not None:
                data[key] = calibrated.to_dict()
        return data


@dataclass(frozen=True)
class MethodCell:
    """One method of a cell: its seeds and, per protocol that has runs, its scores."""

    seeds: int
    protocols: dict[str, CellScores]  # "continued", and "curriculum" where the runs kept that policy

    def to_dict(self) -> dict:
        """JSON-ready form: the seeds, then each protocol by name."""
        return {"seeds": self.seeds, **{name: s.to_dict() for name, s in self.protocols.items()}}


@dataclass(frozen=True)
class CellSummary:
    """What one cell found: its settings, what failed, and every method's scores (the oracle's too)."""

    label: str
    changes: dict[str, object]  # the settings the cell changes
    values: dict[str, object]  # every swept setting's value in the cell
    failed: list[str]  # one line per failed job
    methods: dict[str, MethodCell]  # empty where the oracle failed
    paths: dict[str, Equivalence] = field(default_factory=dict)  # `paths_claims`'s, by measure

    def to_dict(self) -> dict:
        """JSON-ready form (one of sweep.json's cells); each paths claim with its Holm-corrected
        verdict (`holm_verdicts`)."""
        return {
            "label": self.label,
            "changes": dict(self.changes),
            "values": dict(self.values),
            "failed": list(self.failed),
            "methods": {name: m.to_dict() for name, m in self.methods.items()},
            "paths": {
                key: {**claim.to_dict(), **corrected}
                for (key, claim), corrected in zip(
                    self.paths.items(), holm_verdicts(list(self.paths.values()))
                )
            },
        }


CLAIM = {"smaller": "holds", "larger": "fails", "equivalent": "equivalent", "undecided": "undecided"}
"""What a verdict on fuzzy - conventional says of "smoother paths" (lower is smoother)."""


def holm_verdicts(claims: list[Equivalence]) -> list[dict[str, object]]:
    """The claims' verdicts as a family, Holm-corrected: "equivalent" where the Holm-adjusted TOST p
    is below alpha, else "smaller" or "larger" where the Holm-adjusted two-sided Welch p of a
    difference is (its sign says which), else "undecided"; with what each says of the claim
    (`CLAIM`)."""
    if not claims:
        return []
    tost_p, zero_p = holm([c.p_value for c in claims]), holm([c.p_difference for c in claims])
    verdicts = []
    for claim, p_equal, p_zero in zip(claims, tost_p, zero_p):
        if p_equal < claim.alpha:
            verdict = "equivalent"
        elif p_zero < claim.alpha:
            verdict = "smaller" if claim.difference < 0 else "larger"
        else:
            verdict = "undecided"
        verdicts.append(
            {"p_holm": p_equal, "p_difference_holm": p_zero, "verdict_holm": verdict, "claim": CLAIM[verdict]}
        )
    return verdicts


def paths_claims(
    fuzzy: list[JobRecord], conventional: list[JobRecord], oracle: JobRecord
) -> dict[str, Equivalence]:
    """Per geometric measure with at least 2 measured seeds a side (runs logged), the smoother-paths
    claim of fuzzy against conventional over the oracle's floor (`paths_claim`)."""
    claims = {}
    for key in GEOMETRY:
        try:
            claims[key] = paths_claim(fuzzy, conventional, oracle, key)
        except ValueError:  # fewer than 2 measured seeds a side: the runs were not logged
            continue
    return claims


@dataclass(frozen=True)
class SweepResult:
    """A sweep's result: its spec's identity (as sweep.json records it), how the engine ran, the cells."""

    spec: dict  # the JSON identity of the sweep's spec: the report needs nothing of the design
    engine: RunSummary
    cells: list[CellSummary]

    def to_dict(self) -> dict:
        """sweep.json's content (the figures aside)."""
        return {
            "format_version": SWEEP_FORMAT_VERSION,
            "spec": self.spec,
            "engine": self.engine.as_dict(),
            "cells": [c.to_dict() for c in self.cells],
        }


def _cell_scores(runs: list[JobRecord], oracle: JobRecord, baseline: list[JobRecord] | None) -> CellScores:
    smoothness = smoothness_summary(runs)
    kept = {k: smoothness[k] for k in KEPT_SMOOTHNESS if k in smoothness}
    if not baseline:
        return CellScores(method_scores(runs, oracle), kept)
    versus = comparison(runs, baseline, oracle)
    ratio = versus.ratio_normalised_iqm
    return CellScores(
        method_scores(runs, oracle),
        kept,
        Ratio(ratio, ratio_verdict(ratio)),
        versus.p_better,
        versus.ratio_normalised_iqm_calibration,
        versus.p_better_calibration,
    )


def cell_summary(
    label: str,
    changes: Mapping[str, object],
    values: Mapping[str, object],
    runs: Mapping[str, list[JobRecord]],
    oracle: JobRecord | None,
    failed: list[str],
) -> CellSummary:
    """A cell's summary from the records of its methods' computed `runs` (by method, in order) and its
    `oracle`'s (None where it failed: then no method is scored), with the `failed` jobs' lines."""
    summary = CellSummary(label, dict(changes), dict(values), list(failed), {})
    if oracle is None:
        return summary
    seeds: dict[str, int] = {}
    protocols: dict[str, dict[str, CellScores]] = {}
    for protocol, pick in zip(PROTOCOLS, (list, curriculum_runs)):
        groups = {name: chosen for name, records in runs.items() if (chosen := pick(records))}
        baseline = groups.get(BASELINE)
        for name, chosen in {**groups, "oracle": [oracle]}.items():
            seeds.setdefault(name, len(chosen))
            versus = baseline if name in groups and name != BASELINE else None
            protocols.setdefault(name, {})[protocol] = _cell_scores(chosen, oracle, versus)
    summary.methods.update({name: MethodCell(seeds[name], protocols[name]) for name in protocols})
    if runs.get("fuzzy") and runs.get(BASELINE):
        summary.paths.update(paths_claims(runs["fuzzy"], runs[BASELINE], oracle))
    return summary
