"""The factorial study read as a whole (omniq.study.analysis.factorial): on synthetic records whose
per-seed scores are known, the effects, the carriers, the dips' contrasts and results.json's round trip."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace

import pytest

from conftest import job, oracle  # tests/study/conftest.py, on sys.path as pytest loads it
from omniq.study.analysis.factorial import (
    NO_CARRIER,
    CellScore,
    PlannedAnalysis,
    cells,
    dip_pairs,
    planned_analysis,
)
from omniq.study.base.records import StudyRecord
from omniq.task.checkpoints import CurvePoint

NOISE = (-0.02, 0.0, 0.02)  # mean 0: each cell's mean auc is its model value


def _run(variant: str, seed: int, scores: list[float]):
    template = job("fuzzy", 0)
    curve = [CurvePoint(500 * 10**k, 0.0, k + 1, s, 0.95) for k, s in enumerate(scores)]
    return replace(template, variant=variant, seed=seed, training=replace(template.training, curve=curve))


def _study(dip: bool = False) -> StudyRecord:
    """The 2 x 2 x 2 cells at 3 seeds, auc = 0.3 + 0.2 [fuzzy] + 0.1 [256 states] (flat curves), and the
    two decay variants, whose curves never dip; with `dip` the constant-rate twins dip once."""
    runs, order = [], []
    for method, states, actions in itertools.product(("crisp", "fuzzy"), (16, 256), (6, 18)):
        name = f"{method}-{states}-{actions}a"
        order.append(name)
        level = 0.3 + 0.2 * (method == "fuzzy") + 0.1 * (states == 256)
        runs += [_run(name, 200 + s, [level + e] * 3) for s, e in enumerate(NOISE)]
    for method in ("crisp", "fuzzy"):
        name = f"{method}-16-6a-decay"
        order.append(name)
        runs += [_run(name, 200 + s, [0.2, 0.5 + e, 0.6]) for s, e in enumerate(NOISE)]
    for run in runs if dip else []:  # the constant-rate twins dip: 0.3-0.5 -> 0 at the middle checkpoint
        if run.variant in ("crisp-16-6a", "fuzzy-16-6a"):
            run.training.curve[1:2] = [replace(run.training.curve[1], score=0.0)]
    return StudyRecord({}, 1.0, runs, oracle(), order)


@pytest.fixture(scope="module")
def planned() -> PlannedAnalysis:
    study = _study(dip=True)
    family = [("C1", "crisp-16-6a", "fuzzy-16-6a", "auc")]
    return planned_analysis(study, "ab" * 32, family, [("E1", "crisp-16-18a", "crisp-16-6a", "auc")], ["auc"])


def test_the_effects_have_their_known_values_and_the_method_carries_the_measure() -> None:
    found = planned_analysis(_study(), "ab" * 32, [], [], ["auc"])
    effects = {e.name: e for e in found.effects["auc"]}
    expected = {"states": 0.1, "actions": 0.0, "method": 0.2, "states x method": 0.0, "actions x method": 0.0}
    for name, value in expected.items():
        assert effects[name].estimate == pytest.approx(value, abs=1e-12)
        assert effects[name].low < value < effects[name].high
    assert effects["method"].excludes_zero and not effects["actions"].excludes_zero
    assert found.carrier("auc") == "method" and found.effects_note == ""
    assert found.carrier("final_test_sct") == NO_CARRIER


def test_the_scores_contrasts_and_dips(planned) -> None:
    assert planned.scores["fuzzy-256-18a"]["auc"].point == pytest.approx(0.6)
    reached = planned.to_dict()["scores"]["crisp-16-6a"]["reached_success_0.9"]  # a share of seeds
    assert reached["seeds"] == planned.scores["crisp-16-6a"]["auc"].seeds and 0.0 <= reached["point"] <= 1.0
    assert (
        planned.scores["crisp-16-6a"]["dips"].point == 1.0
        and planned.scores["crisp-16-6a-decay"]["dips"].point == 0
    )
    assert [c.id for c in planned.contrasts] == ["C1", "E1"] and planned.contrasts[0].confirmatory
    assert [(c.id, c.a, c.measure) for c in planned.dips] == [
        ("D1", "crisp-16-6a-decay", "late_score"),
        ("D2", "crisp-16-6a-decay", "dips"),
        ("D3", "fuzzy-16-6a-decay", "late_score"),
        ("D4", "fuzzy-16-6a-decay", "dips"),
    ]
    assert planned.dips[1].difference == -1.0 and not planned.dips[1].confirmatory


def test_results_json_round_trip(planned) -> None:
    data = json.loads(json.dumps(planned.to_dict()))
    assert data["carriers"] == {"auc": planned.carrier("auc")} and "states_x_method" in data["effects"]["auc"]
    assert data["contrasts"][0]["kind"] == "confirmatory" and data["dips"][0]["kind"] == "exploratory"
    assert PlannedAnalysis.from_dict(data) == planned


def test_an_incomplete_design_gives_no_effects_and_says_why() -> None:
    study = _study()
    study = replace(study, runs=[r for r in study.runs if r.variant != "fuzzy-256-18a"])
    found = planned_analysis(study, "ab" * 32, [], [], ["auc"])
    assert found.effects == {} and "fuzzy" in found.effects_note and "256" in found.effects_note


def test_names_and_pairs() -> None:
    assert cells(["crisp-16-6a", "tiles-6a", "fuzzy-256-18a-decay"]) == {("crisp", 16, 6): "crisp-16-6a"}
    assert dip_pairs(["fuzzy-16-6a-decay", "crisp-16-6a-decay", "crisp-16-6a"]) == [
        ("D1", "crisp-16-6a-decay", "crisp-16-6a", "late_score"),
        ("D2", "crisp-16-6a-decay", "crisp-16-6a", "dips"),
    ]
    assert CellScore.of([float("nan")]) is None and CellScore.of([2.0]) == CellScore(1, 2.0, 2.0, 2.0)


def test_planned_md_marks_every_section(planned) -> None:
    from omniq.study.analysis.factorial import planned_markdown

    text = planned_markdown(planned)
    assert (
        "### Confirmatory" in text
        and "### Exploratory" in text
        and "## Factorial effects (exploratory)" in text
    )
    assert f"Carried by: {planned.carrier('auc')}." in text and "| states x method |" in text
    assert "a decaying learning rate against the constant one (exploratory)" in text and "| D4 |" in text


def test_a_family_that_cannot_reach_significance_says_so(planned) -> None:
    from omniq.study.analysis.factorial import planned_markdown

    # 3 seeds a side: the smallest exact p is 2/20 = 0.1, above 0.05 even for a family of one
    assert not planned.family_reachable() and planned.to_dict()["family_reachable"] is False
    assert "cannot reach significance at these seeds" in planned_markdown(planned)
    five = replace(planned.contrasts[0], n_a=5, n_b=5)
    assert replace(planned, contrasts=[five] * 6).family_reachable()  # 6 x 2/252 < 0.05: the plan's
    assert not replace(planned, contrasts=[five] * 7).family_reachable()
    # 3 against 7 seeds: the smallest p is 2/120, so a family of 3 reaches exactly 0.05, which a
    # contrast's `decided` (p below ALPHA) never calls decided
    tie = replace(planned.contrasts[0], n_a=3, n_b=7)
    assert not replace(planned, contrasts=[tie] * 3).family_reachable()
    assert replace(planned, contrasts=[tie] * 2).family_reachable()
