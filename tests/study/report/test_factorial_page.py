"""The factorial finding's page (docs/findings/_templates/factorial.md.in and its findings.json entry):
filled from the results.json a run of the shipped plan writes, here of synthetic records of every one of
the plan's variants, it answers the three questions with numbers and marks every contrast."""

from __future__ import annotations

import hashlib
import json
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from conftest import job, oracle  # tests/study/conftest.py, on sys.path as pytest loads it
from omniq.study.analysis.factorial import planned_analysis
from omniq.study.base.records import StudyRecord
from omniq.study.report import findings as F
from omniq.task.checkpoints import CurvePoint

REPO = Path(__file__).resolve().parents[3]
PLAN = REPO / "experiments/factorial/plan.json"
STEPS = (500, 1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000)


def _run(variant: str, seed: int):
    method = "fuzzy" if variant.startswith("fuzzy") else "conventional"
    template = job(method, seed)
    rise = 0.1 if "256" in variant else 0.2  # finer grids learn slower
    scores = [min(0.9, rise * (k + 1) + 0.03 * seed) for k in range(len(STEPS))]
    curve = [CurvePoint(s, 0.0, k + 1, v, min(1.0, v + 0.2)) for k, (s, v) in enumerate(zip(STEPS, scores))]
    return replace(template, variant=variant, seed=seed, training=replace(template.training, curve=curve))


def factorial_results() -> dict:
    """A results.json of the shipped plan's variants, 2 seeds each, as `omniq reproduce --plan` writes it
    (the keys the page reads)."""
    from omniq.study.design.plan import load_study_plan

    plan = load_study_plan(PLAN)
    runs = [_run(v, s) for v in plan.variants for s in (0, 1)]
    study = StudyRecord({}, 1.0, runs, oracle(), list(plan.variants))
    planned = planned_analysis(study, plan.sha256, plan.contrasts, plan.exploratory(), plan.measures)
    config = {"budget_steps": plan.budget_steps, "seeds": 2, "first_seed": 200, "checkpoint_at": list(STEPS)}
    return {
        "physics_steps": 0,  # the final analysis ran with every job in the store
        "physics_steps_all_jobs": 914_755_500,
        "job_wall_s_all_jobs": 55_310.3,
        "workers": 2,
        "study": {"config": config},
        "planned": planned.to_dict(),
    }


@pytest.fixture(scope="module")
def results() -> dict:
    return json.loads(json.dumps(factorial_results()))


def test_the_page_answers_the_three_questions_and_marks_every_contrast(results) -> None:
    template = (REPO / "docs/findings/_templates/factorial.md.in").read_text()
    page = F.fill(template, results, "factorial.md.in")
    assert "{{" not in page and results["planned"]["plan_sha256"] in page
    assert hashlib.sha256(PLAN.read_bytes()).hexdigest() == results["planned"]["plan_sha256"]
    for question in (
        "fuzzy-16's smoothness?",
        "At what experience cost?",
        "Which factor carries the smoothness",
    ):
        assert question in page
    assert "**confirmatory**" in page and "**exploratory**" in page
    assert page.count("(confirmatory) |") == 6 and page.count("(exploratory) |") == 4  # C1-C6; the dips D1-D4
    assert "../../findings/factorial/factorial_measures.png" in page
    assert f"is carried by\n**{results['planned']['carriers']['command_variation_per_m']}**" in page
    assert "| crisp-256-18a | " in page and "| tiles-6a | " in page and "100,000 control steps" in page
    reached = results["planned"]["scores"]["crisp-256-18a"]["reached_success_0.9"]["point"]
    assert f"({reached:.0%} of its seeds reach it within the budget)" in page  # steps to success censored
    assert "914,755,500 physics steps in\n55,310 s of job wall time" in page


def test_the_summary_line_fills_from_the_same_results(results) -> None:
    entry = next(f for f in F.load_manifest(REPO) if f.name == "factorial")
    assert entry.plan == "experiments/factorial/plan.json" and entry.source == "results.json"
    line = F.fill(entry.summary, results, "findings.json")
    assert "{{" not in line and "fuzzy-16's" in line and "Holm p 1.000" in line


def test_the_pre_registered_plan_is_unchanged() -> None:
    """The plan was committed before any of its jobs ran; a changed plan cannot continue the run."""
    digest = hashlib.sha256(PLAN.read_bytes()).hexdigest()
    assert digest == "e11f61b53cec19de00fb840b3c6aed9836fc678886e19e8d93e997c7bb220418"


@pytest.fixture
def answered(tmp_path: Path, results: dict) -> Path:
    """A checkout holding this repository's findings manifest and templates, the shipped actuator sweep,
    and the factorial run's results.json (of synthetic records) with its RUN.md."""
    shutil.copytree(REPO / "docs/findings/_templates", tmp_path / "docs/findings/_templates")
    shutil.copy(REPO / "docs/findings/findings.json", tmp_path / "docs/findings/findings.json")
    shutil.copytree(
        REPO / "findings/actuator", tmp_path / "findings/actuator", ignore=shutil.ignore_patterns("store")
    )
    (tmp_path / "findings/factorial").mkdir(parents=True)
    (tmp_path / "findings/factorial/results.json").write_text(json.dumps(results))
    (tmp_path / "findings/factorial/RUN.md").write_text("# Run\n\n`omniq reproduce --plan`, finished.\n")
    return tmp_path


def _resolution() -> F.Finding:
    return next(f for f in F.load_manifest(REPO) if f.name == "resolution")


def test_the_resolution_page_answers_from_the_factorial_run_and_the_actuator_sweep(answered, results) -> None:
    finding = _resolution()
    assert finding.shipped == "factorial" and finding.plan is None
    page = F.render(answered, finding)
    assert page.regenerated and "{{" not in page.text and "{{" not in page.summary
    assert page.text.startswith("% Generated by `omniq findings` from findings/factorial/results.json")
    assert "docs/findings/_templates/resolution.md.in" in page.text
    assert "```{include} ../../findings/factorial/RUN.md" in page.text
    assert "../../findings/factorial/factorial_measures.png" in page.text
    assert page.text.count("(confirmatory) |") == 6 and "**exploratory**" in page.text
    c1 = results["planned"]["contrasts"][0]
    assert (
        f"| {c1['interval']['point']:+.2f} [{c1['interval']['low']:+.2f}, {c1['interval']['high']:+.2f}] |"
        in page.text
    )
    sweep = json.loads((REPO / "findings/actuator/sweep.json").read_text())
    for cell in sweep["cells"]:
        claim = cell["paths"]["curvature_per_m"]
        assert (
            f"| {claim['margin']:.3f} | {claim['p_holm']:.3f} | {claim['mde']:.3f} | **{claim['claim']}** |"
            in page.text
        )
        assert (
            f"curvature: {claim['claim']} under" in page.summary
            or f", {claim['claim']} under" in page.summary
        )
    assert "TOST" in page.text and "TOST within +-15 %" in page.summary


def test_the_resolution_page_is_kept_by_hand_until_the_factorial_run_ships(answered) -> None:
    (answered / "findings/factorial/results.json").unlink()
    (answered / "docs/findings/resolution.md").write_text(
        "# Finer crisp grids\n\nAn earlier run's 2.36 a metre.\n"
    )
    page = F.render(answered, _resolution())
    assert not page.regenerated and F.NOT_REGENERATED in page.text and "2.36 a metre" in page.text
    assert "generated from `findings/factorial/results.json` once that is shipped" in page.text
    assert page.summary == "filled in from findings/factorial/ once it is shipped *(not regenerated)*"
